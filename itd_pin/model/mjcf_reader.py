"""Read a closed chain from MJCF: the tree plus ``<equality><connect>`` / ``<weld>`` loops.

Pinocchio 4.1's ``buildModelAndLegacyConstraintsFromMJCF(path[, root_joint,
root_joint_name])`` builds the tree. The loops are read here (lxml), in
MuJoCo's convention: a ``<connect>``'s ``anchor`` is the point in ``body1``'s
frame, and the second anchor (in ``body2``) is where that point sits at
``qpos0`` (MuJoCo's ``eq_data[3:6]``; ``tests/model/test_chain.py`` checks the
residuals against MuJoCo's away from ``qpos0``). Pinocchio's own
``RigidConstraintModel`` s are not used: it reads a malformed ``anchor``
silently (as garbage, not an error), and it builds a 6-D constraint for some
``<weld>`` s and silently drops others (a weld between two moving bodies). Welds: body1's
frame times ``relpose`` (body2 in body1: ``pos``, ``quat`` w x y z; from
``qpos0`` when the quaternion is zero, MuJoCo's default) must coincide with
body2's frame, measured at ``anchor`` (in body2). Everything else under
``<equality>`` (joint, tendon, flex, distance couplings, site-based
connect/weld) is refused by name. Pinocchio 4.1 reads only the first body
under ``<worldbody>``: put the whole robot under one root body.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from itd_pin.exceptions import InvalidInputError, UrdfLoopError
from itd_pin.model.loader import ClosedLoopModel, LoopClosure, loop_between_frames
from itd_pin.model.urdf_inputs import check_model_inertias

SUPPORTED = ("connect", "weld")


def _floats(element, attr: str, n: int, default, where: str) -> np.ndarray:
    text = element.get(attr)
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise UrdfLoopError(f"{where}: {attr}={text!r} must be {n} finite numbers")
    return values


def _body_frame(model: pin.Model, name: str | None, where: str) -> int:
    if name is None or name == "world":
        return 0  # the universe frame
    if not model.existFrame(name, pin.FrameType.BODY):
        raise UrdfLoopError(
            f"{where}: body {name!r} is not in the model Pinocchio built (it reads only the "
            "first body under <worldbody>: put the whole robot under one root body)"
        )
    return model.getFrameId(name, pin.FrameType.BODY)


def _add_frame(model: pin.Model, name: str, on: int, placement: pin.SE3) -> int:
    parent = model.frames[on]
    return model.addFrame(
        pin.Frame(
            name, parent.parentJoint, on, parent.placement * placement, pin.FrameType.OP_FRAME
        )
    )


def load_mjcf(
    path: str | os.PathLike, root_joint: str | None = None
) -> tuple[ClosedLoopModel, list[str]]:
    """Build the closed-loop model of an MJCF file.

    Args:
        path: The ``.xml`` file.
        root_joint: ``"free_flyer"`` (hand-held root) or ``None`` (the root body fixed).

    Returns:
        The :class:`ClosedLoopModel` (connects first, then welds, each in file order)
        and the joint names of the file's ``<actuator>`` elements (may be empty).

    Raises:
        InvalidInputError: Missing file or bad ``root_joint``.
        UrdfLoopError: An equality Pinocchio cannot express, or one naming a missing
            body (the message names the element, its line and the file).
        InertialError: A body's inertia is not physical (names the body and the file).
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidInputError("path", f"MJCF file not found: {path}")
    text = path.read_text(encoding="utf-8")
    try:
        root = etree.fromstring(text.encode())
    except etree.XMLSyntaxError as exc:
        raise UrdfLoopError(f"{path}: not valid XML ({exc})") from None
    connects, welds = _equalities(root, path)
    args = (str(path),)
    if root_joint == "free_flyer":
        args = (str(path), pin.JointModelFreeFlyer(), "root_joint")
    elif root_joint is not None:
        raise InvalidInputError("root_joint", f"expected 'free_flyer' or None, got {root_joint!r}")
    try:
        model, cms = pin.buildModelAndLegacyConstraintsFromMJCF(*args)
    except (RuntimeError, ValueError) as exc:
        raise UrdfLoopError(f"{path}: Pinocchio cannot read this MJCF ({exc})") from None
    del cms  # its connect anchors are not always right (module notes): read them here
    check_model_inertias(model, str(path))
    loops = [_connect(model, k, el, where) for k, (el, where) in enumerate(connects)]
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))  # MuJoCo's qpos0
    loops += [_weld(model, data, k, el, where) for k, (el, where) in enumerate(welds)]
    actuated = [el.get("joint") for act in root.iter("actuator") for el in act if el.get("joint")]
    return ClosedLoopModel(model, loops, text), actuated


def _equalities(root, path: Path) -> tuple[list, list]:
    """The file's ``connect`` and ``weld`` elements, each with its place in the file
    (``path:line: <tag>``), in file order; anything Pinocchio cannot express refused."""
    connects, welds = [], []
    for eq in root.iter("equality"):
        for el in eq:
            if not isinstance(el.tag, str):
                continue  # comments
            where = f"{path}:{el.sourceline}: <{el.tag}>"
            if el.tag not in SUPPORTED:
                raise UrdfLoopError(
                    f"{where}: this equality cannot be expressed as a Pinocchio rigid "
                    f"constraint; only {SUPPORTED} (between bodies) are read"
                )
            if el.get("site1") is not None or el.get("body1") is None:
                raise UrdfLoopError(
                    f"{where}: give body1 (and body2) with an anchor; site-based "
                    "equalities are not read by Pinocchio 4.1"
                )
            if el.get("active", "true") == "false":
                raise UrdfLoopError(f"{where}: inactive equalities are not supported; remove it")
            (connects if el.tag == "connect" else welds).append((el, where))
    return connects, welds


def _connect(model: pin.Model, k: int, el, where: str) -> LoopClosure:
    """The spherical loop of the ``k``-th ``<connect>``: its anchor on body1, the same point
    on body2 at MuJoCo's ``qpos0`` (the frames are added to ``model``)."""
    name = el.get("name") or f"connect_{k}"
    f1 = _body_frame(model, el.get("body1"), where)
    f2 = _body_frame(model, el.get("body2"), where)
    anchor = pin.SE3(np.eye(3), _floats(el, "anchor", 3, [0, 0, 0], where))
    a1 = _add_frame(model, f"{name}_anchor1", f1, anchor)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))  # MuJoCo's qpos0
    a2 = _add_frame(model, f"{name}_anchor2", f2, data.oMf[f2].actInv(data.oMf[a1]))
    return loop_between_frames(model, name, "spherical", a1, a2)


def _weld(model: pin.Model, data: pin.Data, k: int, el, where: str) -> LoopClosure:
    """The fixed loop of the ``k``-th ``<weld>``: body2 in body1 from its ``relpose`` or, if
    that is zero, from ``data`` (MuJoCo's ``qpos0``); the weld point at the anchor."""
    name = el.get("name") or f"weld_{k}"
    f1 = _body_frame(model, el.get("body1"), where)
    f2 = _body_frame(model, el.get("body2"), where)
    relpose = _floats(el, "relpose", 7, [0, 1, 0, 0, 0, 0, 0], where)
    anchor = pin.SE3(np.eye(3), _floats(el, "anchor", 3, [0, 0, 0], where))
    if np.allclose(relpose[3:], 0.0):
        rel = data.oMf[f1].actInv(data.oMf[f2])  # body2 in body1 at qpos0
    else:
        w, x, y, z = relpose[3:] / np.linalg.norm(relpose[3:])
        rel = pin.SE3(pin.Quaternion(w, x, y, z).matrix(), relpose[:3])
    a1 = _add_frame(model, f"{name}_anchor1", f1, rel * anchor)
    a2 = _add_frame(model, f"{name}_anchor2", f2, anchor)
    return loop_between_frames(model, name, "fixed", a1, a2)
