"""A strap-down IMU on the housing (fast, biased, drifting; docs/ESTIMATION.md): its
signals feed the base-state estimator (:mod:`itd_pin.estimation`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from itd_pin.control.sensing._checks import nonnegative, positive_rate, vec3
from itd_pin.control.sensing.grades import IMU_GRADES
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion.base import Motion
from itd_pin.state import BodyState

GRAVITY_WORLD = np.array([0.0, 0.0, -9.81])
"""[m/s^2] gravity in the world (docs/CONVENTIONS.md)."""

_DEG = np.pi / 180.0
_HOUR = 3600.0
BIAS_CORRELATION_TIME = 100.0
"""[s] time over which a bias random walk drifts by the datasheet's in-run bias
instability (1σ): walk density = instability / sqrt(100 s). A modelling choice."""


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
        scale_tolerance: 1σ of a unit's scale-factor errors (both sensors, per axis) as
            the datasheet allows: what the estimator assumes (its prior), not this unit's.
        misalignment_tolerance: [rad] 1σ of a unit's misalignment per axis, likewise.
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
    scale_tolerance: float = 0.0
    misalignment_tolerance: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", positive_rate(self.rate, "imu_rate", 1.0))
        object.__setattr__(self, "latency", nonnegative(self.latency, "imu_latency"))
        for name in (
            "accel_noise_density",
            "gyro_noise_density",
            "accel_bias_turn_on",
            "gyro_bias_turn_on",
            "accel_bias_walk",
            "gyro_bias_walk",
            "scale_tolerance",
            "misalignment_tolerance",
        ):
            object.__setattr__(self, name, nonnegative(getattr(self, name), name))
        for name in ("accel_scale", "gyro_scale", "misalignment", "lever_arm"):
            object.__setattr__(self, name, vec3(getattr(self, name), name))

    @classmethod
    def consumer(cls, **changes: float | np.ndarray) -> Imu:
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
            scale_tolerance=5e-3,  # 0.5 % (assumption, as the unit's errors above)
            misalignment_tolerance=0.5 * _DEG,
        )
        return replace(base, **changes) if changes else base

    @classmethod
    def tactical(cls, **changes: float | np.ndarray) -> Imu:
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
            scale_tolerance=5e-4,  # 0.05 % (assumption)
            misalignment_tolerance=0.05 * _DEG,  # ±0.05° (ADIS16495 data sheet)
        )
        return replace(base, **changes) if changes else base

    @classmethod
    def grade(cls, name: str, **changes: float | np.ndarray) -> Imu:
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

    def measure(self, motion: Motion, duration: float, rng: np.random.Generator) -> ImuSamples:
        """Readings over ``[0, duration]`` [s] of the base ``motion`` (true state at each instant).

        Raises:
            InvalidInputError: bad duration, or the motion is invalid at a sample.
        """
        duration = nonnegative(duration, "duration")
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
