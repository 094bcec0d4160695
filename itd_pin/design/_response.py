r"""The tremor-band attenuation and the broadband residual of a design, from the linearised
sampled-data loop (:func:`~itd_pin.analysis.frequency_response`).

The loop is linear about the tool held at its home pose, the handle at rest: the complex
transfer ``T(f)`` (6 x 6, at the controller's sample instants) from the handle's motion to the
tool's deviation. The working tip sits at ``r`` (world axes) from the tool frame's origin, so
its deviation is ``δp_tip = δp - [r]x δθ``: :func:`tip_transfer` keeps the three handle
translations (the design load's axes, :mod:`itd_pin.design.load`) as columns.

* **Attenuation** over the band: with the tremor's spectral shape ``w(f)``
  (:func:`~itd_pin.design.load.tremor_psd`) at the tremor tones in the band, the power ratio
  of the tip's deviation to the handle's motion,
  ``A_j = -10 log10(Σ_k w_k |T_tip[:, j](f_k)|^2 / Σ_k w_k)`` per handle axis ``j``;
  ``attenuation_db`` is that of an isotropic tremor (the three axes' powers summed) and
  ``worst_axis_attenuation_db`` the smallest ``A_j``.
* **Broadband residual** (ideal sensing): the tip's RMS deviation in steady state under the
  whole design load, tone by tone, ``|Σ_j T_tip[:, j](f_k) a_kj e^{i φ_kj}|^2 / 2`` summed
  (exact for the linear loop: the tones' frequencies are distinct).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.analysis.frequency import FrequencyResponse, frequency_response
from itd_pin.control.controller import ControllerConfig
from itd_pin.design.load import DesignLoad, tremor_frequencies, tremor_psd
from itd_pin.design.space import Member


def tip_transfer(response: FrequencyResponse, tip_world: np.ndarray) -> np.ndarray:
    """(nf, 3, 3) complex: handle translation (columns x, y, z) -> the tip's position
    deviation (world axes), for a tip at ``tip_world`` (3,) [m] from the tool frame's origin."""
    t = response.tool
    return t[:, :3, :3] - pin.skew(np.asarray(tip_world, dtype=float)) @ t[:, 3:, :3]


def band_frequencies(band_hz: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """``(frequencies [Hz], weights)``: the tremor tones strictly inside ``band_hz`` and the
    tremor's spectral shape there (uniform where the band lies outside the tremor's)."""
    f = tremor_frequencies(band_hz)
    if f.size == 0:  # a band narrower than the tones' spacing: its centre
        f = np.array([0.5 * (band_hz[0] + band_hz[1])])
    w = tremor_psd(f)
    return f, (w if w.sum() > 0 else np.ones_like(f))


def attenuation(transfer: np.ndarray, weights: np.ndarray) -> tuple[float, float, np.ndarray]:
    """``(attenuation_db, worst_axis_attenuation_db, per_axis_db (3,))`` from the tip's
    transfer at the band's tones and the tremor's weights there (module docstring)."""
    power = (np.abs(transfer) ** 2).sum(axis=1)  # (nf, 3): per handle axis
    per_axis = weights @ power / weights.sum()
    per_axis_db = -10.0 * np.log10(per_axis)
    return float(-10.0 * np.log10(per_axis.mean())), float(per_axis_db.min()), per_axis_db


def broadband_rms(transfer: np.ndarray, frequencies: np.ndarray, load: DesignLoad) -> float:
    """[m] the tip's steady-state RMS deviation under ``load`` (ideal sensing), from the tip's
    transfer at ``frequencies`` (which must hold every tone of the load)."""
    motion = load.motion
    index = np.searchsorted(frequencies, motion.frequencies[:, :3])
    phasor = motion.amplitudes[:, :3] * np.exp(1j * (motion.phases[:, :3] - np.pi / 2))
    total = 0.0
    for k in range(motion.amplitudes.shape[0]):
        u = np.zeros(3, dtype=complex)
        for j in range(3):
            u += transfer[index[k, j], :, j] * phasor[k, j]
        total += 0.5 * float(np.vdot(u, u).real)
    return float(np.sqrt(total))


def load_frequencies(band_hz: tuple[float, float], load: DesignLoad) -> np.ndarray:
    """[Hz] the band's tones and every tone of the load, sorted, each once."""
    return np.unique(np.r_[band_frequencies(band_hz)[0], load.motion.frequencies[:, :3].ravel()])


def response(
    member: Member, controller: ControllerConfig, frequencies: np.ndarray, delay_s: float
) -> FrequencyResponse:
    """The loop's :class:`FrequencyResponse` of ``member.loop_robot`` (the ITD II's ``Robot``
    with its closed-form control model, else the chain) at the tool's home pose (the chain's
    workspace home, the handle at rest at identity)."""
    home = member.chain.workspace.home
    return frequency_response(member.loop_robot, home, controller, frequencies, delay=delay_s)


__all__ = [
    "attenuation",
    "band_frequencies",
    "broadband_rms",
    "load_frequencies",
    "response",
    "tip_transfer",
]
