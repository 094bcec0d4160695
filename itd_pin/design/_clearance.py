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

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from lxml import etree

from itd_pin.design.space import Member
from itd_pin.exceptions import InvalidInputError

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


def _numbers(text: str | None, n: int) -> list[float]:
    """The ``n`` numbers of a URDF attribute (zeros where absent), as urdfdom reads them."""
    return [0.0] * n if text is None else [float(v) for v in text.split()]


def _urdf_pose(origin) -> pin.SE3:
    """A URDF ``<origin>`` as Pinocchio's URDF parser makes it: urdfdom's quaternion of the
    roll-pitch-yaw (``Rotation::setFromRPY``, normalised), Eigen's rotation of that
    quaternion (``convertFromUrdf``), the same operations in the same order."""
    xyz = _numbers(None if origin is None else origin.get("xyz"), 3)
    roll, pitch, yaw = _numbers(None if origin is None else origin.get("rpy"), 3)
    phi, the, psi = roll / 2.0, pitch / 2.0, yaw / 2.0
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(the), math.cos(the)
    ss, cs = math.sin(psi), math.cos(psi)
    x = sp * ct * cs - cp * st * ss
    y = cp * st * cs + sp * ct * ss
    z = cp * ct * ss - sp * st * cs
    w = cp * ct * cs + sp * st * ss
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    rot = np.array(
        [
            [1.0 - (tyy + tzz), txy - twz, txz + twy],
            [txy + twz, 1.0 - (txx + tzz), tyz - twx],
            [txz - twy, tyz + twx, 1.0 - (txx + tyy)],
        ]
    )
    return pin.SE3(rot, np.array(xyz))


def strut_geometry(member: Member) -> StrutGeometry:
    """The capsules of ``member``'s struts and their pairs (module docstring).

    Each strut link's ``<visual>`` cylinders are read from the member's URDF here (lxml)
    and placed as Pinocchio's URDF parser places a visual (its link's body frame times its
    ``<origin>``, :func:`_urdf_pose`), bit for bit what ``pin.buildGeomFromUrdfString``
    gives them (``tests/design/test_criteria.py``), without building every link's visual
    geometry (1.6-2.2 ms of the 2.6-3.1 this took)."""
    model = member.chain.model
    geom = pin.GeometryModel()
    radii, halves = [], []
    struts = []  # (body frame id, link): Pinocchio's geometry order is its frames' order
    for link in etree.fromstring(member.urdf.encode()).iterfind("link"):
        name = link.get("name")
        if name not in member.strut_links:
            continue
        fid = model.getFrameId(name, pin.FrameType.BODY)
        if fid == model.nframes:
            raise InvalidInputError(
                "member.strut_links", f"link {name!r} has no body in the member's model"
            )
        struts.append((fid, link))
    for fid, link in sorted(struts, key=lambda s: s[0]):
        name, frame = link.get("name"), model.frames[fid]
        for k, visual in enumerate(link.iterfind("visual")):
            cyl = visual.find("geometry/cylinder")
            if cyl is None:
                continue
            radius, length = float(cyl.get("radius")), float(cyl.get("length"))
            placement = frame.placement * _urdf_pose(visual.find("origin"))
            capsule = coal.Capsule(radius, length)
            geom.addGeometryObject(
                pin.GeometryObject(f"{name}_{k}", frame.parentJoint, fid, placement, capsule)
            )
            radii.append(radius)
            halves.append(0.5 * length)
    objs = geom.geometryObjects
    for i in range(len(objs)):
        for j in range(i + 1, len(objs)):
            if not _joined(model, objs[i].parentJoint, objs[j].parentJoint):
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
