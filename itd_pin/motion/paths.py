"""Tool paths: a hold (:class:`StaticPose`), the circle (ballbar) test and a straight line,
with smooth (quintic) starts."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion.base import _center, _finite
from itd_pin.state import BodyState


@dataclass(frozen=True, eq=False)
class StaticPose:
    """A body at rest at ``pose`` (4x4, world)."""

    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    max_frequency: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _center(self.pose))
        object.__setattr__(self, "_state", BodyState.at_rest(self.pose))

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        return self._state

    def states(self, times: np.ndarray) -> BodyState:
        """:meth:`state` at every one of ``times`` (N,) [s], batched."""
        n = np.asarray(times).shape[0]
        zeros = np.zeros((n, 6))
        return BodyState._unchecked(np.repeat(self.pose[None], n, axis=0), zeros, zeros.copy())


def _smoothstep(u: float) -> tuple[float, float, float]:
    """Quintic ramp s(u) = 10u³ − 15u⁴ + 6u⁵ on [0, 1] and its two derivatives (0 outside)."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (
        u**3 * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * (1.0 - u) ** 2,
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
    )


def _ramped_progress(t: float, speed: float, ramp: float) -> tuple[float, float, float]:
    """Arc length s(t) [m] whose speed ramps smoothly from 0 to ``speed`` over ``ramp`` [s].

    ``ds/dt = speed · smoothstep(t / ramp)``; the integral is analytic.
    """
    if ramp <= 0.0:
        return speed * max(t, 0.0), speed if t > 0 else 0.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    u = min(t / ramp, 1.0)
    # ∫_0^u smoothstep = u^4 (5/2 − 3u + u²)
    integral = u**4 * (2.5 - 3.0 * u + u * u)
    sv, dsv, _ = _smoothstep(t / ramp)
    s = speed * ramp * integral + (speed * (t - ramp) if t > ramp else 0.0)
    return s, speed * sv, speed * dsv / ramp


@dataclass(frozen=True, eq=False)
class CirclePath:
    """The circle (ballbar) test: the tool point runs round a circle at a feed speed.

    The circle lies in the x-y plane of ``start`` (the tool's pose at t = 0)
    and passes through its origin: centre = start origin − radius · start x-axis.
    The feed speed ramps up smoothly (quintic) over ``ramp`` [s]; the
    orientation stays that of ``start``.

    Attributes:
        start: (4, 4) tool pose in the world at t = 0.
        radius: [m] circle radius.
        speed: [m/s] feed speed (the paper: 0.1 m/s).
        ramp: [s] duration of the smooth start.
    """

    start: np.ndarray
    radius: float = 0.01
    speed: float = 0.1
    ramp: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _center(self.start))
        for name, low, strict in (
            ("radius", 0.0, True),
            ("speed", 0.0, True),
            ("ramp", 0.0, False),
        ):
            value = _finite(getattr(self, name), name)
            if value < low or (strict and value == low):
                raise InvalidInputError(
                    name, f"must be {'>' if strict else '>='} {low:g}, got {value}"
                )
            object.__setattr__(self, name, value)
        with np.errstate(all="ignore"):  # the path's peak acceleration must be a number
            v, r, ramp = np.float64(self.speed), np.float64(self.radius), np.float64(self.ramp)
            peak = v * v / r + (v / ramp if ramp > 0 else 0.0) + v * v / (r * max(ramp, 1.0))
        if not np.isfinite(peak):
            raise InvalidInputError(
                "speed",
                f"{self.speed:.3g} m/s round a {self.radius:.3g} m circle gives an acceleration "
                "beyond floating point; give a physical feed speed",
            )

    @property
    def center_point(self) -> np.ndarray:
        """(3,) [m] circle centre in the world."""
        return self.start[:3, 3] - self.radius * self.start[:3, 0]

    @property
    def max_frequency(self) -> float:
        """[Hz] revolution frequency."""
        return self.speed / (2.0 * np.pi * self.radius)

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        s, ds, dds = _ramped_progress(t, self.speed, self.ramp)
        r = self.radius
        phi = s / r
        ex, ey = self.start[:3, 0], self.start[:3, 1]
        c, sn = np.cos(phi), np.sin(phi)
        pose = self.start.copy()
        pose[:3, 3] = self.center_point + r * (c * ex + sn * ey)
        tangent, inward = -sn * ex + c * ey, c * ex + sn * ey
        vel = ds * tangent
        acc = dds * tangent - (ds * ds / r) * inward  # = r phi'' t - r phi'^2 n, no overflow
        return BodyState._unchecked(pose, np.r_[vel, np.zeros(3)], np.r_[acc, np.zeros(3)])

    def radial_error(self, points: np.ndarray) -> np.ndarray:
        """(n,) [m] distance of ``points`` (n, 3) from the circle (in-plane radius error
        and out-of-plane offset combined)."""
        d = np.asarray(points, dtype=float) - self.center_point
        normal = self.start[:3, 2]
        out = d @ normal
        in_plane = d - np.outer(out, normal)
        return np.hypot(np.linalg.norm(in_plane, axis=1) - self.radius, out)


@dataclass(frozen=True, eq=False)
class LinePath:
    """A straight line of ``length`` [m] along ``direction`` (world) from ``start``,
    with a smooth (quintic) velocity profile over ``duration`` [s]; orientation fixed."""

    start: np.ndarray
    direction: np.ndarray
    length: float
    duration: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _center(self.start))
        d = as_float_array(self.direction, "direction", (3,))
        if np.linalg.norm(d) == 0:
            raise InvalidInputError("direction", "must be a non-zero vector")
        object.__setattr__(self, "direction", d / np.linalg.norm(d))
        object.__setattr__(self, "length", _finite(self.length, "length"))
        if not _finite(self.duration, "duration") > 0:
            raise InvalidInputError("duration", f"must be > 0 s, got {self.duration}")

    @property
    def max_frequency(self) -> float:
        """[Hz] one over the path's duration."""
        return 1.0 / self.duration

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        s, ds, dds = _smoothstep(t / self.duration)
        pose = self.start.copy()
        pose[:3, 3] = self.start[:3, 3] + self.length * s * self.direction
        vel = self.length * ds / self.duration * self.direction
        acc = self.length * dds / self.duration**2 * self.direction
        return BodyState._unchecked(pose, np.r_[vel, np.zeros(3)], np.r_[acc, np.zeros(3)])
