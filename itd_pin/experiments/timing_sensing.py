"""Base rates a 1 kHz controller can compute: backward differences of the measured pose.

:class:`DifferencedBase` is the ``differenced`` choice of
:data:`itd_pin.experiments.timing.RATES`: the base sensor (:class:`BaseSensor`, its latency
on every path) delivers the pose; the controller's twist is its first backward difference
over the controller samples, its acceleration the backward difference of that twist (the
second difference of the pose). On a signal sampled every ``T`` they are the derivatives
half a sample and one sample back, to :math:`O(T^2)` (:func:`backward_differences`;
``tests/experiments/test_timing_mechanisms.py``).

The inertial sensor's errors (white noise, and any bias, scale error or misalignment the
:class:`BaseSensor` has) are added to the differenced acceleration and angular rate as
they are to the sensed ones, so that a noisy run (Fig. 9) sees the same sensor errors
whichever way its rates are obtained.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from itd_pin.control.sensing.measured import BaseSensor
from itd_pin.control.sensing.protocol import BaseSensing
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion.base import Motion
from itd_pin.state import BodyState


def backward_differences(pose: np.ndarray, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """``(twist (n, 6), acceleration (n, 6))`` [world axes] of sampled poses by backward
    differences: ``v_k = (p_k - p_{k-1}) / T``, ``ω_k = R_k log3(R_{k-1}ᵀ R_k) / T``,
    ``a_k = (twist_k - twist_{k-1}) / T``. Rows without the history they need are zero
    (the twist's first, the acceleration's first two).

    Args:
        pose: (n, 4, 4) ``base_in_world`` at the samples.
        sample_time: [s] ``T`` (> 0).
    """
    if not (np.isfinite(sample_time) and sample_time > 0):
        raise InvalidInputError("sample_time", f"must be > 0 s, got {sample_time}")
    n = pose.shape[0]
    twist = np.zeros((n, 6))
    twist[1:, :3] = (pose[1:, :3, 3] - pose[:-1, :3, 3]) / sample_time
    for k in range(1, n):
        rel = pin.log3(pose[k - 1, :3, :3].T @ pose[k, :3, :3])
        twist[k, 3:] = pose[k, :3, :3] @ rel / sample_time
    acc = np.zeros((n, 6))
    acc[2:] = (twist[2:] - twist[1:-1]) / sample_time
    return twist, acc


@dataclass(frozen=True, eq=False)
class DifferencedBase(BaseSensing):
    """The base sensing of a controller that differences the measured pose (module doc).

    Attributes:
        sensor: the base sensor (its latency and inertial errors).

    The first samples, before the differences have their history, take the sensor's own
    rates (as a FIFO holds its first sample).
    """

    sensor: BaseSensor = field(default_factory=BaseSensor)

    def __post_init__(self) -> None:
        if not isinstance(self.sensor, BaseSensor):
            raise InvalidInputError("sensor", f"expected a BaseSensor, got {self.sensor!r}")

    @property
    def delay(self) -> float:
        """[s] the sensor's latency (every path)."""
        return self.sensor.delay

    def sample_times(self, motion: Motion, times: np.ndarray) -> np.ndarray:
        """The sensor's instants (``times − delay``)."""
        return self.sensor.sample_times(motion, times)

    def noise(self) -> dict:
        """The sensor's white noise (added to the differenced rates)."""
        return self.sensor.noise()

    def settings(self) -> dict:
        """JSON-serialisable description: the sensor's, ``rates: differenced``."""
        return {**self.sensor.settings(), "rates": "differenced"}

    def measure(self, motion: Motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
        """Measured base states (batched) at the controller ``times`` [s] (uniform)."""
        times = np.asarray(times, dtype=float)
        sensed = self.sensor.measure(motion, times, rng)
        pose = sensed.pose
        if times.shape[0] < 3:
            return sensed
        clean = BaseSensor(delay=self.sensor.delay).measure(motion, times, rng)  # no draws
        twist, acc = backward_differences(pose, float(times[1] - times[0]))
        twist[:1], acc[:2] = clean.twist[:1], clean.acceleration[:2]
        twist[:, 3:] += sensed.twist[:, 3:] - clean.twist[:, 3:]  # the gyro's errors
        acc[:, :3] += sensed.acceleration[:, :3] - clean.acceleration[:, :3]  # the accel's
        return BodyState(pose, twist, acc)


__all__ = ["DifferencedBase", "backward_differences"]
