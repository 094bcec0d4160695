"""An optical tracker of the housing pose (absolute, slow, late; docs/ESTIMATION.md), and
the ``tracker`` base sensing that plans from its frames alone (:class:`TrackerBase`);
with an IMU it feeds the base-state estimator (:mod:`itd_pin.estimation`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from itd_pin.control.sensing._checks import nonnegative, positive_rate
from itd_pin.control.sensing.protocol import BaseSensing
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion.base import Motion
from itd_pin.state import BodyState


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
        object.__setattr__(self, "rate", positive_rate(self.rate, "tracker_rate", 1.0))
        object.__setattr__(self, "latency", nonnegative(self.latency, "tracker_latency"))
        for name in ("position_noise", "orientation_noise"):
            object.__setattr__(self, name, nonnegative(getattr(self, name), f"tracker_{name}"))
        drop = nonnegative(self.dropout, "tracker_dropout")
        if drop >= 1.0:
            raise InvalidInputError("tracker_dropout", f"must lie in [0, 1), got {drop}")
        object.__setattr__(self, "dropout", drop)

    @classmethod
    def polaris_vega(cls, **changes: float) -> OpticalTracker:
        """NDI Polaris Vega class: 60 Hz, 14 ms measured latency, 0.045 mm (docs/ESTIMATION.md)."""
        return replace(
            cls(rate=60.0, latency=14e-3, position_noise=0.045e-3, orientation_noise=0.5e-3),
            **changes,
        )

    @classmethod
    def qualisys(cls, **changes: float) -> OpticalTracker:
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
        self, motion: Motion, duration: float, imu_period: float, rng: np.random.Generator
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

    def measure(self, motion: Motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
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
