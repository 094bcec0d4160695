r"""Fig. 6: how large are the Coriolis and centripetal forces against the inertial ones?

For a sinusoidal base rotation :math:`\theta(t) = \theta_0 \sin\omega t` about the
x axis through a pivot at height :math:`h` above the slider joints, with the
tool held still, the feed-forward force on an actuator splits (eqs. 8–19) into

* inertial parts (tool and slider acceleration, eqs. 8, 16, 19), linear in the
  angular acceleration: :math:`F_I = c_I(h)\,\ddot\theta`;
* centripetal and Coriolis parts (eqs. 9–11), quadratic in the rate:
  :math:`F_V = c_V(h)\,\dot\theta^2`,

to first order in :math:`\theta_0` (the pose barely moves). The base point
under a slider joint moves by :math:`\alpha \times (r - p)`, linear in the pivot
:math:`p`, so :math:`c_I(h)` and :math:`c_V(h)` are linear in :math:`h`. With
:math:`\ddot\theta = -\theta_0\omega^2 \sin\omega t` and
:math:`\dot\theta^2 = \theta_0^2\omega^2\cos^2\omega t`, the RMS values over a
period (:math:`1/\sqrt2` and :math:`\sqrt{3/8}`) give

.. math::

   \frac{\mathrm{RMS}\,F_V}{\mathrm{RMS}\,F_I} = \theta_0\,\frac{\sqrt3}{2}
   \left|\frac{c_V(h)}{c_I(h)}\right| ,

independent of ω: a small multiple of θ₀ times a geometry factor with a pole
where the inertial force on that actuator vanishes (the pivot at the height
where the rotation's tangential accelerations cancel) and a zero where the
velocity terms do. :func:`force_coefficients` evaluates :math:`c_I, c_V` with the
closed-form inverse dynamics at the home pose for a unit angular acceleration
and a unit angular rate.

**Two conventions** (``velocity=``). The paper's Fig. 6 names the centripetal and
Coriolis forces, eqs. (9)–(11): :data:`VELOCITY`. The closed form has one more force
quadratic in the rate, the normal acceleration of the struts' rotation, eq. (15)
(:data:`VELOCITY_WITH_NORMAL`). It grows with the square of the strut's relative velocity,
which is linear in the pivot height, so with it :math:`c_V(h)` is quadratic in :math:`h`
(without it, linear). :func:`ratio_curve` interpolates :math:`c_V` through three heights
(exact for both) and :math:`c_I` through two.
"""

from __future__ import annotations

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.robots.itd2.robot import Robot
from itd_pin.state import BodyState

INERTIAL = ("tool_inertial", "slider_inertial")
VELOCITY = ("coriolis", "centripetal")
"""The paper's velocity forces, eqs. (9)–(11)."""
VELOCITY_WITH_NORMAL = (*VELOCITY, "normal")
"""…and the struts' normal acceleration, eq. (15) (module doc: the two conventions)."""


def pivot_point(robot: Robot, height: float) -> np.ndarray:
    """[m] the pivot in the base (at rest = world) at ``height`` above the slider joints."""
    if not (isinstance(height, (int, float)) and np.isfinite(height)):
        raise InvalidInputError("pivot_height", f"expected a finite number [m], got {height!r}")
    z = float(np.mean(robot.params.slider_home_z))
    return np.array([0.0, 0.0, z + float(height)])


def force_coefficients(
    robot: Robot, height: float, actuator: int = 0, velocity: tuple[str, ...] = VELOCITY
) -> tuple[float, float]:
    r"""``(c_I, c_V)``: actuator ``actuator``'s inertial force per unit angular acceleration
    [N s²/rad] and velocity force (the components ``velocity``: :data:`VELOCITY` or
    :data:`VELOCITY_WITH_NORMAL`) per unit squared rate [N s²/rad²], for a base rotating
    about x through the pivot at ``height`` [m] above the slider joints."""
    p = pivot_point(robot, height)
    tool = BodyState.at_rest(robot.params.tool_home_in_base)
    lever = -p  # base origin relative to the pivot
    ex = np.array([1.0, 0.0, 0.0])

    def parts(twist, acc, names):
        base = BodyState(np.eye(4), twist, acc)
        comps = robot.actuator_forces(tool, base, "closed_form", check_limits=False).components
        return float(sum(np.asarray(comps[k])[actuator] for k in names))

    c_i = parts(np.zeros(6), np.r_[np.cross(ex, lever), ex], INERTIAL)
    w_r = np.cross(ex, lever)
    c_v = parts(np.r_[w_r, ex], np.r_[np.cross(ex, w_r), np.zeros(3)], velocity)
    return c_i, c_v


def velocity_to_inertial_ratio(
    robot: Robot,
    amplitude: float,
    height: float,
    actuator: int = 0,
    velocity: tuple[str, ...] = VELOCITY,
) -> float:
    r"""RMS velocity force (``velocity``'s components) / RMS inertial force, first order in
    ``amplitude`` θ₀ [rad]: :math:`\theta_0 (\sqrt3/2) |c_V/c_I|` (module doc)."""
    if not (isinstance(amplitude, (int, float)) and np.isfinite(amplitude) and amplitude > 0):
        raise InvalidInputError("amplitude", f"must be > 0 rad, got {amplitude!r}")
    c_i, c_v = force_coefficients(robot, height, actuator, velocity)
    return float(amplitude * np.sqrt(3.0) / 2.0 * abs(c_v / c_i)) if c_i else float("inf")


def ratio_curve(
    robot: Robot,
    amplitude: float,
    heights: np.ndarray,
    actuator: int = 0,
    velocity: tuple[str, ...] = VELOCITY,
) -> np.ndarray:
    """The first-order ratio at many pivot heights [m] (``c_I`` is linear in h, ``c_V`` at
    most quadratic: three evaluations, then exact interpolation)."""
    h = np.asarray(heights, dtype=float)
    (i0, v0), (i1, v1), (_, vm) = (
        force_coefficients(robot, x, actuator, velocity) for x in (0.0, 1.0, -1.0)
    )
    c_i, c_v = i0 + h * (i1 - i0), v0 + h * (v1 - v0)
    # the parabola through (-1, vm), (0, v0), (1, v1): the line plus its second difference
    # (zero, to rounding, without the normal term)
    c_v = c_v + h * (h - 1.0) / 2.0 * (v1 - 2.0 * v0 + vm)
    with np.errstate(divide="ignore"):
        return amplitude * np.sqrt(3.0) / 2.0 * np.abs(c_v) / np.abs(c_i)


def same_order_band(
    robot: Robot,
    amplitude: float,
    threshold: float = 0.3,
    span: tuple[float, float] = (-0.2, 0.3),
    actuator: int = 0,
    velocity: tuple[str, ...] = VELOCITY,
) -> tuple[float, float] | None:
    """[m] the range of pivot heights where the ratio is at least ``threshold`` ("same
    order"), searched in ``span`` at 10 µm; ``None`` if nowhere (with
    :data:`VELOCITY_WITH_NORMAL` the set is not one interval: the band's ends are those of
    the heights that reach it)."""
    h = np.arange(span[0], span[1], 1e-5)
    ok = h[ratio_curve(robot, amplitude, h, actuator, velocity) >= threshold]
    return (float(ok.min()), float(ok.max())) if ok.size else None


def crossings(
    robot: Robot,
    amplitude: float,
    level: float,
    span: tuple[float, float],
    actuator: int = 0,
    velocity: tuple[str, ...] = VELOCITY,
) -> list[float]:
    """[m] the pivot heights in ``span`` where the first-order ratio crosses ``level`` (at
    10 µm; the pole, where it jumps to infinity, included)."""
    h = np.arange(span[0], span[1], 1e-5)
    above = ratio_curve(robot, amplitude, h, actuator, velocity) >= level
    k = np.flatnonzero(above[1:] != above[:-1])
    return [float(0.5 * (h[i] + h[i + 1])) for i in k]


__all__ = [
    "VELOCITY",
    "VELOCITY_WITH_NORMAL",
    "crossings",
    "force_coefficients",
    "pivot_point",
    "ratio_curve",
    "same_order_band",
    "velocity_to_inertial_ratio",
]
