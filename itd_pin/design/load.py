r"""The design load: the hand's motion a design is sized against, calibrated on published data.

A surgeon's hand moves the handle by a physiological tremor plus a voluntary drift. The
design load is a seeded sum of sinusoids (a :class:`~itd_pin.motion.MultiSine`, the form
:func:`~itd_pin.simulation.loop.simulate` takes as the base motion), isotropic in the three
translations of the handle (rotations of the handle are not part of the load: the published
statistics are of tip displacement):

* **tremor** — one tone per :data:`TREMOR_STEP_HZ` strictly inside the 6–12 Hz band, its power
  shaped by a raised cosine (Hann window) over the band, :func:`tremor_psd`: zero at the band's
  edges, its peak at 9 Hz. Wells et al. 2013 (hand-held micromanipulator tremor
  measurements: 144–285 µm 3-D RMS, the spectrum peaking in 6–12 Hz) give the band and the
  peak; Riviere, Rader and Khosla 1997 (surgeons' tremor: 49 µm RMS holding still, 133 µm
  while acting) its RMS: the 6–12 Hz component's 3-D RMS is **133 µm** while acting
  (``activity="acting"``, the default: the case the robot must hold) and **49 µm** holding
  still (``activity="holding"``).
* **drift** — voluntary motion, one tone per :data:`DRIFT_STEP_HZ` in 0.25–2 Hz with amplitude
  falling as ``1/f``, scaled so that the whole load's 3-D RMS is Wells 2013's upper end,
  **285 µm**, while acting, and its lower end, **144 µm**, holding still.

Reading the published numbers as 3-D RMS (square root of the summed per-axis mean squares)
is ours; the per-axis RMS is ``1/sqrt(3)`` of each. The tones lie on grids whose common
period is :data:`PERIOD_S` (4 s): over whole periods the RMS of the sampled load equals its
analytic value, and the tremor alone repeats every 2 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.motion.sines import MultiSine

TREMOR_BAND_HZ = (6.0, 12.0)
"""[Hz] the tremor band (Wells 2013's spectral peak)."""
TREMOR_STEP_HZ = 0.5
"""[Hz] spacing of the tremor's tones (common period 2 s)."""
DRIFT_BAND_HZ = (0.25, 2.0)
"""[Hz] the voluntary drift's band."""
DRIFT_STEP_HZ = 0.25
"""[Hz] spacing of the drift's tones (common period 4 s)."""
PERIOD_S = 4.0
"""[s] the load's common period (every tone a whole number of cycles)."""

ACTIVITY_RMS_M = {
    "acting": (133e-6, 285e-6),
    "holding": (49e-6, 144e-6),
}
"""``activity -> (tremor 3-D RMS, total 3-D RMS)`` [m]: Riviere 1997's tremor (133 µm acting,
49 µm holding still) and Wells 2013's range of total 3-D RMS (285 µm, 144 µm)."""


def tremor_frequencies(band_hz: tuple[float, float] = TREMOR_BAND_HZ) -> np.ndarray:
    """[Hz] the tremor tones strictly inside ``band_hz``, every :data:`TREMOR_STEP_HZ`."""
    lo, hi = band_hz
    k = np.arange(np.floor(lo / TREMOR_STEP_HZ) + 1, np.ceil(hi / TREMOR_STEP_HZ))
    return k * TREMOR_STEP_HZ


def tremor_psd(frequency_hz: np.ndarray | float) -> np.ndarray:
    """The tremor's spectral shape (relative power density, peak 1 at 9 Hz): a raised cosine
    ``sin^2(pi (f - 6) / 6)`` over 6–12 Hz, zero outside (Wells 2013's 6–12 Hz peak)."""
    f = np.asarray(frequency_hz, dtype=float)
    lo, hi = TREMOR_BAND_HZ
    inside = (f > lo) & (f < hi)
    return np.where(inside, np.sin(np.pi * (f - lo) / (hi - lo)) ** 2, 0.0)


def drift_frequencies() -> np.ndarray:
    """[Hz] the drift tones, every :data:`DRIFT_STEP_HZ` over :data:`DRIFT_BAND_HZ`."""
    n = round((DRIFT_BAND_HZ[1] - DRIFT_BAND_HZ[0]) / DRIFT_STEP_HZ)
    return DRIFT_BAND_HZ[0] + DRIFT_STEP_HZ * np.arange(n + 1)


@dataclass(frozen=True, eq=False)
class DesignLoad:
    """The hand's motion of the design load and its samples.

    Attributes:
        motion: the base motion (:class:`~itd_pin.motion.MultiSine` about the identity),
            as :func:`~itd_pin.simulation.loop.simulate` takes it.
        tremor: its tremor part alone (same form).
        drift: its drift part alone.
        times: (N,) [s] sample times, ``0 .. duration_s`` (end excluded).
        positions: (N, 3) [m] the handle's offset from its centre, world axes, at ``times``.
        velocities: (N, 3) [m/s].
        accelerations: (N, 3) [m/s^2].
        tremor_rms_m: [m] the tremor's 3-D RMS (analytic, long-time).
        rms_m: [m] the whole load's 3-D RMS (analytic, long-time).
    """

    motion: MultiSine
    tremor: MultiSine
    drift: MultiSine
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    tremor_rms_m: float
    rms_m: float


def _tones(freqs: np.ndarray, power: np.ndarray, rms_axis: float, rng) -> tuple:
    """(K, 6) amplitudes, frequencies, phases of tones of relative ``power`` on x, y, z whose
    per-axis RMS is ``rms_axis`` (``sum a^2 / 2 = rms^2``)."""
    amp = np.sqrt(2.0 * power / power.sum()) * rms_axis
    k = freqs.size
    amplitudes = np.zeros((k, 6))
    amplitudes[:, :3] = amp[:, None]
    frequencies = np.tile(freqs[:, None], (1, 6))
    phases = np.zeros((k, 6))
    phases[:, :3] = rng.uniform(0.0, 2.0 * np.pi, (k, 3))
    return amplitudes, frequencies, phases


def design_load(
    duration_s: float = 2.0,
    seed: int = 0,
    activity: str = "acting",
    sample_rate_hz: float = 1000.0,
) -> DesignLoad:
    """The design load (module docstring): tremor plus drift, seeded, with its samples.

    Args:
        duration_s: [s] length of the sampled record (> 0; the motion itself is periodic,
            :data:`PERIOD_S`).
        seed: seed of the tones' phases (same seed, same load).
        activity: ``"acting"`` (Riviere 1997's 133 µm tremor, 285 µm in all) or
            ``"holding"`` (49 µm, 144 µm).
        sample_rate_hz: [Hz] rate of the samples (above twice the tremor band's top).

    Raises:
        InvalidInputError: a duration or rate that is not a finite number > 0, a rate not
            above 24 Hz, or an unknown activity.
    """
    for name, value in (("duration_s", duration_s), ("sample_rate_hz", sample_rate_hz)):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float, np.floating, np.integer))
            or not (np.isfinite(value) and value > 0)
        ):
            raise InvalidInputError(name, f"must be a finite number > 0, got {value!r}")
    if sample_rate_hz <= 2 * TREMOR_BAND_HZ[1]:
        raise InvalidInputError(
            "sample_rate_hz", f"must exceed {2 * TREMOR_BAND_HZ[1]:g} Hz, got {sample_rate_hz:g}"
        )
    if activity not in ACTIVITY_RMS_M:
        raise InvalidInputError(
            "activity", f"expected one of {tuple(ACTIVITY_RMS_M)}, got {activity!r}"
        )
    tremor_3d, total_3d = ACTIVITY_RMS_M[activity]
    drift_3d = np.sqrt(total_3d**2 - tremor_3d**2)
    rng = np.random.default_rng(seed)
    f_t = tremor_frequencies()
    tremor = MultiSine(*_tones(f_t, tremor_psd(f_t), tremor_3d / np.sqrt(3.0), rng))
    f_d = drift_frequencies()
    drift = MultiSine(*_tones(f_d, 1.0 / f_d**2, drift_3d / np.sqrt(3.0), rng))  # amp ~ 1/f
    motion = tremor + drift
    times = np.arange(round(duration_s * sample_rate_hz)) / sample_rate_hz
    w = 2.0 * np.pi * motion.frequencies[:, :3]
    arg = w[None] * times[:, None, None] + motion.phases[None, :, :3]
    amp = motion.amplitudes[None, :, :3]
    return DesignLoad(
        motion,
        tremor,
        drift,
        times,
        (amp * np.sin(arg)).sum(axis=1),
        (amp * w * np.cos(arg)).sum(axis=1),
        (-amp * w**2 * np.sin(arg)).sum(axis=1),
        float(tremor_3d),
        float(total_3d),
    )


__all__ = [
    "ACTIVITY_RMS_M",
    "DRIFT_BAND_HZ",
    "DRIFT_STEP_HZ",
    "PERIOD_S",
    "TREMOR_BAND_HZ",
    "TREMOR_STEP_HZ",
    "DesignLoad",
    "design_load",
    "drift_frequencies",
    "tremor_frequencies",
    "tremor_psd",
]
