"""What a URDF means that urdfdom does not say: unlimited joints and physical inertias.

Pinocchio reads a URDF through urdfdom, which loses two things the raw XML still holds:

* **No position limit.** ``<limit effort="1" velocity="20"/>`` without ``lower`` and
  ``upper`` is read as the range [0, 0]; every exporter that writes it (Onshape's, the
  robots of Gepetto's example-parallel-robots) means "no position limit" (URDF requires
  ``<limit>`` on a revolute or prismatic joint for its effort and velocity). A joint whose
  ``<limit>`` has *neither* attribute is made unlimited here (Pinocchio's own "no limit",
  the largest double); one attribute alone keeps urdfdom's reading of the other (0).
* **Unphysical inertias.** urdfdom drops ``mass="nan"`` silently (two lines on stderr)
  and accepts a negative mass. Every ``<inertial>`` is checked as example-robot-data's
  tests check theirs: a finite mass >= 0, a finite, positive semi-definite rotational
  inertia whose principal moments satisfy the triangle inequalities
  (:math:`I_1 + I_2 \\ge I_3`), and no rotational inertia without mass. Massless and point
  links (mass 0 or 1e-9, zero inertia: the frames the exporters write for loop anchors)
  are physical limits and accepted; Pinocchio merges them into their parents.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from lxml import etree

from itd_pin.exceptions import InertialError, UrdfLoopError

INERTIA_RTOL = 1e-9
"""Relative tolerance of the inertia checks (eigenvalues, triangle inequalities), against
the largest principal moment: the six digits an exporter writes are not exact."""
LIMITED_TYPES = ("revolute", "prismatic")
NO_LIMIT_VALUE = np.finfo(float).max
"""Pinocchio's "no position limit" (its default bounds)."""


def _root(xml: str, source: str) -> etree._Element:
    try:
        return etree.fromstring(xml.encode())
    except etree.XMLSyntaxError as exc:
        raise UrdfLoopError(f"{source}: not valid XML ({exc})") from None


def _number(element: etree._Element, attr: str, link: str, source: str) -> float:
    text = element.get(attr, "0")
    try:
        return float(text)
    except ValueError:
        raise InertialError(
            link, source, f"<{element.tag} {attr}={text!r}> is not a number"
        ) from None


def check_inertials(xml: str, source: str) -> None:
    """Refuse a URDF whose ``<inertial>`` elements are not physical (module docstring).

    Args:
        xml: The URDF text.
        source: Its file, for the message.

    Raises:
        InertialError: The first offending link, naming it, the file and what is wrong.
    """
    _check_inertials_in(_root(xml, source), source)


def _check_inertials_in(root: etree._Element, source: str) -> None:
    """:func:`check_inertials` of a parsed URDF (its ``<robot>`` element): every link's
    inertia checked in one batch first, the links one by one (the first offender's error)
    only where some link is not physical."""
    links = root.findall("link")
    if _all_physical(links):
        return
    for link in links:
        name = link.get("name", "?")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        mass = 0.0 if mass_el is None else _number(mass_el, "value", name, source)
        if not np.isfinite(mass) or mass < 0:
            raise InertialError(name, source, f"mass {mass!r} kg: must be finite and >= 0")
        inertia = inertial.find("inertia")
        values = {k: 0.0 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        if inertia is not None:
            values = {k: _number(inertia, k, name, source) for k in values}
        if not all(np.isfinite(list(values.values()))):
            raise InertialError(name, source, f"inertia {values} kg m^2: must be finite")
        tensor = np.array(
            [
                [values["ixx"], values["ixy"], values["ixz"]],
                [values["ixy"], values["iyy"], values["iyz"]],
                [values["ixz"], values["iyz"], values["izz"]],
            ]
        )
        problem = inertia_problem(mass, tensor)
        if problem:
            raise InertialError(name, source, f"inertia {values} kg m^2: {problem}")


def _all_physical(links: list) -> bool:
    """Whether no link of ``links`` has an ``<inertial>`` :func:`check_inertials` refuses:
    :func:`inertia_problem`'s tests on every link at once, the same arithmetic element by
    element (``eigvalsh`` of the stack is each matrix's), so ``True`` only where each link
    passes them; ``False`` also where a number does not parse (the caller's loop says it)."""
    masses, tensors = [], []
    try:
        for link in links:
            inertial = link.find("inertial")
            if inertial is None:
                continue
            mass_el = inertial.find("mass")
            masses.append(0.0 if mass_el is None else float(mass_el.get("value", "0")))
            inertia = inertial.find("inertia")
            v = [0.0] * 6 if inertia is None else [float(inertia.get(k, "0")) for k in _KEYS]
            tensors.append([[v[0], v[1], v[2]], [v[1], v[3], v[4]], [v[2], v[4], v[5]]])
    except ValueError:
        return False
    if not masses:
        return True
    mass, tensor = np.array(masses), np.array(tensors)
    if not (np.all(np.isfinite(mass)) and np.all(mass >= 0) and np.all(np.isfinite(tensor))):
        return False
    size = np.maximum(np.abs(tensor).max(axis=(1, 2)), 1e-300)
    if np.any(np.abs(tensor - tensor.transpose(0, 2, 1)).max(axis=(1, 2)) > INERTIA_RTOL * size):
        return False
    moments = np.linalg.eigvalsh(tensor)  # ascending, each row
    scale = np.maximum(np.abs(moments).max(axis=1), 1e-300)
    return not (
        np.any(moments[:, 0] < -INERTIA_RTOL * scale)
        or np.any(moments[:, 0] + moments[:, 1] < moments[:, 2] - INERTIA_RTOL * scale)
        or np.any((mass == 0) & (moments[:, 2] > 0))
    )


_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def inertia_problem(mass: float, tensor: np.ndarray) -> str | None:
    """What makes ``mass`` [kg] and the rotational inertia ``tensor`` (3, 3) [kg m^2] about
    the centre of mass unphysical (module docstring), or ``None``."""
    if not np.isfinite(mass) or mass < 0:
        return f"mass {mass!r} kg: must be finite and >= 0"
    if not np.all(np.isfinite(tensor)):
        return "must be finite"
    if np.abs(tensor - tensor.T).max() > INERTIA_RTOL * max(np.abs(tensor).max(), 1e-300):
        return "not symmetric"
    moments = np.linalg.eigvalsh(tensor)  # ascending
    scale = max(abs(moments).max(), 1e-300)
    if moments[0] < -INERTIA_RTOL * scale:
        return f"not positive semi-definite (principal moments {_shown(moments)})"
    if moments[0] + moments[1] < moments[2] - INERTIA_RTOL * scale:
        return (
            f"principal moments {_shown(moments)} break the triangle inequality I1 + I2 >= I3 (no "
            "rigid body has them)"
        )
    if mass == 0 and moments[2] > 0:
        return "mass 0 with a rotational inertia"
    return None


def _shown(moments: np.ndarray) -> str:
    """The principal moments as a message prints them (formatted only for a message: numpy's
    array printing costs ~0.1 ms, 42 times per ITD II load)."""
    return np.array2string(moments, precision=6)


def check_model_inertias(model: pin.Model, source: str) -> None:
    """:func:`inertia_problem` on every body of a built ``model`` (an MJCF's, where the
    XML is not read here), named by its body frame.

    Raises:
        InertialError: The first offending body.
    """
    for j in range(1, model.njoints):
        body = model.inertias[j]
        tensor = np.array(body.inertia)
        problem = inertia_problem(float(body.mass), tensor)
        if problem:
            names = [
                f.name for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY
            ]
            name = names[0] if names else model.names[j]
            raise InertialError(name, source, f"inertia {tensor.tolist()} kg m^2: {problem}")


def unlimited_joints(xml: str, source: str = "<urdf string>") -> tuple[str, ...]:
    """Names of the revolute and prismatic joints whose ``<limit>`` has neither ``lower``
    nor ``upper`` (no position limit, as the file means it), in file order."""
    return _unlimited_joints_in(_root(xml, source))


def _unlimited_joints_in(root: etree._Element) -> tuple[str, ...]:
    """:func:`unlimited_joints` of a parsed URDF (its ``<robot>`` element)."""
    names = []
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if joint.get("type") in LIMITED_TYPES and limit is not None:
            if limit.get("lower") is None and limit.get("upper") is None:
                names.append(joint.get("name"))
    return tuple(names)


def unlimit(model: pin.Model, joint_names: tuple[str, ...]) -> None:
    """Give the joints ``joint_names`` of ``model`` no position limit (in place; names that
    are not joints of ``model`` any more, e.g. re-typed, are skipped)."""
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for name in joint_names:
        if not model.existJointName(name):
            continue
        joint = model.joints[model.getJointId(name)]
        lower[joint.idx_q : joint.idx_q + joint.nq] = -NO_LIMIT_VALUE
        upper[joint.idx_q : joint.idx_q + joint.nq] = NO_LIMIT_VALUE
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
