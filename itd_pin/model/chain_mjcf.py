"""MJCF export of any :class:`~itd_pin.model.chain.ClosedChain`, for a MuJoCo cross-check.

Written from the Pinocchio model itself, so every format of
:mod:`itd_pin.model.chain` (and the ITD II, ``Robot.chain()``) exports the
same way: a body per joint with the joint's inertia, ``hinge``/``slide``
joints about the joint's axis, a ``freejoint`` for a free-flyer, a
``connect`` per spherical loop and a ``weld`` per fixed loop, a ``motor`` per
actuated joint (``ctrl`` = force [N] or torque [N m], gear 1), the visual
primitives of the chain's description as massless, collision-free geoms.

Conventions, so that a Pinocchio ``(q, v)`` maps one to one onto MuJoCo's
``(qpos, qvel)`` (:class:`~itd_pin.simulation.mujoco_plant.MujocoPlant`):

* MuJoCo joint names are the Pinocchio joint names; a body is named after the
  last Pinocchio joint it carries.
* The bodies are placed at the chain's reference assembly
  (``chain.q_reference``), each hinge/slide with ``ref`` = its reference
  value: MuJoCo places a ``connect``'s second anchor and a ``weld``'s relative
  pose from ``qpos0``, which is then the assembled configuration, and a
  hinge/slide ``qpos`` equals Pinocchio's ``q`` of that joint.
* The root body ``root_body`` is fixed in the world: at the world origin for a
  fixed root, at ``root_in_world`` for a hand-held root (held still; MuJoCo
  cannot prescribe a body's motion with its inertial effects, a mocap body has
  no acceleration: :class:`~itd_pin.simulation.mujoco_plant.MujocoPlant` moves
  the root by adding its inertial forces instead). It carries the root link's
  inertia (inert, since it does not move).
* MuJoCo allows a free joint only on a top-level body: a free-flyer whose
  parent is the root becomes a child of the world at its world pose
  (``qpos`` = world position, quaternion w x y z; ``qvel`` = linear velocity
  in world axes, angular velocity in body axes); a free-flyer deeper in the
  tree is refused.
* A Pinocchio spherical joint is a ``ball`` (``qpos`` the rotation from the reference
  one, w x y z; ``qvel`` the angular velocity in the body's axes, as Pinocchio's); a
  composite joint (Pinocchio's reading of an MJCF body with several joints) is one body
  with its hinges/slides in order, named ``<joint>_<k>``.
* A massless Pinocchio body between two hinge/slide joints at the same origin
  (a universal joint's cross) is not exported: both joints go into one MuJoCo
  body, which applies its joints in order, each about its axis in the frame
  already rotated by the previous one (Pinocchio's chain). Other massless
  bodies get MuJoCo's ``boundmass``/``boundinertia`` (1e-9 kg, 1e-12 kg m²). Only a
  joint whose reference value is (numerically) zero joins its parent's body: a body's
  ``qpos0`` must not rotate the axes of the joints after its first.
* MuJoCo refuses a zero principal inertia (a lumped rod about its axis):
  principal moments below :data:`INERTIA_FLOOR` of the largest are raised to it.
* Constraints are soft (``solref``, ``solimp``); comparisons carry the
  tolerance the stiffness allows. The solver settings are MuJoCo's most
  accurate (RK4, Newton, tolerance 1e-14, dense Jacobian, no contacts,
  ``refsafe`` off so that a ``solref`` time constant below two steps is kept).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from lxml import etree

from itd_pin._validation import as_float_array, check_homogeneous
from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    from itd_pin.model.chain import ClosedChain

SOLREF = (2e-4, 1.0)
"""Loop-closure ``solref`` (time constant [s], damping ratio): stiff, critically damped."""
SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
"""Loop-closure ``solimp``: impedance near 1 (hard constraint)."""
INERTIA_FLOOR = 1e-8
"""Smallest principal moment exported, relative to the body's largest one."""

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
_AXIS_JOINTS = ("RX", "RY", "RZ", "PX", "PY", "PZ", "RUBX", "RUBY", "RUBZ")
_UNALIGNED = ("RevoluteUnaligned", "PrismaticUnaligned", "RevoluteUnboundedUnaligned")
_MASSLESS = 1e-15
_MERGE_REF = 1e-12
"""[rad] or [m]: a joint merged into its parent's body is exported with ``ref`` 0, so MuJoCo's
``qpos0`` differs from the reference assembly by at most this in that joint."""


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _comment_safe(text: str) -> str:
    """``text`` without what an XML comment cannot hold (``--``)."""
    while "--" in text:
        text = text.replace("--", "- -")
    return text


def _quat(rotation) -> str:
    q = pin.Quaternion(np.asarray(rotation))
    q.normalize()
    return _fmt([q.w, q.x, q.y, q.z])


def joint_axis(joint: pin.JointModel) -> tuple[str, np.ndarray] | None:
    """``("hinge" | "slide", axis (3,))`` of a one-axis Pinocchio joint in its own frame, or
    ``None`` for any other joint type."""
    kind = joint.shortname().removeprefix("JointModel")
    if kind in _AXIS_JOINTS:
        axis = np.array(_AXES[kind[-1]])
    elif kind in _UNALIGNED:
        axis = np.asarray(joint.axis, dtype=float)
    else:
        return None
    return ("hinge" if kind[0] == "R" else "slide"), axis


def axis_joints(
    joint: pin.JointModel, name: str, source: str = "chain"
) -> list[tuple[str, object]]:
    """The one-axis joints a Pinocchio joint exports as, with their MuJoCo names: itself, or
    the parts of a composite joint (Pinocchio's reading of an MJCF body with several joints;
    MuJoCo names ``<name>_<k>``).

    Raises:
        InvalidInputError: Not a revolute, prismatic or composite of those at one origin.
    """
    if joint_axis(joint) is not None:
        return [(name, joint)]
    if joint.shortname() == "JointModelComposite":
        composite = joint.extract()
        parts = list(composite.joints)
        if all(joint_axis(p) is not None and p.nq == 1 for p in parts) and all(
            placement.isIdentity(1e-12) for placement in list(composite.jointPlacements)[1:]
        ):
            return [(f"{name}_{k}", p) for k, p in enumerate(parts)]
    raise InvalidInputError(
        "chain",
        f"{source}: joint {name!r} ({joint.shortname()}) has no MJCF equivalent here "
        "(revolute, prismatic, spherical, free-flyer, and composites of revolute and "
        "prismatic joints at one origin are exported)",
    )


def joint_value(joint: pin.JointModel, q: np.ndarray) -> float:
    """The angle [rad] or displacement [m] of a one-axis joint in ``q`` (an unbounded
    revolute's ``(cos, sin)`` as its angle)."""
    iq = joint.idx_q
    return float(q[iq]) if joint.nq == 1 else float(np.arctan2(q[iq + 1], q[iq]))


def _floored(inertia: np.ndarray) -> np.ndarray:
    values, vectors = np.linalg.eigh(inertia)
    floor = INERTIA_FLOOR * values.max()
    lift = np.clip(floor - values, 0.0, None)
    if not lift.any():
        return inertia
    return inertia + (vectors * lift) @ vectors.T


def _inertial(body, inertia: pin.Inertia) -> None:
    i = _floored(np.asarray(inertia.inertia))
    etree.SubElement(
        body,
        "inertial",
        pos=_fmt(inertia.lever),
        mass=repr(float(inertia.mass)),
        fullinertia=_fmt([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]),
    )


def _geoms(body, geoms) -> None:
    for geom in geoms:
        shape = geom.geometry
        kind = type(shape).__name__
        if kind == "Box":
            attrs = {"type": "box", "size": _fmt(shape.halfSide)}
        elif kind in ("Cylinder", "Capsule"):
            attrs = {"type": kind.lower(), "size": _fmt([shape.radius, shape.halfLength])}
        elif kind == "Sphere":
            attrs = {"type": "sphere", "size": _fmt([shape.radius])}
        else:  # meshes and other shapes: visual only, not exported
            continue
        etree.SubElement(
            body,
            "geom",
            name=geom.name,
            pos=_fmt(geom.placement.translation),
            quat=_quat(geom.placement.rotation),
            rgba=_fmt(geom.meshColor),
            **attrs,
        )


def visual_geometry(
    chain: ClosedChain, kind: pin.GeometryType = pin.GeometryType.VISUAL
) -> pin.GeometryModel:
    """Pinocchio's geometry of ``chain`` (``kind``: visual or collision) from its own
    description: the URDF's primitives, or the MJCF's geoms."""
    model, text = chain.model, chain.clm.xml
    if "<mujoco" in text[:4096]:
        return pin.buildGeomFromMJCF(model, chain.source, kind)
    return pin.buildGeomFromUrdfString(model, _without_meshes(text), kind)


def _without_meshes(urdf: str) -> str:
    """The URDF without its mesh ``<visual>``/``<collision>`` elements: they are not
    exported (:func:`_geoms`), and Pinocchio refuses a mesh file it cannot find (Gepetto's
    robots name ``package:///part.stl``, shipped without their meshes in tests/data)."""
    if "<mesh" not in urdf:
        return urdf
    root = etree.fromstring(urdf.encode())
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                if element.find("geometry/mesh") is not None:
                    link.remove(element)
    return etree.tostring(root).decode()


def held_configuration(chain: ClosedChain, root_in_world: np.ndarray | None = None) -> np.ndarray:
    """The reference assembly with a hand-held root moved to ``root_in_world`` (where the
    export holds it); the reference itself for a fixed root.

    Raises:
        InvalidInputError: ``root_in_world`` for a fixed root, or not a rigid transform.
    """
    q = chain.q_reference.copy()
    if root_in_world is None:
        return q
    if chain.root_v.size == 0:
        raise InvalidInputError(
            "root_in_world", f"{chain.source}: a fixed-root chain has its root at the world origin"
        )
    pose = check_homogeneous(
        as_float_array(root_in_world, "root_in_world", (4, 4)), "root_in_world"
    )
    q[chain.root_q] = chain.root_configuration(pose)
    return q


def _plan(chain, geometry) -> tuple[dict[int, int], dict[int, list]]:
    """Which joints continue their parent's MuJoCo body, and the geoms per joint."""
    model = chain.model
    skip = chain.root_v.size > 0
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    geoms: dict[int, list] = {j: [] for j in range(model.njoints)}
    for geom in geometry.geometryObjects:
        geoms[geom.parentJoint].append(geom)
    pinned = {model.frames[loop.frame1].parentJoint for loop in chain.clm.loops}
    pinned |= {model.frames[loop.frame2].parentJoint for loop in chain.clm.loops}
    if chain.tool_frame is not None:
        pinned.add(model.frames[chain.tool_frame].parentJoint)
    merged = {}  # joint -> its only child, which shares its MuJoCo body
    for j in range(1 + skip, model.njoints):
        if len(children[j]) != 1 or j in pinned or geoms[j]:
            continue
        k = children[j][0]
        inertia = model.inertias[j]
        if (
            inertia.mass <= _MASSLESS
            and np.abs(inertia.inertia).max() <= _MASSLESS
            and joint_axis(model.joints[j]) is not None
            and joint_axis(model.joints[k]) is not None
            and model.jointPlacements[k].isIdentity(1e-14)
            and abs(joint_value(model.joints[k], chain.q_reference)) <= _MERGE_REF
        ):
            merged[j] = k
    return merged, geoms


def chain_mjcf(
    chain: ClosedChain,
    root_in_world: np.ndarray | None = None,
    timestep: float = 1e-4,
    integrator: str = "RK4",
    solref: tuple[float, float] = SOLREF,
    solimp: tuple[float, ...] = SOLIMP,
    geometry: pin.GeometryModel | None = None,
    gravity_world: np.ndarray | None = None,
) -> str:
    """MJCF text of ``chain`` with its root fixed in the world (see the module notes).

    Args:
        chain: A :class:`~itd_pin.model.chain.ClosedChain`.
        root_in_world: (4, 4) pose of a hand-held root, held fixed (default: identity).
            Not allowed for a fixed root (its pose is the world's).
        timestep: [s] MuJoCo's step.
        integrator: MuJoCo integrator (``"RK4"``, ``"Euler"``, ``"implicit"``, ``"implicitfast"``).
        solref: Loop-closure ``solref`` (time constant [s], damping ratio).
        solimp: Loop-closure ``solimp`` (5 numbers).
        geometry: Visual geometry to export (default: :func:`visual_geometry` of the chain).
        gravity_world: (3,) [m/s²] MuJoCo's gravity (default: the chain model's).

    Raises:
        InvalidInputError: A bad argument, a joint type with no MJCF equivalent here, or a
            free-flyer that is not a child of the root.
    """
    model = chain.model
    skip = int(chain.root_v.size > 0)  # joint 1 is the hand-held root's free-flyer
    q_held = held_configuration(chain, root_in_world)
    if not (np.isfinite(timestep) and timestep > 0):
        raise InvalidInputError("timestep", f"must be a finite time > 0 s, got {timestep}")
    solref = as_float_array(solref, "solref", (2,))
    solimp = as_float_array(solimp, "solimp", (5,))
    if integrator not in ("RK4", "Euler", "implicit", "implicitfast"):
        raise InvalidInputError(
            "integrator", f"expected RK4, Euler, implicit or implicitfast, got {integrator!r}"
        )
    gravity = (
        model.gravity.linear
        if gravity_world is None
        else as_float_array(gravity_world, "gravity_world", (3,))
    )
    geometry = visual_geometry(chain) if geometry is None else geometry
    merged, geoms = _plan(chain, geometry)
    data = model.createData()
    pin.forwardKinematics(model, data, q_held)

    root = _document(chain, timestep, integrator, gravity)
    world = etree.SubElement(root, "worldbody")
    names = _bodies(world, chain, data, skip, merged, geoms)
    equality = etree.SubElement(root, "equality")
    for loop in chain.clm.loops:
        _closure(equality, chain, loop, names, skip, solref, solimp)
    actuator = etree.SubElement(root, "actuator")
    for name in chain.actuated:
        etree.SubElement(actuator, "motor", name=name, joint=name, ctrllimited="false")
    return etree.tostring(root, pretty_print=True, encoding="unicode")


def _document(chain, timestep: float, integrator: str, gravity) -> etree._Element:
    """The ``<mujoco>`` element with its comment, compiler, solver options and defaults."""
    model = chain.model
    root = etree.Element("mujoco", model=model.name or "closed-chain")
    root.append(
        etree.Comment(
            f" Generated by itd_pin.model.chain_mjcf from {_comment_safe(chain.source)}; "
            "bodies at the reference assembly, loop closures as stiff equality constraints. "
        )
    )
    etree.SubElement(root, "compiler", angle="radian", boundmass="1e-9", boundinertia="1e-12")
    option = etree.SubElement(
        root,
        "option",
        timestep=repr(float(timestep)),
        integrator=integrator,
        gravity=_fmt(gravity),
        jacobian="dense",
        solver="Newton",
        tolerance="1e-14",
        iterations="100",
    )
    etree.SubElement(option, "flag", contact="disable", refsafe="disable")
    default = etree.SubElement(root, "default")
    etree.SubElement(default, "geom", contype="0", conaffinity="0", density="0")
    etree.SubElement(default, "joint", damping="0", armature="0", frictionloss="0")
    return root


def _bodies(world, chain, data, skip: int, merged: dict, geoms: dict) -> dict[int, str]:
    """The body tree under ``world`` at the held assembly (``data``'s placements); the
    MuJoCo body name of every Pinocchio joint."""
    model = chain.model
    root_pose = data.oMi[skip]
    base = etree.SubElement(
        world,
        "body",
        name="root_body",
        pos=_fmt(root_pose.translation),
        quat=_quat(root_pose.rotation),
    )
    if model.inertias[skip].mass > 0:
        _inertial(base, model.inertias[skip])
    _geoms(base, [g for j in range(skip + 1) for g in geoms[j]])

    bodies = {j: base for j in range(skip + 1)}
    names = {j: "root_body" for j in range(skip + 1)}
    for j in range(1 + skip, model.njoints):
        joint, parent, name = model.joints[j], model.parents[j], model.names[j]
        if merged.get(parent) == j:  # the same MuJoCo body as its massless parent
            body = bodies[parent]
            body.set("name", name)
            for k, n in names.items():
                if n == names[parent]:
                    names[k] = name
        else:
            if joint.shortname() == "JointModelFreeFlyer":
                if parent > skip:
                    raise InvalidInputError(
                        "chain",
                        f"{chain.source}: free-flyer {name!r} is not a child of the root; "
                        "MuJoCo allows a free joint only on a top-level body",
                    )
                pose = data.oMi[j]  # MuJoCo's world is Pinocchio's
                body = etree.SubElement(world, "body", name=name)
            else:
                pose = data.liMi[j]
                body = etree.SubElement(bodies[parent], "body", name=name)
            body.set("pos", _fmt(pose.translation))
            body.set("quat", _quat(pose.rotation))
        bodies[j], names[j] = body, name
        _joints(body, chain, joint, name, merged.get(parent) == j)
        if j not in merged:  # a merged joint is massless: the body's inertia is its child's
            _inertial(body, model.inertias[j])
        _geoms(body, geoms[j])
    return names


def _joints(body, chain, joint, name: str, merged_into_parent: bool) -> None:
    """The MuJoCo joint(s) of one Pinocchio joint in ``body``."""
    if joint.shortname() == "JointModelFreeFlyer":
        etree.SubElement(body, "freejoint", name=name)
    elif joint.shortname() == "JointModelSpherical":  # qpos0: the reference rotation
        etree.SubElement(body, "joint", name=name, type="ball")
    else:
        for n, (mj_name, part) in enumerate(axis_joints(joint, name, chain.source)):
            kind, axis = joint_axis(part)
            attrs = {"name": mj_name, "type": kind, "axis": _fmt(axis)}
            ref = joint_value(part, chain.q_reference)
            if merged_into_parent or n > 0:  # not the body's first joint: ref 0
                if abs(ref) > _MERGE_REF:
                    raise InvalidInputError(
                        "chain",
                        f"{chain.source}: joint {mj_name!r} is not its MuJoCo body's first "
                        f"joint and sits at {ref:.3g} in the reference assembly; MuJoCo "
                        "would rotate the joints before it (assemble the chain at zero)",
                    )
                ref = 0.0
            if ref != 0.0:
                attrs["ref"] = repr(ref)
            etree.SubElement(body, "joint", **attrs)


def _closure(equality, chain, loop, names: dict, skip: int, solref, solimp) -> None:
    """The ``connect`` (spherical loop) or ``weld`` (fixed loop) of one loop closure."""
    model = chain.model
    f1, f2 = model.frames[loop.frame1], model.frames[loop.frame2]
    if f1.parentJoint <= skip:  # MuJoCo's body1 must move: swap
        f1, f2 = f2, f1
    attrs = {
        "name": loop.name,
        "body1": names[f1.parentJoint],
        "body2": names[f2.parentJoint],
        "solref": _fmt(solref),
        "solimp": _fmt(solimp),
    }
    if loop.kind == "spherical":  # second anchor from qpos0 (assembled)
        etree.SubElement(equality, "connect", anchor=_fmt(f1.placement.translation), **attrs)
    else:  # relative pose from qpos0 (assembled); the weld point at frame 2's origin
        etree.SubElement(equality, "weld", anchor=_fmt(f2.placement.translation), **attrs)
