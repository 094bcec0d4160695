"""The base's measured motion: the ``ideal`` and ``measured`` base sensings.

The controller needs the base's pose, twist and acceleration in the
world. The model: every sample delivers the true motion at ``t − delay``;
the angular rate and the acceleration, as an inertial sensor measures them in
its own axes, carry white Gaussian noise (the paper's σ = 0.17 mm/s² and
0.17 rad/s, as printed), and optionally a bias, a scale error and a
misalignment of the sensor axes against the base axes. Pose and linear
velocity are passed through (delayed) as an ideal pose tracker would deliver
them; the angular acceleration likewise. All draws come from the generator
the simulation passes in, so the same seed gives the same run bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from itd_pin import motion as motions
from itd_pin._validation import finite_real
from itd_pin.control.sensing._checks import vec3
from itd_pin.control.sensing.protocol import BaseSensing
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion.base import Motion
from itd_pin.state import BodyState

PAPER_ACCEL_NOISE = 0.17e-3
"""[m/s^2] the paper's translational noise σ (0.17 mm/s²)."""
PAPER_GYRO_NOISE = 0.17
"""[rad/s] the paper's rotational noise σ (0.17 rad/s, as printed)."""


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
            object.__setattr__(self, name, vec3(getattr(self, name), name))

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

    def sample_times(self, motion: Motion, times: np.ndarray) -> np.ndarray:
        """``times − delay`` [s], not before a recording's ``start_time``."""
        t_meas = np.asarray(times, dtype=float) - self.delay
        start = getattr(motion, "start_time", None)  # a recording has no data before it
        if start is not None:
            t_meas = np.maximum(t_meas, start)
        return t_meas

    def measure(self, motion: Motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
        """Measured base states (batched) at ``times`` [s] of the true ``motion``.

        Raises:
            InvalidInputError: the motion is invalid at ``t − delay``.
        """
        times = np.asarray(times, dtype=float)
        n = times.shape[0]
        true = motions.sample(motion, self.sample_times(motion, times))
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
