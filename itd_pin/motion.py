r"""Prescribed rigid-body motions with exact derivatives (hand motion of the base, tool paths).

A motion is any object with ``state(t) -> BodyState`` (pose, twist and
acceleration in the world, see ``docs/CONVENTIONS.md``) and a
``max_frequency`` [Hz] attribute (the highest frequency it contains, used to
check that a simulation step resolves it). Every generator here gives the
twist and acceleration analytically, not by differencing.

Rotations are parametrised by fixed zyx Euler angles about a centre pose:
``R(t) = R_c · Rz(ψ) Ry(θ) Rx(φ)``. With the current axes ``u_z = R_c e_z``,
``u_y = R_c Rz e_y``, ``u_x = R_c Rz Ry e_x``:

.. math::
    \omega = \dot\psi u_z + \dot\theta u_y + \dot\phi u_x, \qquad
    \dot\omega = \ddot\psi u_z + \ddot\theta u_y + \ddot\phi u_x
      + \dot\theta\,(\dot\psi u_z) \times u_y
      + \dot\phi\,(\dot\psi u_z + \dot\theta u_y) \times u_x .
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, check_homogeneous, finite_real
from itd_pin.exceptions import InvalidInputError
from itd_pin.state import BodyState

AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Axis names: translations along, then rotations about, the centre pose's axes."""


class Motion(Protocol):
    """What a prescribed motion provides."""

    max_frequency: float

    def state(self, t: float) -> BodyState:
        """Pose, twist and acceleration at time ``t`` [s]."""
        ...


def _euler_state(center: np.ndarray, offset, d_offset, dd_offset) -> BodyState:
    """Compose the centre pose with a translation and zyx-Euler offset and their derivatives.

    ``offset`` = (x, y, z, roll φ, pitch θ, yaw ψ) with the translation in the
    centre's axes; the same for the first and second time derivatives.
    """
    rc = center[:3, :3]
    phi, theta, psi = offset[3], offset[4], offset[5]
    dphi, dtheta, dpsi = d_offset[3], d_offset[4], d_offset[5]
    rz = pin.rpy.rpyToMatrix(0.0, 0.0, psi)
    ry = pin.rpy.rpyToMatrix(0.0, theta, 0.0)
    u_z = rc[:, 2]
    u_y = rc @ rz[:, 1]
    u_x = rc @ rz @ ry[:, 0]
    omega = dpsi * u_z + dtheta * u_y + dphi * u_x
    w_zy = dpsi * u_z + dtheta * u_y
    alpha = (
        dd_offset[5] * u_z
        + dd_offset[4] * u_y
        + dd_offset[3] * u_x
        + dtheta * np.cross(dpsi * u_z, u_y)
        + dphi * np.cross(w_zy, u_x)
    )
    pose = np.eye(4)
    pose[:3, :3] = rc @ pin.rpy.rpyToMatrix(phi, theta, psi)
    pose[:3, 3] = center[:3, 3] + rc @ offset[:3]
    twist = np.r_[rc @ d_offset[:3], omega]
    acc = np.r_[rc @ dd_offset[:3], alpha]
    # finite and rigid by construction (validated parameters, exact rotations)
    return BodyState._unchecked(pose, twist, acc)


def _euler_states(center: np.ndarray, offset, d_offset, dd_offset) -> BodyState:
    """:func:`_euler_state` for (N, 6) offsets and derivatives, batched (same maths)."""
    from scipy.spatial.transform import Rotation

    rc = center[:3, :3]
    phi, theta, psi = offset[:, 3], offset[:, 4], offset[:, 5]
    dphi, dtheta, dpsi = d_offset[:, 3:4], d_offset[:, 4:5], d_offset[:, 5:6]
    u_z = np.broadcast_to(rc[:, 2], (len(phi), 3))
    # rc Rz(psi) e_y and rc Rz(psi) Ry(theta) e_x
    u_y = np.c_[-np.sin(psi), np.cos(psi), np.zeros_like(psi)] @ rc.T
    ct = np.cos(theta)
    u_x = np.c_[np.cos(psi) * ct, np.sin(psi) * ct, -np.sin(theta)] @ rc.T
    omega = dpsi * u_z + dtheta * u_y + dphi * u_x
    w_zy = dpsi * u_z + dtheta * u_y
    alpha = (
        dd_offset[:, 5:6] * u_z
        + dd_offset[:, 4:5] * u_y
        + dd_offset[:, 3:4] * u_x
        + dtheta * np.cross(dpsi * u_z, u_y)
        + dphi * np.cross(w_zy, u_x)
    )
    pose = np.zeros((len(phi), 4, 4))
    # rpyToMatrix(phi, theta, psi) = Rz(psi) Ry(theta) Rx(phi)
    angles = np.c_[psi, theta, phi]
    if angles.any():
        pose[:, :3, :3] = rc @ Rotation.from_euler("ZYX", angles).as_matrix()
    else:  # no rotation (a translational stimulus): scipy's own matrix for zero angles,
        # and its product with the centre's rotation once (the same stacked product)
        if "ZYX" not in _ZERO_EULER:
            _ZERO_EULER["ZYX"] = _zero_euler()
        pose[:, :3, :3] = rc @ _ZERO_EULER["ZYX"][None]
    pose[:, :3, 3] = center[:3, 3] + offset[:, :3] @ rc.T
    pose[:, 3, 3] = 1.0
    twist = np.c_[d_offset[:, :3] @ rc.T, omega]
    acc = np.c_[dd_offset[:, :3] @ rc.T, alpha]
    return BodyState._unchecked(pose, twist, acc)


_ZERO_EULER: dict = {}


def _zero_euler() -> np.ndarray:
    """``Rotation.from_euler("ZYX", 0).as_matrix()``: the batch's rotation when no sample
    rotates (computed once; converting thousands of zero angles cost ~1 µs each)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("ZYX", np.zeros((1, 3))).as_matrix()[0]


def sample(motion, times) -> BodyState:
    """The states of ``motion`` at ``times`` (N,) [s], batched.

    One vectorised evaluation where the motion has ``states`` (sines, static poses); one
    :meth:`Motion.state` call per time otherwise. Raises what ``state`` raises.
    """
    times = np.asarray(times, dtype=float)
    states = getattr(motion, "states", None)
    if states is not None:
        return states(times)
    rows = [motion.state(float(t)) for t in times]
    return BodyState._unchecked(
        np.array([r.pose for r in rows]).reshape(-1, 4, 4),
        np.array([r.twist for r in rows]).reshape(-1, 6),
        np.array([r.acceleration for r in rows]).reshape(-1, 6),
    )


def _finite(value, name: str) -> float:
    """``value`` as a finite float, else a typed error naming ``name``."""
    out = finite_real(value)
    if out is None:
        raise InvalidInputError(name, f"expected a finite number, got {value!r}")
    return out


def _center(center) -> np.ndarray:
    c = np.eye(4) if center is None else as_float_array(center, "center", (4, 4))
    return check_homogeneous(c, "center")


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

    def states(self, times) -> BodyState:
        """:meth:`state` at every one of ``times`` (N,) [s], batched."""
        n = np.asarray(times).shape[0]
        zeros = np.zeros((n, 6))
        return BodyState._unchecked(np.repeat(self.pose[None], n, axis=0), zeros, zeros.copy())


@dataclass(frozen=True, eq=False)
class MultiSine:
    """Sum of sinusoids on every axis about a centre pose (the paper's stimuli, tremor, drift).

    ``offset_k(t) = Σ_j amplitude_jk sin(2π f_jk t + phase_jk)`` for the six
    axes ``x, y, z`` [m] (in the centre's axes) and ``rx, ry, rz`` [rad] (zyx
    Euler angles about the centre's orientation); ``j`` runs over components.

    Attributes:
        amplitudes: (6,) or (K, 6) [m, m, m, rad, rad, rad].
        frequencies: same shape [Hz].
        phases: same shape [rad] (zeros if omitted).
        center: (4, 4) centre pose in the world.
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray | None = None
    center: np.ndarray | None = None

    def __post_init__(self) -> None:
        amp = np.atleast_2d(as_float_array(self.amplitudes, "amplitudes"))
        if amp.ndim != 2 or amp.shape[1] != 6:
            raise InvalidInputError("amplitudes", f"expected shape (6,) or (K, 6), got {amp.shape}")
        freq = np.atleast_2d(as_float_array(self.frequencies, "frequencies", None))
        phases = (
            np.zeros_like(amp)
            if self.phases is None
            else np.atleast_2d(as_float_array(self.phases, "phases"))
        )
        for name, arr in (("frequencies", freq), ("phases", phases)):
            if arr.shape != amp.shape:
                raise InvalidInputError(
                    name, f"expected shape {amp.shape} like amplitudes, got {arr.shape}"
                )
        if np.any(freq < 0):
            raise InvalidInputError("frequencies", f"must be >= 0 Hz, got {freq.min()}")
        with np.errstate(over="ignore", invalid="ignore"):
            w2 = (2.0 * np.pi * freq) ** 2
            finite = np.isfinite(w2) & np.isfinite(amp * w2)
        if not np.all(finite):
            j, k = np.argwhere(~finite)[0]
            raise InvalidInputError(
                "frequencies",
                f"{freq[j, k]:.3g} Hz with amplitude {amp[j, k]:.3g} gives an acceleration "
                "beyond floating point; give a physical motion",
            )
        object.__setattr__(self, "amplitudes", amp)
        object.__setattr__(self, "frequencies", freq)
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "center", _center(self.center))

    @property
    def max_frequency(self) -> float:
        """[Hz] highest frequency with a non-zero amplitude."""
        active = self.amplitudes != 0
        return float(self.frequencies[active].max()) if np.any(active) else 0.0

    def offsets(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(6,) offset, its first and second time derivatives at ``t``."""
        w = 2.0 * np.pi * self.frequencies
        arg = w * t + self.phases
        s, c = np.sin(arg), np.cos(arg)
        return (
            (self.amplitudes * s).sum(axis=0),
            (self.amplitudes * w * c).sum(axis=0),
            (-self.amplitudes * w**2 * s).sum(axis=0),
        )

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        return _euler_state(self.center, *self.offsets(t))

    def states(self, times) -> BodyState:
        """:meth:`state` at every one of ``times`` (N,) [s], in one vectorised evaluation."""
        t = np.asarray(times, dtype=float)[:, None, None]
        w = 2.0 * np.pi * self.frequencies
        arg = w * t + self.phases
        s, c = np.sin(arg), np.cos(arg)
        return _euler_states(
            self.center,
            (self.amplitudes * s).sum(axis=1),
            (self.amplitudes * w * c).sum(axis=1),
            (-self.amplitudes * w**2 * s).sum(axis=1),
        )

    def __add__(self, other: MultiSine) -> MultiSine:
        """The sum of two motions about the same centre (components concatenated)."""
        if not isinstance(other, MultiSine) or not np.array_equal(self.center, other.center):
            raise InvalidInputError("other", "only MultiSine motions about the same centre add up")
        return MultiSine(
            np.vstack([self.amplitudes, other.amplitudes]),
            np.vstack([self.frequencies, other.frequencies]),
            np.vstack([self.phases, other.phases]),
            self.center,
        )


DEFAULT_TREMOR_RMS = np.array([100e-6, 100e-6, 20e-6, *np.deg2rad([0.05, 0.05, 0.02])])
"""Default tremor RMS per axis (x, y, z [m]; rx, ry, rz [rad]): 100 µm across the
tool axis, 20 µm along it (literature: 50–250 µm per axis at the hand, far less
along the tool axis); small rotations. An assumption (docs/CONTROL.md)."""


def tremor(
    rms=DEFAULT_TREMOR_RMS,
    band: tuple[float, float] = (6.0, 12.0),
    components: int = 12,
    seed: int = 0,
    center=None,
) -> MultiSine:
    """Physiological tremor: band-limited noise as a seeded sum of sinusoids.

    Each axis gets ``components`` sinusoids with frequencies uniform in ``band``
    [Hz] and random phases; amplitudes ``rms · sqrt(2 / components)`` give the
    requested RMS per axis (exactly, in the long-time average).

    Raises:
        InvalidInputError: bad band or RMS.
    """
    rms = as_float_array(rms, "rms", (6,))
    if np.any(rms < 0):
        raise InvalidInputError("rms", f"must be >= 0, got {rms}")
    lo, hi = float(band[0]), float(band[1])
    if not (0 < lo < hi):
        raise InvalidInputError("band", f"need 0 < low < high [Hz], got {band}")
    if not isinstance(components, (int, np.integer)) or components < 1:
        raise InvalidInputError("components", f"must be an integer >= 1, got {components!r}")
    rng = np.random.default_rng(seed)
    freq = rng.uniform(lo, hi, (components, 6))
    phases = rng.uniform(0.0, 2.0 * np.pi, (components, 6))
    amp = np.tile(rms * np.sqrt(2.0 / components), (components, 1))
    return MultiSine(amp, freq, phases, center)


DEFAULT_DRIFT_RMS = np.array([1e-3, 1e-3, 1e-3, *np.deg2rad([0.5, 0.5, 0.5])])
"""Default voluntary-motion RMS per axis (1 mm, 0.5°): an assumption (docs/CONTROL.md)."""


def drift(
    amplitude=DEFAULT_DRIFT_RMS,
    max_frequency: float = 2.0,
    components: int = 4,
    seed: int = 1,
    center=None,
) -> MultiSine:
    """Voluntary motion and drift below ``max_frequency`` [Hz] (seeded sum of sinusoids).

    ``amplitude`` (6,) is the RMS per axis (x, y, z [m]; rx, ry, rz [rad]).
    """
    if not max_frequency > 0:
        raise InvalidInputError("max_frequency", f"must be > 0 Hz, got {max_frequency}")
    return tremor(amplitude, (0.05 * max_frequency, max_frequency), components, seed, center)


def sine(
    axis: str, amplitude: float, frequency: float, phase: float = 0.0, center=None
) -> MultiSine:
    """A single sinusoid on one axis (``x, y, z`` [m] or ``rx, ry, rz`` [rad]).

    Raises:
        InvalidInputError: Unknown axis or negative frequency.
    """
    if axis not in AXES:
        raise InvalidInputError("axis", f"expected one of {AXES}, got {axis!r}")
    k = AXES.index(axis)
    amplitudes, frequencies, phases = np.zeros(6), np.zeros(6), np.zeros(6)
    amplitudes[k], frequencies[k], phases[k] = amplitude, frequency, phase
    return MultiSine(amplitudes, frequencies, phases, center)


def _content_frequency(spline, t: np.ndarray, share: float = 0.9999) -> float:
    """[Hz] frequency below which ``share`` of the velocity power of a spline motion lies."""
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], dt)
    vel = spline(grid, 1)
    vel = (vel - vel.mean(axis=0)) * np.hanning(grid.size)[:, None]  # window: no leakage
    power = np.abs(np.fft.rfft(vel, axis=0)) ** 2
    freqs = np.fft.rfftfreq(grid.size, dt)
    total = power.sum(axis=0)
    out = 0.0
    for k in range(power.shape[1]):
        if total[k] > 0:
            cumulative = np.cumsum(power[:, k]) / total[k]
            out = max(out, float(freqs[np.searchsorted(cumulative, share)]))
    return out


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


@dataclass(frozen=True, eq=False)
class RecordedMotion:
    """Replay of a recorded trajectory, resampled with smooth (quintic spline) derivatives.

    The poses are expressed relative to the first one (``center``) as a
    translation and zyx Euler angles, each interpolated by a quintic spline
    (continuous acceleration); twist and acceleration come from the spline's
    exact derivatives. The times are shifted so that the replay starts at
    t = 0 (:attr:`start_time`); asking for a time outside the recorded span
    raises, so that a simulation longer than the recording is noticed (a
    delayed sensor reads the first sample until the delay has passed).

    Build with :meth:`from_csv` or :meth:`from_samples`.
    """

    times: np.ndarray
    splines: object
    center: np.ndarray
    max_frequency: float

    @classmethod
    def from_samples(
        cls, times, positions, quaternions_xyzw, max_frequency: float | None = None
    ) -> RecordedMotion:
        """From (n,) times [s], (n, 3) positions [m], (n, 4) quaternions (x, y, z, w) in the world.

        ``max_frequency`` [Hz] is the highest frequency the motion contains (used to
        check that a simulation step resolves it); by default it is estimated as
        the frequency below which 99.99 % of the power of the recorded velocity lies.

        Raises:
            InvalidInputError: fewer than 6 samples, times not strictly increasing,
                NaN, zero quaternions.
        """
        from scipy.interpolate import make_interp_spline

        t = as_float_array(times, "times", (None,))
        p = as_float_array(positions, "positions", (t.shape[0], 3))
        quat = as_float_array(quaternions_xyzw, "quaternions", (t.shape[0], 4))
        if t.shape[0] < 6:
            raise InvalidInputError(
                "times", f"need at least 6 samples for a quintic spline, got {t.shape[0]}"
            )
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise InvalidInputError(
                "times", f"must increase strictly; sample {k + 1} ({t[k + 1]}) <= {t[k]}"
            )
        norms = np.linalg.norm(quat, axis=1)
        if np.any(norms < 1e-9):
            raise InvalidInputError(
                "quaternions", f"sample {int(np.argmin(norms))} has a zero quaternion"
            )
        quat = quat / norms[:, None]
        t = t - t[0]  # the replay starts at t = 0
        rots = np.array([pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix() for q in quat])
        center = np.eye(4)
        center[:3, :3] = rots[0]
        center[:3, 3] = p[0]
        offsets = np.empty((t.shape[0], 6))
        offsets[:, :3] = (p - p[0]) @ rots[0]  # translation in the centre's axes
        offsets[:, 3:] = np.array([pin.rpy.matrixToRpy(rots[0].T @ r) for r in rots])
        offsets[:, 3:] = np.unwrap(offsets[:, 3:], axis=0)
        spline = make_interp_spline(t, offsets, k=5)
        if max_frequency is None:
            max_frequency = _content_frequency(spline, t)
        return cls(times=t, splines=spline, center=center, max_frequency=float(max_frequency))

    @classmethod
    def from_csv(cls, path) -> RecordedMotion:
        """From a CSV with a header ``t,x,y,z,qx,qy,qz,qw`` ([s], [m], unit quaternion).

        Raises:
            InvalidInputError: missing file or columns, non-numeric cells, bad samples.
        """
        import csv
        from pathlib import Path

        path = Path(path)
        if not path.is_file():
            why = "is a folder" if path.is_dir() else "no such file"
            raise InvalidInputError("path", f"{path}: {why}")
        try:
            return cls._read_csv(path)
        except UnicodeDecodeError as exc:
            raise InvalidInputError(
                "path", f"{path}: not a text CSV file (byte {exc.start} is not UTF-8)"
            ) from None
        except csv.Error as exc:
            raise InvalidInputError("path", f"{path}: not a CSV file ({exc})") from None
        except OSError as exc:
            raise InvalidInputError("path", f"{path}: cannot read ({exc.strerror})") from None

    @classmethod
    def _read_csv(cls, path) -> RecordedMotion:
        import csv

        want = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = [h.strip() for h in next(reader, [])]
            if header != want:
                raise InvalidInputError(
                    "path", f"{path}: header must be {','.join(want)}, got {','.join(header)}"
                )
            rows = []
            for line, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(want):
                    raise InvalidInputError(
                        "path", f"{path}:{line}: expected {len(want)} values, got {len(row)}"
                    )
                try:
                    rows.append([float(x) for x in row])
                except ValueError:
                    raise InvalidInputError(
                        "path", f"{path}:{line}: non-numeric value in {row}"
                    ) from None
        data = np.array(rows)
        if data.shape[0] == 0:
            raise InvalidInputError("path", f"{path}: no samples")
        return cls.from_samples(data[:, 0], data[:, 1:4], data[:, 4:8])

    @property
    def start_time(self) -> float:
        """[s] first recorded instant (0)."""
        return float(self.times[0])

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        if t < self.times[0] - 1e-12 or t > self.times[-1] + 1e-12:
            raise InvalidInputError(
                "t", f"{t} s is outside the recording [{self.times[0]}, {self.times[-1]}] s"
            )
        x = self.splines(t)
        dx = self.splines(t, 1)
        ddx = self.splines(t, 2)
        return _euler_state(self.center, x, dx, ddx)


@dataclass(frozen=True, eq=False)
class Pivoted:
    """A motion moved so that its rotation turns about ``pivot`` [m] (world) instead of the
    motion's own origin: the pose ``P M(t) P⁻¹`` with ``P`` the translation to ``pivot``.

    With ``r = R_M(t) pivot`` (the pivot's lever arm as the motion rotates it):
    position ``o_M + pivot − r``, velocity ``v_M − ω × r``, acceleration
    ``a_M − α × r − ω × (ω × r)`` (rigid-body transport; rotation, ω and α unchanged).
    The paper's Fig. 6 rotates the base about an axis of unpublished height; this
    lets the experiment choose it.
    """

    motion: object
    pivot: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "pivot", as_float_array(self.pivot, "pivot", (3,)))

    @property
    def max_frequency(self) -> float:
        """[Hz] the wrapped motion's (0 when it has none)."""
        return float(getattr(self.motion, "max_frequency", 0.0))

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        s = self.motion.state(t)
        rot = s.pose[:3, :3]
        r = rot @ self.pivot
        w, al = s.twist[3:], s.acceleration[3:]
        w_r = np.cross(w, r)
        pose = s.pose.copy()
        pose[:3, 3] = s.pose[:3, 3] + self.pivot - r
        twist = np.r_[s.twist[:3] - w_r, w]
        acc = np.r_[s.acceleration[:3] - np.cross(al, r) - np.cross(w, w_r), al]
        return BodyState._unchecked(pose, twist, acc)
