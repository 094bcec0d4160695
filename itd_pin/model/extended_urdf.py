"""Read the "extended URDF" of Gepetto's example-parallel-robots: a plain URDF plus ``robot.yaml``.

The convention (Batto, de Matteis, Mansard, arXiv 2504.04767; the robots of
``github.com/Gepetto/example-parallel-robots``): a folder holds ``robot.urdf``,
a plain tree, and ``robot.yaml``, which closes it::

    closed_loop: [[closedloop1_A, closedloop1_B], [closedloop2_A, closedloop2_B]]
    type: [3d, 6d]            # per pair: 3d = the frame origins coincide, 6d = the frames
    name_mot: [mot1, mot2]    # the actuated (motor) joints

Each pair names two frames of the URDF (joints or links, as Pinocchio names
its frames); ``3d`` becomes a spherical closure, ``6d`` a fixed one (see
:mod:`itd_pin.model.loader`). The optional ``joint_name``/``joint_type`` keys
re-type URDF joints as spherical, universal or locked joints
(:mod:`itd_pin.model.retype`); an unknown type is refused naming it and the file. A yaml
written without them can be read with the convention's naming rule
(``spherical_named="spherical"``: :func:`spherical_by_name`).
A joint whose ``<limit>`` has no ``lower``/``upper`` is unlimited and the inertias
are checked (:mod:`itd_pin.model.urdf_inputs`). Written from the convention, not
from their loader.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pinocchio as pin
import yaml

from itd_pin.exceptions import InvalidInputError, UrdfLoopError
from itd_pin.model.loader import ClosedLoopModel, find_frame, loop_between_frames
from itd_pin.model.retype import check_retyping, retype_joints
from itd_pin.model.urdf_inputs import check_inertials, unlimit, unlimited_joints

KNOWN_KEYS = ("closed_loop", "type", "name_mot")
LOOP_KINDS = {"3d": "spherical", "6d": "fixed"}
REVOLUTE = re.compile(r"JointModel(R[XYZ]|RUB[XYZ]|RevoluteUn(aligned|boundedUnaligned))$")
"""Pinocchio's one-axis revolute joint models (by ``shortname()``)."""


def extended_urdf_files(path: str | os.PathLike) -> tuple[Path, Path]:
    """``(robot.urdf, robot.yaml)`` of an extended-URDF folder (or of its yaml file).

    Raises:
        InvalidInputError: The folder or one of the two files is missing.
    """
    path = Path(path)
    if path.is_file() and path.suffix in (".yaml", ".yml"):
        yaml_path, folder = path, path.parent
    elif path.is_dir():
        folder, yaml_path = path, path / "robot.yaml"
    else:
        raise InvalidInputError(
            "path", f"{path}: not an extended-URDF folder (robot.urdf + robot.yaml) nor a .yaml"
        )
    urdf_path = folder / "robot.urdf"
    for p in (urdf_path, yaml_path):
        if not p.is_file():
            raise InvalidInputError(
                "path", f"{folder}: missing {p.name} (an extended URDF has both)"
            )
    return urdf_path, yaml_path


def read_robot_yaml(yaml_path: Path) -> dict:
    """The ``robot.yaml`` contents, checked: pairs of frame names, one type each, motor names.

    Raises:
        UrdfLoopError: Malformed file (the message names the key and the file).
    """
    try:
        content = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise UrdfLoopError(f"{yaml_path}: not valid YAML ({exc})") from None
    if not isinstance(content, dict):
        raise UrdfLoopError(f"{yaml_path}: expected a mapping with keys {KNOWN_KEYS}")
    retyped = check_retyping(content.get("joint_name"), content.get("joint_type"), yaml_path)
    pairs = content.get("closed_loop") or []
    kinds = content.get("type")
    motors = content.get("name_mot")
    if not isinstance(pairs, list) or any(
        not (isinstance(p, list) and len(p) == 2 and all(isinstance(n, str) for n in p))
        for p in pairs
    ):
        raise UrdfLoopError(
            f"{yaml_path}: closed_loop must be a list of [frame_A, frame_B] name pairs, "
            f"got {pairs!r}"
        )
    if kinds is None:
        kinds = ["6d"] * len(pairs)  # the convention's default
    if not isinstance(kinds, list) or len(kinds) != len(pairs):
        raise UrdfLoopError(
            f"{yaml_path}: type must list one of {tuple(LOOP_KINDS)} per closed_loop pair "
            f"({len(pairs)} pairs), got {kinds!r}"
        )
    kinds = [str(k).lower() for k in kinds]
    for k, kind in enumerate(kinds):
        if kind not in LOOP_KINDS:
            raise UrdfLoopError(
                f"{yaml_path}: type[{k}] = {kind!r} is not one of {tuple(LOOP_KINDS)}"
            )
    if motors is not None and (
        not isinstance(motors, list) or not all(isinstance(n, str) for n in motors)
    ):
        raise UrdfLoopError(f"{yaml_path}: name_mot must be a list of joint names, got {motors!r}")
    return {"closed_loop": pairs, "type": kinds, "name_mot": motors, "retyped": retyped}


def spherical_by_name(model: pin.Model, text: str, retyped: dict[str, str]) -> dict[str, str]:
    """``retyped`` plus ``SPHERICAL`` for every revolute joint of ``model`` whose name
    contains ``text`` and that ``retyped`` leaves alone: the naming rule of the convention's
    yaml generator (``generateYAML`` of Gepetto's example-parallel-robots writes
    ``joint_type: SPHERICAL`` for each joint whose name contains its ``name_spherical``,
    ``"spherical"``), for a ``robot.yaml`` written without those keys."""
    if not isinstance(text, str) or not text:
        raise InvalidInputError("spherical_named", f"expected a non-empty name part, got {text!r}")
    out = dict(retyped)
    for j in range(1, model.njoints):
        name, short = model.names[j], model.joints[j].shortname()
        if text in name and name not in out and REVOLUTE.match(short):
            out[name] = "SPHERICAL"
    return out


def load_extended_urdf(
    path: str | os.PathLike, root_joint: str | None = None, spherical_named: str | None = None
) -> tuple[ClosedLoopModel, list[str] | None]:
    """Build the closed-loop model of an extended-URDF folder.

    Args:
        path: The folder (with ``robot.urdf`` and ``robot.yaml``) or its ``robot.yaml``.
        root_joint: ``"free_flyer"`` (hand-held root) or ``None`` (root fixed in the world).
        spherical_named: Re-type as ``SPHERICAL`` every revolute joint whose name contains
            this text and that the yaml does not re-type (:func:`spherical_by_name`; off by
            default: the file is read as written).

    Returns:
        The :class:`ClosedLoopModel` and the motor joint names of ``name_mot``
        (``None`` when the file has none).

    Raises:
        InvalidInputError: Missing files.
        UrdfLoopError: The yaml does not match the URDF (a frame or a motor joint it
            names is not in the URDF), or is malformed; the message names both.
    """
    urdf_path, yaml_path = extended_urdf_files(path)
    spec = read_robot_yaml(yaml_path)
    xml = urdf_path.read_text(encoding="utf-8")
    check_inertials(xml, str(urdf_path))  # before urdfdom, which drops a NaN mass silently
    try:
        if root_joint == "free_flyer":
            model = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer(), "root_joint")
        elif root_joint is None:
            model = pin.buildModelFromXML(xml)
        else:
            raise InvalidInputError(
                "root_joint", f"expected 'free_flyer' or None, got {root_joint!r}"
            )
    except (RuntimeError, ValueError) as exc:
        if isinstance(exc, InvalidInputError):
            raise
        raise UrdfLoopError(f"{urdf_path}: Pinocchio cannot read this URDF ({exc})") from None
    unlimited = unlimited_joints(xml, str(urdf_path))
    unlimit(model, unlimited)
    retyped = spec["retyped"]
    if spherical_named is not None:
        retyped = spherical_by_name(model, spherical_named, retyped)
    model = retype_joints(model, retyped, yaml_path, urdf_path)
    loops = []
    for k, ((name_a, name_b), kind) in enumerate(
        zip(spec["closed_loop"], spec["type"], strict=True)
    ):
        ids = []
        for name in (name_a, name_b):
            fid = find_frame(model, name)
            if fid is None:
                raise UrdfLoopError(
                    f"{yaml_path}: closed_loop[{k}] names frame {name!r}, which is not in "
                    f"{urdf_path} (its joints and links are the frames)"
                )
            ids.append(fid)
        loops.append(
            loop_between_frames(model, f"{name_a}-{name_b}", LOOP_KINDS[kind], ids[0], ids[1])
        )
    motors = spec["name_mot"]
    for name in motors or []:
        if not model.existJointName(name):
            raise UrdfLoopError(
                f"{yaml_path}: name_mot names joint {name!r}, which is not in {urdf_path}"
            )
    return ClosedLoopModel(model, loops, xml, unlimited), motors
