r"""What the base sensing costs a design: the tool's error under an IMU + tracker estimator,
from the linearised sampled-data loop driven by the estimator's own errors.

The loop is linear about a tool pose held at rest (:mod:`itd_pin.analysis`), and the
controller reads the base only through its measured pose, twist and acceleration. So with a
sensing whose estimate is the truth plus an error :math:`e`, the tool's deviation is

.. math::

    y = H_b\,b + \sum_{c \in \{\text{pose, twist, acceleration}\}} H_c\,e_c ,

:math:`H_b` the loop's transfer from the base motion ``b`` under exact, undelayed
measurement, :math:`H_c` its transfer from an error of the measured signal ``c`` (the
controller's gains on that signal, through each timing path, into the closed loop:
:func:`~itd_pin.analysis.sampled.reference_injection` with a unit signal). The estimate's
error is not modelled: it is *run* — the shipped estimator
(:class:`~itd_pin.estimation.EstimatedBase`: the IMU and the tracker simulated, the
error-state Kalman filter on them, multi-rate, late frames re-propagated) on the hand's
motion, seeded as :func:`~itd_pin.simulation.loop.simulate` seeds it, so the prediction is
of the same realisation a time-domain run sees. Both transfers are applied to the record
at its DFT bins (circular: the record's first third, discarded as in
:meth:`~itd_pin.simulation.result.SimulationResult.rms_m`, holds the wrap-around). The
estimate's error does not depend on the robot: one estimator run serves every design.

:func:`sensing_map` sweeps tracker rate, latency and noise and the IMU grade for one robot
and names the cheapest sensings that reach a target. Modules:
:mod:`~itd_pin.design._estimate` (the sensing, the estimator's run, the attenuation),
:mod:`~itd_pin.design._sensed_loop` (the loop's transfers), this one (the map).

Attenuation [dB] is ``20 log10`` of the hand's position RMS over the tool's position-error
RMS, both restricted to a frequency band (a Hann-windowed DFT of the settled record); the
broadband RMS is the tool's whole position error after settling; the noise floor the same
with the hand at rest. ``tests/design/test_sensing.py`` checks the prediction against
:func:`~itd_pin.simulation.loop.simulate` of the same run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from itd_pin.design._estimate import (
    DEFAULT_BAND_HZ,
    ORIENTATION_BASELINE_M,
    EstimationError,
    SensedAttenuation,
    Sensing,
    _band,
    _number,
    attenuation,
    band_rms,
    estimation_error,
)
from itd_pin.design._sensed_loop import KINDS, LoopResponse, loop_response, tool_error
from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    from itd_pin.analysis.hooks import LinearisableRobot
    from itd_pin.control.controller import Controller, ControllerConfig
    from itd_pin.experiments.executor import DaskClient
    from itd_pin.model.chain import ClosedChain
    from itd_pin.motion.base import Motion
    from itd_pin.simulation.plant import Plant, PlantConfig

# ----------------------------------------------------------------- the sensing map

GRADE_ORDER = ("consumer", "tactical", "ideal")
"""IMU grades from the cheapest (the order in which :func:`sensing_map` prefers them)."""


def _estimate_job(job: tuple) -> EstimationError:
    """One map cell's estimator run (a picklable top-level function of one argument)."""
    sensing, motion, duration_s, sample_time_s, seed = job
    return estimation_error(sensing, motion, duration_s, sample_time_s, seed)


@dataclass(frozen=True, eq=False)
class SensingMap:
    """Attenuation over a sweep of sensings, and the cheapest that reach a target.

    Attributes:
        cells: one dict per sensing: its :meth:`Sensing.settings`, ``attenuation_db``,
            ``broadband_rms_m``, ``noise_floor_rms_m`` (``None`` unless asked),
            ``meets`` (attenuation >= the target).
        target_db: [dB] the attenuation asked for over ``band_hz``.
        band_hz: [Hz].
        hand_rms_m: [m] the hand's position RMS of the load.
        settings: the sweep (JSON-serialisable).
    """

    cells: list
    target_db: float
    band_hz: tuple
    hand_rms_m: float
    settings: dict

    def cheapest(self) -> list[dict]:
        """The cells meeting the target that no other meeting cell undercuts on every count
        (IMU grade by :data:`GRADE_ORDER`, larger tracker noise, lower rate, longer latency
        all cheaper), cheapest grade first, then the lowest rate."""

        def cost(c):
            return (
                GRADE_ORDER.index(c["imu"]),
                -c["tracker_noise_m"],
                c["tracker_rate_hz"],
                -c["tracker_latency_s"],
            )

        ok = [c for c in self.cells if c["meets"]]
        out = []
        for c in ok:
            a = cost(c)
            if not any(
                cost(o) != a and all(x <= y for x, y in zip(cost(o), a, strict=True)) for o in ok
            ):
                out.append(c)
        return sorted(out, key=cost)

    def requirement(self) -> str:
        """One sentence: ``"15 dB over 6–12 Hz needs a consumer IMU with a σ 0.05 mm
        tracker at ≥ 100 Hz and ≤ 10 ms (or ≥ 200 Hz at ≤ 20 ms)"``, or that no swept
        sensing reaches it and the best it gets."""
        head = f"{self.target_db:g} dB over {self.band_hz[0]:g}–{self.band_hz[1]:g} Hz"
        best = self.cheapest()
        if not best:
            top = max(self.cells, key=lambda c: c["attenuation_db"])
            return (
                f"{head}: no swept sensing reaches it; the best, {_label(top)}, gives "
                f"{top['attenuation_db']:.1f} dB"
            )
        first = best[0]
        same = [
            c
            for c in best
            if c["imu"] == first["imu"] and c["tracker_noise_m"] == first["tracker_noise_m"]
        ]
        pairs = [
            f"≥ {c['tracker_rate_hz']:g} Hz at ≤ {c['tracker_latency_s'] * 1e3:g} ms" for c in same
        ]
        more = f" (or {', or '.join(pairs[1:])})" if len(pairs) > 1 else ""
        return (
            f"{head} needs a {first['imu']} IMU with a σ {first['tracker_noise_m'] * 1e3:g} "
            f"mm tracker at {pairs[0]}{more}"
        )

    def as_dict(self) -> dict:
        """JSON-serialisable."""
        return {
            "target_db": self.target_db,
            "band_hz": list(self.band_hz),
            "hand_rms_m": self.hand_rms_m,
            "requirement": self.requirement(),
            "cheapest": self.cheapest(),
            "cells": self.cells,
            "settings": self.settings,
        }


def _label(c: dict) -> str:
    return (
        f"{c['imu']} IMU + {c['tracker_rate_hz']:g} Hz / {c['tracker_latency_s'] * 1e3:g} ms "
        f"(σ {c['tracker_noise_m'] * 1e3:g} mm)"
    )


def _values(values, name: str) -> list:
    try:
        out = list(values)
    except TypeError:
        raise InvalidInputError(name, f"expected a sequence, got {values!r}") from None
    if not out:
        raise InvalidInputError(name, "expected at least one value")
    return out


def sensing_map(
    robot: ClosedChain | LinearisableRobot,
    rates: Sequence[float] = (60.0, 100.0, 200.0, 500.0),
    latencies: Sequence[float] = (5e-3, 10e-3, 20e-3),
    noises: Sequence[float] = (0.05e-3,),
    grades: Sequence[str] = ("consumer", "tactical"),
    target_db: float = 15.0,
    band_hz: Sequence[float] = DEFAULT_BAND_HZ,
    *,
    motion: Motion | None = None,
    duration_s: float = 2.0,
    seed: int = 0,
    controller: Controller | ControllerConfig | None = None,
    plant: Plant | PlantConfig | None = None,
    noise_floor: bool = False,
    executor: str | DaskClient = "serial",
) -> SensingMap:
    """The attenuation of ``robot``'s loop over a sweep of sensings (every combination of
    tracker rate [Hz], latency [s], position σ [m] and IMU grade), and the cheapest reaching
    ``target_db`` [dB] over ``band_hz`` [Hz].

    Args:
        robot: as in :func:`loop_response`.
        rates: [Hz] tracker frame rates.
        latencies: [s] tracker latencies.
        noises: [m] tracker position σ's.
        grades: IMU grades (:data:`~itd_pin.control.sensing.grades.IMU_GRADES`).
        target_db: [dB] attenuation asked for.
        band_hz: [Hz] (low, high).
        motion: the hand's motion (default: the issue's case, 0.2 mm at 9 Hz along x).
        duration_s: [s] each run's length (the first third settles).
        seed: the runs' seed (every cell the same).
        controller: as in :func:`loop_response`.
        plant: as in :func:`loop_response`.
        noise_floor: also run each sensing with the hand at rest (twice the cost).
        executor: ``"serial"``, ``"process"`` or a ``dask.distributed.Client``
            (:func:`~itd_pin.experiments.executor.map_jobs`); the same result from each.

    Raises:
        InvalidInputError: an empty sweep or an invalid value (named), a bad band or target.
    """
    from itd_pin import motion as motions
    from itd_pin.experiments.executor import map_jobs

    target_db = _number(target_db, "target_db", -math.inf, False)
    hand = motions.sine("x", 0.2e-3, 9.0) if motion is None else motion
    sweep = {
        "imu": _values(grades, "grades"),
        "tracker_noise_m": _values(noises, "noises"),
        "tracker_rate_hz": _values(rates, "rates"),
        "tracker_latency_s": _values(latencies, "latencies"),
    }
    sensings = [
        Sensing(tracker_rate_hz=r, tracker_latency_s=lat, tracker_noise_m=nz, imu=g)
        for g in sweep["imu"]
        for nz in sweep["tracker_noise_m"]
        for r in sweep["tracker_rate_hz"]
        for lat in sweep["tracker_latency_s"]
    ]
    still = motions.StaticPose()
    jobs = [(s, hand, duration_s, 1e-3, seed) for s in sensings]
    if noise_floor:
        jobs += [(s, still, duration_s, 1e-3, seed) for s in sensings]
    first = _estimate_job(jobs[0])  # validates the run (and the band) before the sweep
    response = loop_response(robot, first.time.shape[0], controller, plant)
    band = _band(band_hz, response.sample_time_s)
    runs = [first, *map_jobs(_estimate_job, jobs[1:], executor)]
    cells, hand_rms = [], None
    for k, s in enumerate(sensings):
        floor = runs[len(sensings) + k] if noise_floor else None
        res = attenuation(response, runs[k], band, floor)
        hand_rms = res.hand_rms_m
        cells.append(
            {
                **s.settings(),
                "attenuation_db": res.attenuation_db,
                "broadband_rms_m": res.broadband_rms_m,
                "noise_floor_rms_m": res.noise_floor_rms_m,
                "meets": bool(res.attenuation_db >= target_db),
            }
        )
    settings = {
        **{k: list(v) for k, v in sweep.items()},
        "duration_s": duration_s,
        "seed": seed,
        "motion": repr(hand),
        "noise_floor": noise_floor,
    }
    return SensingMap(cells, target_db, band, float(hand_rms), settings)


__all__ = [
    "DEFAULT_BAND_HZ",
    "GRADE_ORDER",
    "KINDS",
    "ORIENTATION_BASELINE_M",
    "EstimationError",
    "LoopResponse",
    "SensedAttenuation",
    "Sensing",
    "SensingMap",
    "attenuation",
    "band_rms",
    "estimation_error",
    "loop_response",
    "sensing_map",
    "tool_error",
]
