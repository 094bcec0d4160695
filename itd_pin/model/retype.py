"""Re-typed joints of the extended URDF: ``joint_name``/``joint_type`` in ``robot.yaml``.

URDF has no spherical or universal joint, so the convention (Batto, de Matteis, Mansard,
arXiv 2504.04767; the loader of Gepetto's example-parallel-robots) lets ``robot.yaml``
re-type URDF joints, one ``joint_type`` per ``joint_name``:

* ``SPHERICAL``: the joint becomes a spherical joint at the same placement (3 degrees of
  freedom, a unit quaternion in ``q``), keeping its name;
* ``UJOINT_AB`` (``A``, ``B`` in X, Y, Z, distinct): a universal joint, two revolute joints
  about the joint frame's axes ``A`` then ``B`` at the same point, named ``<name>_A`` and
  ``<name>_B``; the child body and every frame on the joint move with the second;
* ``FIXED``: the joint is locked at its neutral position (0) and removed from the tree.

The URDF joint's own axis is not used by ``SPHERICAL`` and ``UJOINT_*`` (the joint frame's
axes are). The tree is rebuilt joint by joint with the same placements, bodies (the joint
inertias, fixed links already merged), frames and limits of the untouched joints; Pinocchio's
``buildReducedModel`` then locks the ``FIXED`` ones. Written from the convention's
description, not from their loader's code.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pinocchio as pin

from itd_pin.exceptions import ItdWarning, UrdfLoopError

AXES = {"X": pin.JointModelRX, "Y": pin.JointModelRY, "Z": pin.JointModelRZ}
JOINT_TYPES = ("SPHERICAL", "FIXED", *(f"UJOINT_{a}{b}" for a in AXES for b in AXES if a != b))
"""The ``joint_type`` values the convention defines."""
VELOCITY_LIMITS = (
    "lowerEffortLimit",
    "upperEffortLimit",
    "lowerVelocityLimit",
    "upperVelocityLimit",
    "lowerDryFrictionLimit",
    "upperDryFrictionLimit",
)
"""The per-velocity-coordinate bounds of a Pinocchio 4 model copied for untouched joints
(``effortLimit``/``velocityLimit`` are the upper ones)."""


def check_retyping(names: object, types: object, yaml_path: Path) -> dict[str, str]:
    """``{joint name: type}`` from the yaml's ``joint_name``/``joint_type`` lists, checked.

    Raises:
        UrdfLoopError: Not two lists of strings of one length, a name twice, or a type
            not in :data:`JOINT_TYPES` (the message names the key, the value and the file).
    """
    names = [] if names is None else names
    types = [] if types is None else types
    for key, value in (("joint_name", names), ("joint_type", types)):
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise UrdfLoopError(f"{yaml_path}: {key} must be a list of strings, got {value!r}")
    if len(names) != len(types):
        raise UrdfLoopError(
            f"{yaml_path}: joint_name has {len(names)} entries but joint_type {len(types)}"
            " (one type per joint)"
        )
    if len(set(names)) != len(names):
        raise UrdfLoopError(f"{yaml_path}: joint_name names a joint twice: {names}")
    for k, kind in enumerate(types):
        if kind not in JOINT_TYPES:
            raise UrdfLoopError(
                f"{yaml_path}: joint_type[{k}] = {kind!r} (for joint {names[k]!r}) is not "
                f"one of {JOINT_TYPES}"
            )
    return dict(zip(names, types, strict=True))


def retype_joints(
    model: pin.Model, retyped: dict[str, str], yaml_path: Path, urdf_path: Path
) -> pin.Model:
    """``model`` rebuilt with the joints of ``retyped`` (:func:`check_retyping`) re-typed.

    Warns:
        ItdWarning: Names that are not joints of the URDF (skipped, as the convention's
            loader does: Gepetto's ``disney_robot`` names one).

    Raises:
        UrdfLoopError: A name that is not a one-degree-of-freedom joint of the URDF.
    """
    if not retyped:
        return model
    missing = [name for name in retyped if not model.existJointName(name)]
    if missing:  # the convention's loader skips them; say so
        warnings.warn(
            f"{yaml_path}: joint_name names {missing}, not joints of {urdf_path}: ignored",
            ItdWarning,
            stacklevel=3,
        )
        retyped = {n: k for n, k in retyped.items() if n not in missing}
    for name in retyped:
        if model.joints[model.getJointId(name)].nv != 1:
            raise UrdfLoopError(
                f"{yaml_path}: joint_name names {name!r}, which is not a revolute or "
                f"prismatic joint of {urdf_path}"
            )
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    new.inertias[0] = model.inertias[0]  # the fixed root link's body (the world's)
    joint_of = {0: 0}  # old joint id -> the new joint carrying its body
    first_of = {}  # old joint id of a universal joint -> its first new joint
    for j in range(1, model.njoints):
        name, parent = model.names[j], joint_of[model.parents[j]]
        placement, kind = model.jointPlacements[j], retyped.get(model.names[j])
        if kind is not None and kind.startswith("UJOINT_"):
            a, b = kind[-2], kind[-1]
            first = new.addJoint(parent, AXES[a](), placement, f"{name}_{a}")
            first_of[j] = first
            jid = new.addJoint(first, AXES[b](), pin.SE3.Identity(), f"{name}_{b}")
        elif kind == "SPHERICAL":
            jid = new.addJoint(parent, pin.JointModelSpherical(), placement, name)
        else:  # untouched, or FIXED (locked below)
            jid = new.addJoint(parent, model.joints[j], placement, name)
            _copy_limits(model, j, new, jid)
        new.appendBodyToJoint(jid, model.inertias[j], pin.SE3.Identity())
        joint_of[j] = jid
    frame_of = {0: 0}
    for f in range(1, len(model.frames)):
        frame = model.frames[f]
        previous = frame_of.get(frame.parentFrame, 0)
        if frame.type == pin.FrameType.JOINT and frame.parentJoint in first_of:
            first = new.addJointFrame(first_of[frame.parentJoint], previous)
            frame_of[f] = new.addJointFrame(joint_of[frame.parentJoint], first)
        elif frame.type == pin.FrameType.JOINT:
            frame_of[f] = new.addJointFrame(joint_of[frame.parentJoint], previous)
        else:
            copy = pin.Frame(
                frame.name,
                joint_of[frame.parentJoint],
                previous,
                frame.placement,
                frame.type,
                frame.inertia,
            )
            frame_of[f] = new.addFrame(copy, False)  # the bodies are on the joints already
    locked = [new.getJointId(n) for n, kind in retyped.items() if kind == "FIXED"]
    if locked:
        new = pin.buildReducedModel(new, locked, pin.neutral(new))
    return new


def _copy_limits(old: pin.Model, j: int, new: pin.Model, jid: int) -> None:
    """Joint ``j``'s position, effort and velocity limits from ``old`` onto ``new``'s ``jid``."""
    oj, nj = old.joints[j], new.joints[jid]
    tangent = [(attr, oj.idx_v, nj.idx_v, oj.nv) for attr in VELOCITY_LIMITS]
    for attr, start_old, start_new, size in [
        ("lowerPositionLimit", oj.idx_q, nj.idx_q, oj.nq),
        ("upperPositionLimit", oj.idx_q, nj.idx_q, oj.nq),
        *tangent,
    ]:
        values = getattr(new, attr).copy()
        values[start_new : start_new + size] = getattr(old, attr)[start_old : start_old + size]
        setattr(new, attr, values)
