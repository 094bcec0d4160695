"""The struts' clearances: strut–strut distances through Pinocchio's collision geometry (coal
capsules), strut–housing distances to the housing's wall.

The struts are the family's rod links (:attr:`~itd_pin.design.space.Member.strut_links`):
each rod's URDF cylinder (its radius and length, its placement on its link) becomes a
``coal.Capsule`` of the same radius and axis in a ``pin.GeometryModel``; every pair of
capsules on links that are not joined (neither link's joint within
:data:`JOINED_DEPTH` joints above the other's: a leg's two parts, a Delta arm and its forearm
rods share a joint, their capsules touch by construction) is a collision pair, and
``pin.computeDistances`` gives the distances at each workspace sample.

The housing (where the family has one: the ITD II's, a cylinder about the handle's axis of
``housing_radius``) encloses the struts: a capsule's clearance to its wall is the radius less
the capsule's largest distance from the axis, which a segment reaches at an end point (the
distance from a line is convex along a segment), less the capsule's radius.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from itd_pin.design.space import Member

JOINED_DEPTH = 3
"""Links whose joints are this close in the tree (either above the other) are joined."""


@dataclass(frozen=True, eq=False)
class StrutGeometry:
    """The struts' capsules of a member, their collision pairs and data.

    Attributes:
        model: the ``pin.GeometryModel`` of the capsules (collision pairs added).
        data: its ``pin.GeometryData``.
        radii: (n,) [m] the capsules' radii.
        half_lengths: (n,) [m] their half lengths.
    """

    model: pin.GeometryModel
    data: pin.GeometryData
    radii: np.ndarray
    half_lengths: np.ndarray


def _joined(model: pin.Model, j1: int, j2: int) -> bool:
    for a, b in ((j1, j2), (j2, j1)):
        j = a
        for _ in range(JOINED_DEPTH + 1):
            if j == b:
                return True
            j = model.parents[j]
    return False


def strut_geometry(member: Member) -> StrutGeometry:
    """The capsules of ``member``'s struts and their pairs (module docstring)."""
    chain = member.chain
    visual = pin.buildGeomFromUrdfString(chain.model, member.urdf, pin.GeometryType.VISUAL)
    geom = pin.GeometryModel()
    radii, halves = [], []
    for obj in visual.geometryObjects:
        frame = chain.model.frames[obj.parentFrame]
        if frame.name not in member.strut_links or not isinstance(obj.geometry, coal.Cylinder):
            continue
        cyl = obj.geometry
        capsule = coal.Capsule(cyl.radius, 2.0 * cyl.halfLength)
        geom.addGeometryObject(
            pin.GeometryObject(obj.name, obj.parentJoint, obj.parentFrame, obj.placement, capsule)
        )
        radii.append(cyl.radius)
        halves.append(cyl.halfLength)
    objs = geom.geometryObjects
    for i in range(len(objs)):
        for j in range(i + 1, len(objs)):
            if not _joined(chain.model, objs[i].parentJoint, objs[j].parentJoint):
                geom.addCollisionPair(pin.CollisionPair(i, j))
    return StrutGeometry(geom, pin.GeometryData(geom), np.array(radii), np.array(halves))


def segments(geometry: StrutGeometry, chain, q: np.ndarray | None) -> np.ndarray:
    """(n, 2, 3) [m] each capsule's axis end points in the root frame at ``q`` (``None``: at
    the configuration ``geometry.data``'s placements were last updated to)."""
    if q is not None:
        pin.updateGeometryPlacements(chain.model, chain.data, geometry.model, geometry.data, q)
    out = np.empty((len(geometry.radii), 2, 3))
    for k, placement in enumerate(geometry.data.oMg):
        axis = placement.rotation[:, 2] * geometry.half_lengths[k]
        out[k] = (placement.translation - axis, placement.translation + axis)
    return out


def clearances(geometry: StrutGeometry, member: Member, q: np.ndarray) -> tuple[float, float]:
    """``(strut–strut, strut–housing)`` [m] smallest distances at ``q`` (``inf`` where there is
    no pair or no housing); negative where capsules overlap (coal's signed distance)."""
    chain = member.chain
    strut = np.inf
    placed = False  # whether geometry.data's placements are at q
    if geometry.model.collisionPairs:
        # computeDistances returns the pair of the smallest distance (pin 4's geometry.hxx)
        k = pin.computeDistances(chain.model, chain.data, geometry.model, geometry.data, q)
        strut = geometry.data.distanceResults[k].min_distance
        placed = True
    housing = np.inf
    if member.housing_radius_m is not None and len(geometry.radii):
        ends = segments(geometry, chain, None if placed else q)
        radial = np.hypot(ends[..., 0], ends[..., 1]).max(axis=1)
        housing = float((member.housing_radius_m - radial - geometry.radii).min())
    return float(strut), housing


__all__ = ["JOINED_DEPTH", "StrutGeometry", "clearances", "segments", "strut_geometry"]
