"""Sensor models: the base's inertial signals and the actuators' local encoders.

**Base.** The controller needs the base's pose, twist and acceleration in the
world. The model: every sample delivers the true motion at ``t − delay``;
the angular rate and the acceleration, as an inertial sensor measures them in
its own axes, carry white Gaussian noise (the paper's σ = 0.17 mm/s² and
0.17 rad/s, as printed), and optionally a bias, a scale error and a
misalignment of the sensor axes against the base axes. Pose and linear
velocity are passed through (delayed) as an ideal pose tracker would deliver
them; the angular acceleration likewise. All draws come from the generator
the simulation passes in, so the same seed gives the same run bit for bit.

**Actuators.** The actuated joints' local position and velocity, in the chain's own
units (metres for a prismatic joint, radians for a revolute one), with optional white
noise and quantisation.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from itd_pin import motion as motions
from itd_pin._validation import as_float_array, finite_real
from itd_pin.exceptions import InvalidInputError
from itd_pin.state import BodyState

PAPER_ACCEL_NOISE = 0.17e-3
"""[m/s^2] the paper's translational noise σ (0.17 mm/s²)."""
PAPER_GYRO_NOISE = 0.17
"""[rad/s] the paper's rotational noise σ (0.17 rad/s, as printed)."""


def _vec3(value, name: str) -> np.ndarray:
    return as_float_array(value, name, (3,))


class BaseSensing:
    """What the closed loop asks of a base sensing: the base class of the ``--base-sensing``
    choices (:class:`BaseSensor`: ``ideal``, ``measured``; :class:`TrackerBase`:
    ``tracker``; :class:`itd_pin.estimation.EstimatedBase`: ``estimator``;
    :func:`itd_pin.estimation.base_sensing` builds one by name). A new sensing subclasses
    it (or provides the same four members): the loop never asks which one it holds.

    Attributes:
        delay: [s] pure delay of the measured states, a whole number of plant steps
            (checked by the simulation); 0 for a sensing that models its own latency.
    """

    delay: float = 0.0

    def measure(self, motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
        """The base states (batched, world) the controller plans from, at ``times`` [s]
        of the true ``motion``, every random draw from ``rng``."""
        raise NotImplementedError

    def settings(self) -> dict:
        """JSON-serialisable description (a run's ``settings["base_sensing"]``)."""
        raise NotImplementedError

    def noise(self) -> dict:
        """The white noise added to the true state's inertial signals, for a run's
        settings: ``accel_noise_m_s2`` [m/s^2], ``gyro_noise_rad_s`` [rad/s] (``None``:
        not modelled so; the tracker and the IMU have their own noise models)."""
        return {"accel_noise_m_s2": None, "gyro_noise_rad_s": None}


@dataclass(frozen=True, eq=False)
class BaseSensor(BaseSensing):
    """The base's measured motion (see the module doc).

    Attributes:
        delay: [s] latency (default one 1 ms sample, as in the paper); must be a
            multiple of the plant step (checked by the simulation).
        accel_noise: [m/s^2] σ of white noise on each acceleration axis.
        gyro_noise: [rad/s] σ of white noise on each angular-rate axis.
        accel_bias, gyro_bias: (3,) constant offsets in sensor axes.
        accel_scale, gyro_scale: (3,) relative scale errors (0.01 = +1 %).
        misalignment: (3,) [rad] rotation vector of the sensor axes against the base axes.
    """

    delay: float = 1e-3
    accel_noise: float = 0.0
    gyro_noise: float = 0.0
    accel_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gyro_bias: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gyro_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))
    misalignment: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name in ("delay", "accel_noise", "gyro_noise"):
            value = getattr(self, name)
            if finite_real(value) is None or value < 0:
                raise InvalidInputError(name, f"must be a finite number >= 0, got {value}")
        for name in ("accel_bias", "gyro_bias", "accel_scale", "gyro_scale", "misalignment"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))

    @classmethod
    def paper(cls, delay: float = 1e-3) -> BaseSensor:
        """The paper's circle-test sensor: white noise σ = 0.17 mm/s², 0.17 rad/s."""
        return cls(delay=delay, accel_noise=PAPER_ACCEL_NOISE, gyro_noise=PAPER_GYRO_NOISE)

    @property
    def ideal(self) -> bool:
        """No noise, bias, scale error or misalignment (a delay may remain)."""
        return not (
            self.accel_noise
            or self.gyro_noise
            or self.accel_bias.any()
            or self.gyro_bias.any()
            or self.accel_scale.any()
            or self.gyro_scale.any()
            or self.misalignment.any()
        )

    def noise(self) -> dict:
        """``accel_noise``, ``gyro_noise`` (see :meth:`BaseSensing.noise`)."""
        return {"accel_noise_m_s2": self.accel_noise, "gyro_noise_rad_s": self.gyro_noise}

    def settings(self) -> dict:
        """JSON-serialisable description: ``ideal`` (no delay, no errors) or ``measured``."""
        out = {"kind": "ideal" if self.ideal and self.delay == 0 else "measured"}
        out.update(
            {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}
        )
        return out

    def measure(self, motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
        """Measured base states (batched) at ``times`` [s] of the true ``motion``.

        Raises:
            InvalidInputError: the motion is invalid at ``t − delay``.
        """
        times = np.asarray(times, dtype=float)
        n = times.shape[0]
        t_meas = times - self.delay
        start = getattr(motion, "start_time", None)  # a recording has no data before it
        if start is not None:
            t_meas = np.maximum(t_meas, start)
        true = motions.sample(motion, t_meas)
        pose, twist, acc = true.pose.copy(), true.twist.copy(), true.acceleration.copy()
        if self.ideal:  # the true states' copies: valid (a BodyState was checked when made)
            return BodyState._unchecked(pose, twist, acc)
        rot = pose[:, :3, :3]
        mis = pin.exp3(self.misalignment)
        # world -> base -> sensor axes
        to_sensor = np.einsum("ab,nca->nbc", mis, rot)  # mis^T R^T

        def sensed(world_vec, scale, bias, sigma):
            local = np.einsum("nab,nb->na", to_sensor, world_vec)
            noise = sigma * rng.standard_normal((n, 3)) if sigma else 0.0
            reading = (1.0 + scale) * local + bias + noise
            # the controller reads sensor axes as base axes (that is the misalignment error)
            return np.einsum("nab,nb->na", rot, reading)

        acc[:, :3] = sensed(acc[:, :3], self.accel_scale, self.accel_bias, self.accel_noise)
        twist[:, 3:] = sensed(twist[:, 3:], self.gyro_scale, self.gyro_bias, self.gyro_noise)
        return BodyState(pose, twist, acc)


@dataclass(frozen=True, eq=False)
class ActuatorSensor:
    """The actuators' local encoders: each actuated joint's position and velocity, in the
    chain's own units (``u`` below: m for a prismatic joint, rad for a revolute one).

    Attributes:
        position_noise: [u] σ of white noise.
        velocity_noise: [u/s] σ of white noise.
        position_resolution: [u] quantisation step (0: none).
        velocity_resolution: [u/s] quantisation step (0: none).
    """

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    position_resolution: float = 0.0
    velocity_resolution: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "position_noise",
            "velocity_noise",
            "position_resolution",
            "velocity_resolution",
        ):
            value = getattr(self, name)
            if finite_real(value) is None or value < 0:
                raise InvalidInputError(name, f"must be a finite number >= 0, got {value}")

    @property
    def ideal(self) -> bool:
        """No noise and no quantisation: :meth:`measure` returns the true values."""
        return not (
            self.position_noise
            or self.velocity_noise
            or self.position_resolution
            or self.velocity_resolution
        )

    def measure(
        self, q: np.ndarray, qd: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(q [u], qd [u/s])`` of the actuated joints (true ``q``, ``qd``; every
        draw from ``rng``)."""
        q = np.array(q, dtype=float)
        qd = np.array(qd, dtype=float)
        if self.position_noise:
            q = q + self.position_noise * rng.standard_normal(q.shape)
        if self.velocity_noise:
            qd = qd + self.velocity_noise * rng.standard_normal(qd.shape)
        if self.position_resolution:
            q = np.round(q / self.position_resolution) * self.position_resolution
        if self.velocity_resolution:
            qd = np.round(qd / self.velocity_resolution) * self.velocity_resolution
        return q, qd


def _deprecated(old: str, new: str) -> None:
    warnings.warn(f"{old} is deprecated; use {new}", DeprecationWarning, stacklevel=3)


@dataclass(frozen=True, eq=False, init=False)
class Sensors:
    """The sensor set of a simulation.

    ``base`` is the base sensing (:class:`BaseSensing`: ``measure(motion, times, rng) ->
    BodyState``, ``settings() -> dict``, ``noise() -> dict``, ``delay`` [s]) —
    :class:`BaseSensor` (``ideal`` with no delay, ``measured``), :class:`TrackerBase`
    (``tracker``) or :class:`itd_pin.estimation.EstimatedBase` (``estimator``);
    ``actuators`` the actuators' encoders (:class:`ActuatorSensor`).

    Args:
        base: the base sensing (default: :class:`BaseSensor`, one 1 ms sample of delay).
        actuators: the actuators' encoders (default: ideal).
        sliders: deprecated name of ``actuators``.

    Raises:
        InvalidInputError: ``base`` is no base sensing, ``actuators`` no
            :class:`ActuatorSensor`, or both ``actuators`` and ``sliders`` are given.
    """

    base: BaseSensing
    actuators: ActuatorSensor

    def __init__(
        self,
        base: BaseSensing | None = None,
        actuators: ActuatorSensor | None = None,
        *,
        sliders: ActuatorSensor | None = None,
    ) -> None:
        if sliders is not None:
            _deprecated("Sensors(sliders=...)", "Sensors(actuators=...)")
            if actuators is not None:
                raise InvalidInputError(
                    "sliders", "give actuators= only (sliders= is its old name)"
                )
            actuators = sliders
        base = BaseSensor() if base is None else base
        actuators = ActuatorSensor() if actuators is None else actuators
        sensing = (
            all(callable(getattr(base, name, None)) for name in ("measure", "settings", "noise"))
            and finite_real(getattr(base, "delay", None)) is not None
        )
        if not sensing or not isinstance(actuators, ActuatorSensor):
            raise InvalidInputError(
                "sensors",
                "expected a base sensing (BaseSensing: measure, settings, noise, delay) and an "
                "ActuatorSensor",
            )
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "actuators", actuators)

    @property
    def sliders(self) -> ActuatorSensor:
        """Deprecated name of :attr:`actuators`."""
        _deprecated("Sensors.sliders", "Sensors.actuators")
        return self.actuators


def __getattr__(name: str):
    if name == "SliderSensor":  # the old name (PEP 562: warns where it is used)
        _deprecated("SliderSensor", "ActuatorSensor")
        return ActuatorSensor
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------- IMU and tracker
# The sensors of a real hand-held robot (docs/ESTIMATION.md): an IMU on the housing
# (fast, biased, drifting) and an optical tracker (absolute pose, slow, late). Their
# signals feed the base-state estimator (itd_pin.estimation) or, for the tracker,
# the controller directly (TrackerBase).

GRAVITY_WORLD = np.array([0.0, 0.0, -9.81])
"""[m/s^2] gravity in the world (docs/CONVENTIONS.md)."""

_DEG = np.pi / 180.0
_HOUR = 3600.0
BIAS_CORRELATION_TIME = 100.0
"""[s] time over which a bias random walk drifts by the datasheet's in-run bias
instability (1σ): walk density = instability / sqrt(100 s). A modelling choice."""


def _nonneg(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number, got {value!r}")
    if not (np.isfinite(value) and value >= 0):
        raise InvalidInputError(name, f"must be a finite number >= 0, got {value}")
    return float(value)


def _rate(value, name: str, minimum: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number [Hz], got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise InvalidInputError(name, f"must be a positive rate [Hz], got {value}")
    if value < minimum:
        raise InvalidInputError(name, f"must be at least {minimum:g} Hz, got {value:g} Hz")
    return float(value)


def _grid_index(time: float, period: float) -> int:
    """Index of ``time`` on a grid of ``period``, refusing times off the grid."""
    ratio = time / period
    k = round(ratio)
    if abs(ratio - k) > 1e-9 * max(1.0, abs(ratio)):
        raise InvalidInputError("time", f"{time:g} s is not a multiple of {period:g} s")
    return int(k)


@dataclass(frozen=True, eq=False)
class ImuSamples:
    """What an IMU delivered over a run (sensor axes), with the truth of its biases.

    Attributes:
        time: (n,) [s] sample instants (the IMU grid from 0).
        specific_force: (n, 3) [m/s^2] accelerometer readings.
        angular_rate: (n, 3) [rad/s] gyroscope readings.
        accel_bias, gyro_bias: (n, 3) the true biases in the readings (for tests).
        latency: [s] each reading is available this long after its instant.
        truth: the true base states at the sample instants (batched; for tests).
    """

    time: np.ndarray
    specific_force: np.ndarray
    angular_rate: np.ndarray
    accel_bias: np.ndarray
    gyro_bias: np.ndarray
    latency: float
    truth: BodyState | None = None


@dataclass(frozen=True, eq=False)
class Imu:
    r"""A strap-down IMU on the housing: 3-axis accelerometer and gyroscope.

    The accelerometer measures the **specific force** at its own origin ``P``
    (lever arm ``r`` from the base origin, base axes), in its own axes ``S``
    (the base axes rotated by ``misalignment``):

    .. math::
        \tilde f = (1 + s_a) \odot R_{WS}^T (a_P - g) + b_a + n_a, \quad
        a_P = a_B + \alpha \times R r + \omega \times (\omega \times R r),

    so at rest it reads ``+9.81`` m/s² upwards. The gyroscope reads
    :math:`\tilde\omega = (1 + s_g) \odot R_{WS}^T \omega + b_g + n_g`. White
    noise: ``σ = density · sqrt(rate)`` per sample. Biases: a turn-on value
    drawn once (``N(0, σ_turn-on²)``) plus a random walk of the given density.

    Attributes:
        rate: [Hz] sample rate (> 0); its period must divide the controller sample.
        latency: [s] from a sample's instant to its availability (>= 0).
        accel_noise_density: [m/s^2/sqrt(Hz)] white noise (velocity random walk).
        gyro_noise_density: [rad/s/sqrt(Hz)] white noise (angle random walk).
        accel_bias_turn_on, gyro_bias_turn_on: [m/s^2], [rad/s] σ of the turn-on bias.
        accel_bias_walk: [m/s^3/sqrt(Hz)] bias random-walk density.
        gyro_bias_walk: [rad/s^2/sqrt(Hz)] bias random-walk density.
        accel_scale, gyro_scale: (3,) relative scale-factor errors (0.01 = +1 %).
        misalignment: (3,) [rad] rotation vector of the sensor axes against the base axes.
        lever_arm: (3,) [m] the IMU's origin in the base frame.
    """

    rate: float = 1000.0
    latency: float = 0.0
    accel_noise_density: float = 0.0
    gyro_noise_density: float = 0.0
    accel_bias_turn_on: float = 0.0
    gyro_bias_turn_on: float = 0.0
    accel_bias_walk: float = 0.0
    gyro_bias_walk: float = 0.0
    accel_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gyro_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))
    misalignment: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lever_arm: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", _rate(self.rate, "imu_rate", 1.0))
        object.__setattr__(self, "latency", _nonneg(self.latency, "imu_latency"))
        for name in (
            "accel_noise_density",
            "gyro_noise_density",
            "accel_bias_turn_on",
            "gyro_bias_turn_on",
            "accel_bias_walk",
            "gyro_bias_walk",
        ):
            object.__setattr__(self, name, _nonneg(getattr(self, name), name))
        for name in ("accel_scale", "gyro_scale", "misalignment", "lever_arm"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))

    @classmethod
    def consumer(cls, **changes) -> Imu:
        """A consumer MEMS IMU, Bosch BMI088 class (figures and sources: docs/ESTIMATION.md)."""
        base = cls(
            rate=1000.0,
            latency=1e-3,
            accel_noise_density=175e-6 * 9.81,  # 175 µg/sqrt(Hz) (quoted, unconfirmed)
            gyro_noise_density=0.014 * _DEG,  # 0.014 °/s/sqrt(Hz)
            accel_bias_turn_on=20e-3 * 9.81,  # 20 mg
            gyro_bias_turn_on=1.0 * _DEG,  # 1 °/s
            accel_bias_walk=100e-6 * 9.81 / np.sqrt(BIAS_CORRELATION_TIME),  # 100 µg instability
            # 2 °/h gyro bias stability: no source found (docs/ESTIMATION.md)
            gyro_bias_walk=2.0 * _DEG / _HOUR / np.sqrt(BIAS_CORRELATION_TIME),  # 2 °/h
            accel_scale=np.array([0.004, -0.003, 0.005]),
            gyro_scale=np.array([-0.003, 0.004, 0.002]),
            misalignment=np.array([0.5, -0.4, 0.3]) * _DEG,
            lever_arm=np.array([0.02, -0.01, -0.03]),
        )
        return replace(base, **changes) if changes else base

    @classmethod
    def tactical(cls, **changes) -> Imu:
        """A tactical-grade IMU, Analog Devices ADIS16495-1 class (docs/ESTIMATION.md)."""
        base = cls(
            rate=1000.0,
            latency=1e-3,
            accel_noise_density=0.008 / 60.0,  # VRW 0.008 m/s/sqrt(h) (unconfirmed)
            gyro_noise_density=0.09 * _DEG / 60.0,  # ARW 0.09 °/sqrt(h)
            accel_bias_turn_on=2e-3 * 9.81,  # 2 mg
            gyro_bias_turn_on=0.05 * _DEG,  # 0.05 °/s
            accel_bias_walk=3.2e-6 * 9.81 / np.sqrt(BIAS_CORRELATION_TIME),  # 3.2 µg
            gyro_bias_walk=0.8 * _DEG / _HOUR / np.sqrt(BIAS_CORRELATION_TIME),  # 0.8 °/h
            accel_scale=np.array([5e-4, -4e-4, 3e-4]),
            gyro_scale=np.array([-3e-4, 4e-4, 2e-4]),
            misalignment=np.array([0.05, -0.04, 0.03]) * _DEG,
            lever_arm=np.array([0.02, -0.01, -0.03]),
        )
        return replace(base, **changes) if changes else base

    @classmethod
    def grade(cls, name: str, **changes) -> Imu:
        """The named grade (:data:`IMU_GRADES`): ``consumer``, ``tactical`` or ``ideal``."""
        if name not in IMU_GRADES:
            raise InvalidInputError("imu", f"expected one of {IMU_GRADES}, got {name!r}")
        if name == "ideal":
            return cls(**changes)
        return getattr(cls, name)(**changes)

    @property
    def period(self) -> float:
        """[s] sample period."""
        return 1.0 / self.rate

    def measure(self, motion, duration: float, rng: np.random.Generator) -> ImuSamples:
        """Readings over ``[0, duration]`` [s] of the base ``motion`` (true state at each instant).

        Raises:
            InvalidInputError: bad duration, or the motion is invalid at a sample.
        """
        duration = _nonneg(duration, "duration")
        n = int(np.floor(duration * self.rate + 1e-9)) + 1
        times = np.arange(n) * self.period
        states = [motion.state(float(t)) for t in times]
        rot = np.array([s.pose[:3, :3] for s in states])
        twist = np.array([s.twist for s in states])
        acc = np.array([s.acceleration for s in states])
        omega, alpha = twist[:, 3:], acc[:, 3:]
        r_w = np.einsum("nab,b->na", rot, self.lever_arm)
        a_p = acc[:, :3] + np.cross(alpha, r_w) + np.cross(omega, np.cross(omega, r_w))
        to_sensor = np.einsum("ab,nca->nbc", pin.exp3(self.misalignment), rot)  # mis^T R^T
        f_s = np.einsum("nab,nb->na", to_sensor, a_p - GRAVITY_WORLD)
        w_s = np.einsum("nab,nb->na", to_sensor, omega)
        root = np.sqrt(self.rate)
        ba = self.accel_bias_turn_on * rng.standard_normal(3) + np.cumsum(
            self.accel_bias_walk / root * rng.standard_normal((n, 3)), axis=0
        )
        bg = self.gyro_bias_turn_on * rng.standard_normal(3) + np.cumsum(
            self.gyro_bias_walk / root * rng.standard_normal((n, 3)), axis=0
        )
        f = (1.0 + self.accel_scale) * f_s + ba
        w = (1.0 + self.gyro_scale) * w_s + bg
        if self.accel_noise_density:
            f = f + self.accel_noise_density * root * rng.standard_normal((n, 3))
        if self.gyro_noise_density:
            w = w + self.gyro_noise_density * root * rng.standard_normal((n, 3))
        truth = BodyState._unchecked(np.array([s.pose for s in states]), twist, acc)
        return ImuSamples(times, f, w, ba, bg, self.latency, truth)

    def settings(self) -> dict:
        """JSON-serialisable description."""
        return {
            k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()
        }


IMU_GRADES: tuple[str, ...] = ("consumer", "tactical", "ideal")
"""Named IMU grades (``--imu`` on the command line)."""


@dataclass(frozen=True, eq=False)
class TrackerSamples:
    """What an optical tracker delivered over a run.

    Attributes:
        time: (m,) [s] true instants of the frames (on the IMU grid: hardware-synchronised).
        arrival: (m,) [s] when each frame reached the controller (``time + latency``).
        pose: (m, 4, 4) measured ``base_in_world``.
        valid: (m,) False for a dropped frame (its pose is the last valid one).
    """

    time: np.ndarray
    arrival: np.ndarray
    pose: np.ndarray
    valid: np.ndarray


@dataclass(frozen=True, eq=False)
class OpticalTracker:
    """An optical tracker of the housing pose (marker body calibrated to the base frame).

    Each frame is the true pose at its instant with white noise: position
    ``+ σ_p n`` (world), orientation ``R Exp3(σ_r n)`` (body); a frame is dropped
    with probability ``dropout``; it arrives ``latency`` later. Frames are
    triggered by the IMU clock (their instants lie on the IMU grid).

    Attributes:
        rate: [Hz] frame rate (>= 1 Hz; typical 60–500 Hz).
        latency: [s] from exposure to arrival (>= 0).
        position_noise: [m] σ per axis.
        orientation_noise: [rad] σ per axis.
        dropout: probability of a dropped frame, in [0, 1).
    """

    rate: float = 100.0
    latency: float = 10e-3
    position_noise: float = 0.05e-3
    orientation_noise: float = 0.5e-3
    dropout: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", _rate(self.rate, "tracker_rate", 1.0))
        object.__setattr__(self, "latency", _nonneg(self.latency, "tracker_latency"))
        for name in ("position_noise", "orientation_noise"):
            object.__setattr__(self, name, _nonneg(getattr(self, name), f"tracker_{name}"))
        drop = _nonneg(self.dropout, "tracker_dropout")
        if drop >= 1.0:
            raise InvalidInputError("tracker_dropout", f"must lie in [0, 1), got {drop}")
        object.__setattr__(self, "dropout", drop)

    @classmethod
    def polaris_vega(cls, **changes) -> OpticalTracker:
        """NDI Polaris Vega class: 60 Hz, 14 ms measured latency, 0.045 mm (docs/ESTIMATION.md)."""
        return replace(
            cls(rate=60.0, latency=14e-3, position_noise=0.045e-3, orientation_noise=0.5e-3),
            **changes,
        )

    @classmethod
    def qualisys(cls, **changes) -> OpticalTracker:
        """Qualisys Oqus class motion capture: 200 Hz, 6.5 ms measured latency."""
        return replace(
            cls(rate=200.0, latency=6.5e-3, position_noise=0.1e-3, orientation_noise=1e-3),
            **changes,
        )

    def check_run(self, duration: float) -> None:
        """Refuse a latency at or beyond the run's ``duration`` [s] (no frame would arrive)."""
        if self.latency >= duration:
            raise InvalidInputError(
                "tracker_latency",
                f"{self.latency:g} s is not below the run's duration {duration:g} s: "
                "no tracker frame would arrive",
            )

    def measure(
        self, motion, duration: float, imu_period: float, rng: np.random.Generator
    ) -> TrackerSamples:
        """Frames over ``[0, duration]`` [s] on the grid of ``imu_period`` [s].

        Raises:
            InvalidInputError: the rate exceeds the IMU rate, or the latency the duration.
        """
        self.check_run(duration)
        if self.rate > 1.0 / imu_period * (1 + 1e-9):
            raise InvalidInputError(
                "tracker_rate",
                f"{self.rate:g} Hz exceeds the IMU rate {1.0 / imu_period:g} Hz "
                "(frames are triggered by the IMU clock)",
            )
        count = int(np.floor(duration * self.rate + 1e-9)) + 1
        idx = np.unique(np.round(np.arange(count) / self.rate / imu_period).astype(int))
        times = idx * imu_period
        pose = np.array([motion.state(float(t)).pose for t in times])
        m = times.shape[0]
        if self.position_noise:
            pose[:, :3, 3] += self.position_noise * rng.standard_normal((m, 3))
        if self.orientation_noise:
            noise = self.orientation_noise * rng.standard_normal((m, 3))
            for k in range(m):
                pose[k, :3, :3] = pose[k, :3, :3] @ pin.exp3(noise[k])
        valid = rng.random(m) >= self.dropout if self.dropout else np.ones(m, dtype=bool)
        valid[0] = True  # the first frame defines the start (alignment)
        for k in range(1, m):
            if not valid[k]:
                pose[k] = pose[k - 1]
        return TrackerSamples(times, times + self.latency, pose, valid)

    def settings(self) -> dict:
        """JSON-serialisable description."""
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class TrackerBase(BaseSensing):
    """Base sensing by the optical tracker alone (the ``tracker`` choice).

    At each controller tick: the latest frame that has arrived gives the pose;
    the twist and acceleration are the backward differences of the last three
    valid frames (first and second divided differences; rotation by ``log3``).
    Before the first frame arrives the controller holds the aligned initial
    state (the true state at t = 0, at rest-like knowledge of the start).
    """

    tracker: OpticalTracker = field(default_factory=OpticalTracker)

    def __post_init__(self) -> None:
        if not isinstance(self.tracker, OpticalTracker):
            raise InvalidInputError("tracker", "expected an OpticalTracker")

    def measure(self, motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
        """Measured base states (batched) at the controller ``times`` [s]."""
        times = np.asarray(times, dtype=float)
        dt = float(times[1] - times[0]) if times.shape[0] > 1 else 1e-3
        frames = self.tracker.measure(motion, float(times[-1]), dt, rng)
        keep = np.flatnonzero(frames.valid)
        t_f, pose_f = frames.time[keep], frames.pose[keep]
        arrived = np.searchsorted(frames.arrival[keep], times + 1e-12, side="right")
        n = times.shape[0]
        start = motion.state(0.0)
        pose = np.repeat(start.pose[None], n, axis=0)
        twist = np.repeat(start.twist[None], n, axis=0)
        acc = np.zeros((n, 6))
        m = t_f.shape[0]
        vel = np.zeros((m, 6))  # backward differences per frame
        for j in range(1, m):
            h = t_f[j] - t_f[j - 1]
            vel[j, :3] = (pose_f[j, :3, 3] - pose_f[j - 1, :3, 3]) / h
            vel[j, 3:] = pose_f[j, :3, :3] @ pin.log3(pose_f[j - 1, :3, :3].T @ pose_f[j, :3, :3])
            vel[j, 3:] /= h
        accel = np.zeros((m, 6))
        for j in range(2, m):
            accel[j] = (vel[j] - vel[j - 1]) / (0.5 * (t_f[j] - t_f[j - 2]))
        have = arrived > 0
        last = arrived[have] - 1
        pose[have] = pose_f[last]
        twist[have] = np.where((last >= 1)[:, None], vel[last], twist[have])
        acc[have] = np.where((last >= 2)[:, None], accel[last], 0.0)
        return BodyState(pose, twist, acc)

    def settings(self) -> dict:
        """JSON-serialisable description (``--base-sensing tracker``)."""
        return {"kind": "tracker", "tracker": self.tracker.settings()}
