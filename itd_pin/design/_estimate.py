"""The sensing and the estimator's error of the hand's motion, and the attenuation and
broadband error they leave at the tool (the run half of :mod:`itd_pin.design.sensing`, whose
module doc derives it, and which re-exports every name here)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.control.sensing.grades import IMU_GRADES
from itd_pin.design._sensed_loop import KINDS, LoopResponse, tool_error
from itd_pin.exceptions import InvalidInputError

ORIENTATION_BASELINE_M = 0.1
"""[m] marker baseline relating a tracker's orientation σ to its position σ (the shipped
default tracker: 0.05 mm over 0.1 m = 0.5 mrad; docs/ESTIMATION.md) where none is given."""
DEFAULT_BAND_HZ = (6.0, 12.0)
"""[Hz] the physiological tremor band (Wells 2013's 6–12 Hz peak)."""


def _number(value, name: str, lo: float, strict: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidInputError(name, f"expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value < lo or (strict and value == lo):
        raise InvalidInputError(
            name, f"must be a finite number {'>' if strict else '>='} {lo:g}, got {value:g}"
        )
    return value


@dataclass(frozen=True)
class Sensing:
    """A base sensing to design for: an IMU of a shipped grade and an optical tracker,
    fused by the shipped estimator.

    Attributes:
        tracker_rate_hz: [Hz] tracker frame rate (>= 1, at most the IMU's 1 kHz).
        tracker_latency_s: [s] from a frame's exposure to its arrival (>= 0).
        tracker_noise_m: [m] σ of a frame's position per axis (>= 0).
        imu: the IMU grade, one of :data:`~itd_pin.control.sensing.grades.IMU_GRADES`
            (``consumer``: Bosch BMI088 class, ``tactical``: ADIS16495 class; figures and
            sources in docs/ESTIMATION.md).
        tracker_orientation_noise_rad: [rad] σ of a frame's orientation per axis; ``None``:
            ``tracker_noise_m`` over :data:`ORIENTATION_BASELINE_M`.
        tracker_dropout: probability of a dropped frame, in [0, 1).
    """

    tracker_rate_hz: float = 100.0
    tracker_latency_s: float = 10e-3
    tracker_noise_m: float = 0.05e-3
    imu: str = "tactical"
    tracker_orientation_noise_rad: float | None = None
    tracker_dropout: float = 0.01

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "tracker_rate_hz", _number(self.tracker_rate_hz, "tracker_rate_hz", 1.0, False))
        set_(
            self,
            "tracker_latency_s",
            _number(self.tracker_latency_s, "tracker_latency_s", 0, False),
        )
        set_(self, "tracker_noise_m", _number(self.tracker_noise_m, "tracker_noise_m", 0, False))
        if self.tracker_orientation_noise_rad is not None:
            set_(
                self,
                "tracker_orientation_noise_rad",
                _number(
                    self.tracker_orientation_noise_rad, "tracker_orientation_noise_rad", 0, False
                ),
            )
        if self.imu not in IMU_GRADES:
            raise InvalidInputError("imu", f"expected one of {IMU_GRADES}, got {self.imu!r}")
        sensing = self.base_sensing()  # the sensors and the filter validate the combination
        if self.tracker_rate_hz > sensing.imu.rate:  # found only when the filter runs, else
            raise InvalidInputError(
                "tracker_rate_hz",
                f"must be at most the {self.imu} IMU's rate {sensing.imu.rate:g} Hz (the "
                f"filter corrects at IMU samples), got {self.tracker_rate_hz:g}",
            )

    @property
    def orientation_noise_rad(self) -> float:
        """[rad] the tracker's orientation σ (given, or from its position σ)."""
        if self.tracker_orientation_noise_rad is not None:
            return self.tracker_orientation_noise_rad
        return self.tracker_noise_m / ORIENTATION_BASELINE_M

    def base_sensing(self):
        """The :class:`~itd_pin.estimation.EstimatedBase` (IMU + tracker + filter) it is."""
        from itd_pin.control.sensors import Imu, OpticalTracker
        from itd_pin.estimation.eskf import EstimatedBase

        tracker = OpticalTracker(
            rate=self.tracker_rate_hz,
            latency=self.tracker_latency_s,
            position_noise=self.tracker_noise_m,
            orientation_noise=self.orientation_noise_rad,
            dropout=self.tracker_dropout,
        )
        return EstimatedBase(Imu.grade(self.imu), tracker)

    def label(self) -> str:
        """``"tactical IMU + 100 Hz / 10 ms tracker (σ 0.05 mm)"``."""
        return (
            f"{self.imu} IMU + {self.tracker_rate_hz:g} Hz / "
            f"{self.tracker_latency_s * 1e3:g} ms tracker (σ {self.tracker_noise_m * 1e3:g} mm)"
        )

    def settings(self) -> dict:
        """JSON-serialisable description."""
        return {
            "tracker_rate_hz": self.tracker_rate_hz,
            "tracker_latency_s": self.tracker_latency_s,
            "tracker_noise_m": self.tracker_noise_m,
            "tracker_orientation_noise_rad": self.orientation_noise_rad,
            "tracker_dropout": self.tracker_dropout,
            "imu": self.imu,
        }


# ----------------------------------------------------------------- the estimate's error


@dataclass(frozen=True, eq=False)
class EstimationError:
    """The hand's motion and the estimator's error of it at the controller's instants.

    Attributes:
        time: (n,) [s] controller instants from 0.
        base: (n, 6) the true base deviation from its pose at t = 0, the base's own axes
            (translation [m], rotation vector [rad]: the linearisation's base input).
        error: ``{kind: (n, 6)}`` estimate minus truth of the measured ``pose`` (base
            axes: ``log6(T⁻¹ T̂)``), ``twist`` and ``acceleration`` (base axes at t = 0).
        sensing: what produced it (``None``: exact, undelayed sensing: no error).
    """

    time: np.ndarray
    base: np.ndarray
    error: dict
    sensing: Sensing | None = None


def _deviation(poses: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(n, 6) ``log6(rest⁻¹ T)`` per pose."""
    inv = np.linalg.inv(rest)
    return np.array([pin.log6(inv @ p).vector for p in poses])


def estimation_error(
    sensing: Sensing | None,
    motion,
    duration_s: float,
    sample_time_s: float = 1e-3,
    seed: int = 0,
) -> EstimationError:
    """Run the estimator of ``sensing`` on the hand's ``motion`` over ``[0, duration_s]``.

    The random draws are those :func:`~itd_pin.simulation.loop.simulate` makes for its base
    sensing with the same ``seed`` (the first of ``SeedSequence(seed).spawn(2)``), so the
    error is that of the run ``simulate(..., seed=seed)`` would see.

    Args:
        sensing: the :class:`Sensing`; ``None``: exact sensing (the errors are zero).
        motion: the hand's motion of the base (``state(t) -> BodyState``, world).
        duration_s: [s] run length (> the tracker's latency).
        sample_time_s: [s] the controller's sample time (a multiple of the IMU's 1 ms).
        seed: the run's seed.

    Raises:
        InvalidInputError: a bad duration or sample time, a motion invalid at an instant.
        EstimatorDivergedError: the filter diverged (the message names the sensor).
    """
    duration_s = _number(duration_s, "duration_s", 0.0, True)
    sample_time_s = _number(sample_time_s, "sample_time_s", 0.0, True)
    n = round(duration_s / sample_time_s) + 1
    times = np.arange(n) * sample_time_s
    truth = [motion.state(float(t)) for t in times]
    poses = np.array([s.pose for s in truth])
    rest = poses[0]
    base = _deviation(poses, rest)
    if sensing is None:
        zero = np.zeros((n, 6))
        return EstimationError(times, base, dict.fromkeys(KINDS, zero))
    if not isinstance(sensing, Sensing):
        raise InvalidInputError(
            "sensing", f"expected a Sensing or None, got {type(sensing).__name__}"
        )
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
    est = sensing.base_sensing().measure(motion, times, rng)
    rot0 = rest[:3, :3]
    pose_err = np.array(
        [pin.log6(np.linalg.inv(t.pose) @ e).vector for t, e in zip(truth, est.pose, strict=True)]
    )
    twist = np.array([s.twist for s in truth])
    acc = np.array([s.acceleration for s in truth])

    def local(world: np.ndarray) -> np.ndarray:  # world (lin, ang) -> the base's axes at rest
        return np.column_stack([world[:, :3] @ rot0, world[:, 3:] @ rot0])

    error = {
        "pose": pose_err,
        "twist": local(est.twist - twist),
        "acceleration": local(est.acceleration - acc),
    }
    return EstimationError(times, base, error, sensing)


def _settled(time: np.ndarray, settle: float | None) -> np.ndarray:
    return time >= (time[-1] / 3.0 if settle is None else settle)


def band_rms(signal: np.ndarray, sample_time_s: float, band_hz: Sequence[float]) -> float:
    """RMS of the vector ``signal`` (n, k) within ``band_hz`` [Hz] (Hann-windowed DFT,
    power-normalised: a broadband signal's full band gives its RMS, a sine its ``A/√2``)."""
    lo, hi = band_hz
    n = signal.shape[0]
    win = np.hanning(n)
    spec = np.fft.rfft((signal - signal.mean(axis=0)) * win[:, None], axis=0)
    power = np.abs(spec) ** 2
    power[1 : (n + 1) // 2] *= 2.0  # one-sided
    f = np.fft.rfftfreq(n, sample_time_s)
    sel = (f >= lo) & (f <= hi)
    return float(np.sqrt(power[sel].sum() / (n * np.sum(win * win))))


@dataclass(frozen=True)
class SensedAttenuation:
    """The tool's error under a sensing (position, the chain's controlled axes).

    Attributes:
        attenuation_db: [dB] ``20 log10(hand band RMS / tool band RMS)`` over ``band_hz``.
        broadband_rms_m: [m] the tool's position-error RMS after settling, every frequency.
        hand_rms_m: [m] the hand's (base origin's) position RMS after settling.
        band_hz: [Hz] the band.
        noise_floor_rms_m: [m] the tool's RMS with the hand at rest (``None``: not computed).
    """

    attenuation_db: float
    broadband_rms_m: float
    hand_rms_m: float
    band_hz: tuple
    noise_floor_rms_m: float | None = None


def _position(response: LoopResponse, y: np.ndarray) -> np.ndarray:
    cols = [k for k in response.task_axes if k < 3]
    return y[:, cols]


def attenuation(
    response: LoopResponse,
    estimate: EstimationError,
    band_hz: Sequence[float] = DEFAULT_BAND_HZ,
    floor: EstimationError | None = None,
    settle: float | None = None,
) -> SensedAttenuation:
    """The attenuation and broadband error of ``estimate``'s run on ``response``'s loop
    (``floor``: the estimator's run with the hand at rest, for the noise floor)."""
    band = _band(band_hz, response.sample_time_s)
    mask = _settled(estimate.time, settle)
    y = _position(response, tool_error(response, estimate))[mask]
    hand = estimate.base[mask, :3]
    hand_band = band_rms(hand, response.sample_time_s, band)
    tool_band = band_rms(y, response.sample_time_s, band)
    floor_rms = None
    if floor is not None:
        yf = _position(response, tool_error(response, floor))[_settled(floor.time, settle)]
        floor_rms = float(np.sqrt(np.mean(np.sum(yf * yf, axis=1))))
    hand_c = hand - hand.mean(axis=0)
    return SensedAttenuation(
        20.0 * math.log10(hand_band / max(tool_band, 1e-300)),
        float(np.sqrt(np.mean(np.sum(y * y, axis=1)))),
        float(np.sqrt(np.mean(np.sum(hand_c * hand_c, axis=1)))),
        band,
        floor_rms,
    )


def _band(band_hz, sample_time_s: float) -> tuple[float, float]:
    try:
        lo, hi = (float(b) for b in band_hz)
    except (TypeError, ValueError):
        raise InvalidInputError("band_hz", f"expected (low, high) [Hz], got {band_hz!r}") from None
    nyquist = 0.5 / sample_time_s
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi < nyquist):
        raise InvalidInputError(
            "band_hz", f"expected 0 < low < high < {nyquist:g} Hz (Nyquist), got ({lo:g}, {hi:g})"
        )
    return lo, hi


__all__ = [
    "DEFAULT_BAND_HZ",
    "ORIENTATION_BASELINE_M",
    "EstimationError",
    "SensedAttenuation",
    "Sensing",
    "attenuation",
    "band_rms",
    "estimation_error",
]
