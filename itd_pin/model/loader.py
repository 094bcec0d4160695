"""Load any URDF with ``<loop>`` elements into Pinocchio: tree model + loop closures.

Pinocchio's URDF parser builds the spanning tree and ignores the extra
``<loop>`` elements (see :mod:`itd_pin.robots.itd2.urdf` for their format);
this module reads them with lxml and turns each into

* two operational frames at the anchor points (``<loop name>_anchor1/2``),
  so that the closure residual, Jacobian and drift come from Pinocchio's frame
  kinematics, and
* a Pinocchio ``RigidConstraintModel`` (``CONTACT_3D`` for ``spherical``,
  ``CONTACT_6D`` for ``fixed``) for Pinocchio's constrained algorithms.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from itd_pin.exceptions import InvalidInputError, UrdfLoopError
from itd_pin.model.urdf_inputs import _check_inertials_in, _root, _unlimited_joints_in, unlimit

LOOP_TYPES = ("spherical", "fixed")


@dataclass(frozen=True)
class LoopClosure:
    """One loop closure read from a ``<loop>`` element.

    Attributes:
        name: The loop's name.
        kind: ``"spherical"`` (anchor points coincide, 3 equations) or
            ``"fixed"`` (anchor frames coincide, 6 equations).
        link1, link2: Names of the two links it joins.
        anchor1, anchor2: Anchor placements in the link frames.
        frame1, frame2: Ids of the operational frames added at the anchors.
    """

    name: str
    kind: str
    link1: str
    link2: str
    anchor1: pin.SE3
    anchor2: pin.SE3
    frame1: int
    frame2: int

    @property
    def size(self) -> int:
        """Number of scalar closure equations (3 or 6)."""
        return 3 if self.kind == "spherical" else 6


def _read_xml(urdf: str | os.PathLike) -> str:
    if isinstance(urdf, os.PathLike) or (
        isinstance(urdf, str) and "<robot" not in urdf and Path(urdf).suffix in (".urdf", ".xml")
    ):
        path = Path(urdf)
        if not path.is_file():
            raise InvalidInputError("urdf", f"file not found: {path}")
        return path.read_text(encoding="utf-8")
    if not isinstance(urdf, str) or "<robot" not in urdf:
        raise InvalidInputError("urdf", "expected a URDF XML string or a path to a .urdf file")
    return urdf


def _vec(element: etree._Element, attr: str, loop: str) -> np.ndarray:
    text = element.get(attr, "0 0 0")
    try:
        values = np.array([float(x) for x in text.split()])
    except ValueError:
        raise UrdfLoopError(f"loop {loop!r}: attribute {attr}={text!r} is not 3 numbers") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise UrdfLoopError(f"loop {loop!r}: attribute {attr}={text!r} must be 3 finite numbers")
    return values


def parse_loops(xml: str) -> list[dict]:
    """Read the ``<loop>`` elements of a URDF string (no model needed).

    Returns:
        One dict per loop, with ``name, kind, link1, link2, anchor1, anchor2`` (SE3).

    Raises:
        UrdfLoopError: A malformed ``<loop>`` element.
    """
    return _loops_in(etree.fromstring(xml.encode()))


def _loops_in(root: etree._Element) -> list[dict]:
    """:func:`parse_loops` of a parsed URDF (its ``<robot>`` element)."""
    loops = []
    names = set()
    for el in root.findall("loop"):
        name = el.get("name")
        if not name:
            raise UrdfLoopError("a <loop> element has no name attribute")
        if name in names:
            raise UrdfLoopError(f"loop name {name!r} is used twice")
        names.add(name)
        kind = el.get("type", "spherical")
        if kind not in LOOP_TYPES:
            raise UrdfLoopError(f"loop {name!r}: type {kind!r} is not one of {LOOP_TYPES}")
        anchors = []
        for tag in ("link1", "link2"):
            sub = el.find(tag)
            if sub is None or not sub.get("link"):
                raise UrdfLoopError(f"loop {name!r}: missing <{tag} link=...> child")
            xyz = _vec(sub, "xyz", name)
            rpy = _vec(sub, "rpy", name)
            anchors.append((sub.get("link"), pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)))
        loops.append(
            {
                "name": name,
                "kind": kind,
                "link1": anchors[0][0],
                "anchor1": anchors[0][1],
                "link2": anchors[1][0],
                "anchor2": anchors[1][1],
            }
        )
    return loops


class ClosedLoopModel:
    """A Pinocchio tree model plus its loop closures.

    Attributes:
        model: The ``pin.Model`` of the spanning tree (with the anchor frames).
        loops: The :class:`LoopClosure` list, in URDF order.
        constraint_models: ``pin.StdVec_RigidConstraintModel`` of the closures.
        xml: The URDF text the model was built from.
        unlimited_joints: The joints the file gives no position limit (a ``<limit>``
            without ``lower`` and ``upper``: :mod:`itd_pin.model.urdf_inputs`).
    """

    def __init__(
        self,
        model: pin.Model,
        loops: list[LoopClosure],
        xml: str,
        unlimited_joints: tuple[str, ...] = (),
    ) -> None:
        self.model = model
        self.loops = loops
        self.xml = xml
        self.unlimited_joints = tuple(unlimited_joints)
        self.constraint_models = pin.StdVec_RigidConstraintModel()
        for loop in loops:
            f1 = model.frames[loop.frame1]
            f2 = model.frames[loop.frame2]
            ctype = (
                pin.ContactType.CONTACT_3D
                if loop.kind == "spherical"
                else pin.ContactType.CONTACT_6D
            )
            cm = pin.RigidConstraintModel(
                ctype,
                model,
                f1.parentJoint,
                f1.placement,
                f2.parentJoint,
                f2.placement,
                pin.ReferenceFrame.LOCAL,
            )
            cm.name = loop.name
            self.constraint_models.append(cm)
        self.n_constraints = int(sum(loop.size for loop in loops))

    def copy(self) -> ClosedLoopModel:
        """An independent copy: its own ``pin.Model`` (Pinocchio's copy, equal to this one:
        every algorithm gives the same numbers, bit for bit), constraint models and
        anchor placements, so that changing one (``model.gravity``, an inertia) leaves
        the other as it was; no URDF parsed again (a cache of built models hands out
        copies: ``Robot.closed_loop``)."""
        loops = [
            dataclasses.replace(loop, anchor1=pin.SE3(loop.anchor1), anchor2=pin.SE3(loop.anchor2))
            for loop in self.loops
        ]
        return ClosedLoopModel(pin.Model(self.model), loops, self.xml, self.unlimited_joints)

    def frame_id(self, name: str) -> int:
        """Id of the frame called ``name``.

        Raises:
            InvalidInputError: No such frame (the message lists similar names).
        """
        if not self.model.existFrame(name):
            names = [f.name for f in self.model.frames]
            close = [n for n in names if name.split("_")[0] in n][:8]
            raise InvalidInputError("frame", f"no frame {name!r}; similar: {close}")
        return self.model.getFrameId(name)

    def joint_id(self, name: str) -> int:
        """Id of the joint called ``name``.

        Raises:
            InvalidInputError: No such joint.
        """
        if not self.model.existJointName(name):
            raise InvalidInputError("joint", f"no joint {name!r}; joints: {list(self.model.names)}")
        return self.model.getJointId(name)


FRAME_PREFERENCE = (
    pin.FrameType.BODY,
    pin.FrameType.OP_FRAME,
    pin.FrameType.FIXED_JOINT,
    pin.FrameType.JOINT,
    pin.FrameType.SENSOR,
)


def find_frame(model: pin.Model, name: str) -> int | None:
    """Id of the frame called ``name`` (a link's body frame first, then operational frames,
    then joints: MJCF bodies and joints often share names), or ``None``."""
    for kind in FRAME_PREFERENCE:
        if model.existFrame(name, kind):
            return model.getFrameId(name, kind)
    return None


def loop_between_frames(
    model: pin.Model, name: str, kind: str, frame1: int, frame2: int
) -> LoopClosure:
    """A :class:`LoopClosure` joining two existing frames of ``model`` (no frame is added).

    The readers of other loop conventions (:mod:`itd_pin.model.extended_urdf`,
    :mod:`itd_pin.model.mjcf_reader`) describe their closures this way; the anchors
    are then the frames themselves (identity placements).
    """
    if kind not in LOOP_TYPES:
        raise UrdfLoopError(f"loop {name!r}: type {kind!r} is not one of {LOOP_TYPES}")
    return LoopClosure(
        name=name,
        kind=kind,
        link1=model.frames[frame1].name,
        link2=model.frames[frame2].name,
        anchor1=pin.SE3.Identity(),
        anchor2=pin.SE3.Identity(),
        frame1=int(frame1),
        frame2=int(frame2),
    )


def load_closed_loop_model(
    urdf: str | os.PathLike, root_joint: str | None = "free_flyer"
) -> ClosedLoopModel:
    """Build the Pinocchio model and the loop closures of a URDF with ``<loop>`` elements.

    Args:
        urdf: URDF XML text or a path to a ``.urdf`` file.
        root_joint: ``"free_flyer"`` (the root link moves freely in the world:
            a hand-held base) or ``None`` (root link fixed to the world).

    Returns:
        :class:`ClosedLoopModel`.

    Raises:
        InvalidInputError: Bad path or root joint.
        UrdfLoopError: A ``<loop>`` names a link that does not exist, or is malformed.
    """
    xml = _read_xml(urdf)
    source = str(urdf) if "<robot" not in str(urdf) else "<urdf string>"
    root = _root(xml, source)  # parsed once: the inertials, the limits, the loops
    _check_inertials_in(root, source)  # before urdfdom, which drops a NaN mass silently
    if root_joint == "free_flyer":
        model = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer(), "root_joint")
    elif root_joint is None:
        model = pin.buildModelFromXML(xml)
    else:
        raise InvalidInputError("root_joint", f"expected 'free_flyer' or None, got {root_joint!r}")
    unlimited = _unlimited_joints_in(root)
    unlimit(model, unlimited)
    loops = []
    for spec in _loops_in(root):
        frame_ids = []
        for k in (1, 2):
            link = spec[f"link{k}"]
            if not model.existFrame(link, pin.FrameType.BODY):
                raise UrdfLoopError(f"loop {spec['name']!r}: link {link!r} is not in the URDF")
            body = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
            placement = body.placement * spec[f"anchor{k}"]
            fid = model.addFrame(
                pin.Frame(
                    f"{spec['name']}_anchor{k}",
                    body.parentJoint,
                    model.getFrameId(link, pin.FrameType.BODY),
                    placement,
                    pin.FrameType.OP_FRAME,
                )
            )
            frame_ids.append(fid)
        loops.append(
            LoopClosure(
                name=spec["name"],
                kind=spec["kind"],
                link1=spec["link1"],
                link2=spec["link2"],
                anchor1=spec["anchor1"],
                anchor2=spec["anchor2"],
                frame1=frame_ids[0],
                frame2=frame_ids[1],
            )
        )
    return ClosedLoopModel(model, loops, xml, unlimited)
