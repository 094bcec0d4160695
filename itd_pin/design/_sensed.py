"""The loop's criteria under a realistic base sensing (``Target.sensing``): design-search's
:mod:`itd_pin.design.sensing` (the shipped estimator run on the design load, the linearised
loop driven by its errors) read at the working tip.

With a :class:`~itd_pin.design.sensing.Sensing`, the estimator's error over the design load
(:func:`~itd_pin.design.sensing.estimation_error`, seeded by ``Target.load_seed``: the run
``simulate(..., seed=load_seed)`` sees) is one per target, whatever the design, and is kept
(:func:`estimate`); each design's loop transfers
(:func:`~itd_pin.design.sensing.loop_response`) give the tool's deviation record
(:func:`~itd_pin.design.sensing.tool_error`), mapped to the tip (``δp - [r]x δθ``). After
the first third of the record (the estimator's and the loop's settling, as
``SimulationResult.rms_m``): ``attenuation_db`` is ``20 log10`` of the hand's band RMS over
the tip's (:func:`~itd_pin.design.sensing.band_rms`, over ``Target.band_hz``; per handle axis
for the worst one), ``broadband_rms_m`` the tip's whole RMS error.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from itd_pin.design.sensing import band_rms, estimation_error, loop_response, tool_error
from itd_pin.design.space import Member
from itd_pin.design.target import Target


@functools.lru_cache(maxsize=8)
def estimate(target: Target):
    """The estimator's error of ``target.sensing`` over ``target``'s design load (kept: it
    does not depend on the design)."""
    load = target.load()
    return estimation_error(
        target.sensing, load.motion, target.load_duration_s, target.sample_time_s,
        target.load_seed,
    )  # fmt: skip


def sensed_criteria(member: Member, target: Target) -> tuple[dict, dict]:
    """``(criteria, details)``: ``attenuation_db``, ``worst_axis_attenuation_db``,
    ``broadband_rms_m`` under ``target.sensing`` (module docstring).

    Raises:
        UnstableLoopError: the sampled loop is unstable.
        EstimatorDivergedError: the estimator diverged on the design load.
    """
    est = estimate(target)
    response = loop_response(member.loop_robot, est.time.size, target.controller())
    y = tool_error(response, est)
    home = member.chain.workspace.home
    r = home[:3, :3] @ member.tip_in_tool
    tip = y[:, :3] - y[:, 3:] @ pin.skew(r).T
    settled = est.time >= est.time[-1] / 3.0
    hand, tip = est.base[settled, :3], tip[settled]
    t, band = target.sample_time_s, target.band_hz
    per_axis = [
        20.0 * np.log10(band_rms(hand[:, [j]], t, band) / band_rms(tip[:, [j]], t, band))
        for j in range(3)
    ]
    criteria = {
        "attenuation_db": float(20.0 * np.log10(band_rms(hand, t, band) / band_rms(tip, t, band))),
        "worst_axis_attenuation_db": float(min(per_axis)),
        "broadband_rms_m": float(np.sqrt(np.mean(np.sum(tip * tip, axis=1)))),
    }
    return criteria, {"attenuation_per_axis_db": per_axis}


__all__ = ["estimate", "sensed_criteria"]
