"""The checks :class:`~itd_pin.robots.itd2.params.RobotParams` runs on itself: each field
converted (:func:`frozen_array`, :func:`real_number`), then the mechanism's rules
(:func:`check_params`). Every failure is an :class:`~itd_pin.exceptions.InvalidParameterError`
naming the field. (The rules take the parameters unannotated: ``params.py`` imports this
module, so it cannot import ``RobotParams`` back without a cycle.)"""

from __future__ import annotations

import numpy as np

from itd_pin.exceptions import InvalidParameterError

# A strut whose slider-to-tool-joint vector is this close to horizontal at home
# (|r_st,z| / l below this) is refused: the slider could not push the tool.
_MIN_HOME_STRUT_Z_RATIO = 0.1

# A layout whose scaled actuator Jacobian at home is worse conditioned than this is refused.
_MAX_HOME_CONDITION = 1e4


def frozen_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a read-only float array of ``shape``, finite, or the field's error."""
    try:
        kind = np.asarray(value).dtype.kind
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(name, f"not numeric ({exc})") from None
    if kind not in "iuf":  # strings, booleans and objects are not numbers here
        raise InvalidParameterError(name, f"not numeric (got {np.asarray(value).dtype} data)")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(name, f"not numeric ({exc})") from None
    if arr.shape != shape:
        raise InvalidParameterError(name, f"expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, "contains NaN or inf")
    arr.setflags(write=False)
    return arr


def check_inertia(inertia: np.ndarray, name: str) -> None:
    """Check a rotational inertia about the centre of mass (3x3) [kg m^2]: symmetric,
    positive semi-definite, and its principal moments meet the triangle inequality."""
    if np.abs(inertia - inertia.T).max() > 1e-12 * max(1.0, np.abs(inertia).max()):
        raise InvalidParameterError(name, "inertia matrix must be symmetric")
    eig = np.linalg.eigvalsh(inertia)
    scale = max(float(np.abs(eig).max()), 1e-300)
    if eig.min() < -1e-12 * scale:
        raise InvalidParameterError(
            name, f"inertia must be positive semi-definite, eigenvalues {eig} [kg m^2]"
        )
    a, b, c = np.sort(eig)
    if a + b < c - 1e-9 * scale:
        raise InvalidParameterError(
            name,
            f"principal moments {eig} [kg m^2] violate the triangle inequality "
            "(I1 + I2 >= I3): no physical body has them",
        )


def real_number(value: object, name: str) -> float:
    """``value`` as a finite float, or the field's error (a string or a boolean is refused:
    ``float("1")`` and ``float(True)`` would pass)."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise InvalidParameterError(name, f"expected a number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, f"expected a number, got {value!r}") from None
    if not np.isfinite(value):
        raise InvalidParameterError(name, f"must be finite, got {value}")
    return value


def check_params(p) -> None:
    """Every rule a :class:`~itd_pin.robots.itd2.params.RobotParams` must meet (after its
    fields are converted): positive masses and lengths, physical inertias, strokes about
    home, a rigid home pose, and struts that assemble and control the tool at home.

    Raises:
        InvalidParameterError: The first rule broken, naming the field.
    """
    if p.base_mass <= 0:
        raise InvalidParameterError("base_mass", f"must be > 0 kg, got {p.base_mass}")
    if p.tool_mass <= 0:
        raise InvalidParameterError("tool_mass", f"must be > 0 kg, got {p.tool_mass}")
    for name in ("slider_masses",):
        arr = getattr(p, name)
        if np.any(arr <= 0):
            i = int(np.argmax(arr <= 0))
            raise InvalidParameterError(name, f"entry {i} must be > 0 kg, got {arr[i]}")
    if np.any(p.strut_masses < 0):
        i = int(np.argmax(p.strut_masses < 0))
        raise InvalidParameterError(
            "strut_masses", f"entry {i} must be >= 0 kg, got {p.strut_masses[i]}"
        )
    if np.any(p.strut_lengths <= 0):
        i = int(np.argmax(p.strut_lengths <= 0))
        raise InvalidParameterError(
            "strut_lengths", f"entry {i} must be > 0 m, got {p.strut_lengths[i]}"
        )
    if np.any(p.strut_radii <= 0):
        i = int(np.argmax(p.strut_radii <= 0))
        raise InvalidParameterError(
            "strut_radii", f"entry {i} must be > 0 m, got {p.strut_radii[i]}"
        )
    if not np.all(np.isin(p.assembly_mode, (-1.0, 1.0))):
        raise InvalidParameterError(
            "assembly_mode", f"entries must be +1 or -1, got {p.assembly_mode.tolist()}"
        )
    check_inertia(p.base_inertia, "base_inertia")
    check_inertia(p.tool_inertia, "tool_inertia")
    for i in range(len(p.strut_lengths)):
        check_inertia(p.slider_inertias[i], f"slider_inertias[{i}]")
    if np.any(p.stroke_min > 0) or np.any(p.stroke_max < 0):
        raise InvalidParameterError(
            "stroke_min/stroke_max",
            "the home position q = 0 must lie inside every stroke "
            f"(stroke_min = {p.stroke_min.tolist()}, "
            f"stroke_max = {p.stroke_max.tolist()})",
        )
    if np.any(p.stroke_max <= p.stroke_min):
        raise InvalidParameterError("stroke_max", "must exceed stroke_min for every slider")
    for name in ("actuator_force_limit", "slider_velocity_limit", "housing_radius"):
        if getattr(p, name) <= 0:
            raise InvalidParameterError(name, f"must be > 0, got {getattr(p, name)}")
    if p.drill_length < 0:
        raise InvalidParameterError("drill_length", f"must be >= 0 m, got {p.drill_length}")
    if np.any(p.workspace_translation < 0) or np.any(p.workspace_rotation < 0):
        raise InvalidParameterError("workspace_*", "half-ranges must be >= 0")
    home = p.tool_home_in_base
    rot = home[:3, :3]
    if (
        np.abs(home[3] - [0, 0, 0, 1]).max() > 1e-12
        or np.abs(rot.T @ rot - np.eye(3)).max() > 1e-9
        or np.linalg.det(rot) < 0
    ):
        raise InvalidParameterError(
            "tool_home_in_base", "must be a homogeneous rigid transform (4x4, proper rotation)"
        )
    check_home_assembly(p)
    check_home_conditioning(p)


def check_home_conditioning(p) -> None:
    """The actuators must control all six tool coordinates at home."""
    home = p.tool_home_in_base
    rho = p.tool_joints @ home[:3, :3].T
    r_t = home[:3, 3] + rho
    r_st = p.slider_home_in_base - r_t
    jac = np.hstack([r_st, np.cross(rho, r_st)]) / r_st[:, 2:3]
    length = max(float(np.mean(np.linalg.norm(p.tool_joints, axis=1))), 1e-9)
    jac[:, 3:] /= length
    cond = float(np.linalg.cond(jac))
    if not np.isfinite(cond) or cond > _MAX_HOME_CONDITION:
        raise InvalidParameterError(
            "layout",
            f"the struts do not control every tool direction at home (condition number "
            f"{cond:.3g} > {_MAX_HOME_CONDITION:g}): skew the tool joints against the "
            "slider guides so that the six strut lines are independent",
        )


def check_home_assembly(p) -> None:
    """The struts must assemble at home with the sliders at ``q = 0``."""
    home = p.tool_home_in_base
    tool_joints_in_base = home[:3, 3] + p.tool_joints @ home[:3, :3].T
    d_xy = p.slider_guides_xy - tool_joints_in_base[:, :2]
    rz2 = p.strut_lengths**2 - np.sum(d_xy**2, axis=1)
    for i in range(len(p.strut_lengths)):
        if rz2[i] <= (_MIN_HOME_STRUT_Z_RATIO * p.strut_lengths[i]) ** 2:
            reach = float(np.linalg.norm(d_xy[i]))
            raise InvalidParameterError(
                "strut_lengths",
                f"strut {i} cannot assemble at home: horizontal slider-to-tool-joint "
                f"distance {reach:.6g} m against length {p.strut_lengths[i]:.6g} m "
                f"(need |r_st,z| >= {_MIN_HOME_STRUT_Z_RATIO} l)",
            )
        rz = p.assembly_mode[i] * np.sqrt(rz2[i])
        z_expected = tool_joints_in_base[i, 2] + rz  # eq. (4)
        if abs(z_expected - p.slider_home_z[i]) > 1e-9:
            raise InvalidParameterError(
                "slider_home_z",
                f"slider {i}: home z {p.slider_home_z[i]:.9g} m does not close strut {i} "
                f"at the home tool pose (eq. 4 gives {z_expected:.9g} m); use "
                "RobotParams.from_layout(...) or recompute slider_home_z",
            )
