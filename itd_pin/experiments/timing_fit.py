"""``itd-pin reproduce --fit-timing``: which loop timing did the paper simulate?

The grid (:func:`grid`), in whole 1 ms samples: the base sensor's latency 0 or 1
sample (on every path), a computation delay of 0 or 1 sample (the force applied one
sample after its measurements), the rates sensed or obtained by backward differences of
the measured pose (:data:`~itd_pin.experiments.timing.RATES`), the reference path
delayed by 0 or 1 sample more, the feed-forward path by 0–3, the hold plain or
compensated, gravity from the feed-forward's path or the reference's (where the two
paths differ; on one path the switch changes nothing and that structure is run once).
28 path structures times 8 = 224. Each row is marked ``realisable`` or not
(:attr:`~itd_pin.experiments.paper.Profile.realisable`: a sensor latency of at least one
sample, differenced rates): 56 are.

Two stages. **Screen** (:func:`model_scores`, instant): the analytic timing
model calibrates the slider mass and predicts Figs. 4, 5 and 8 for every
structure; the :data:`SIMULATED` best by that model's score go on. **Fit**
per structure (:func:`fit_structure`, one job for the executor): the slider
mass is recalibrated to the paper's Fig. 4 PD-only 0.3, starting from the
analytic timing model (:mod:`itd_pin.experiments.timing`) and corrected by
simulation (secant steps on log mass until within 0.2 dB); then Fig. 4 PD+FF,
Fig. 5 PD and PD+FF, the Fig. 8 delay for 0.3 mm (two simulated delays
bracketing the model's prediction, interpolated; the error is linear in the
delay there) and Fig. 9 (PD, PD+FF, :data:`FIT_SEEDS` noise seeds) are
simulated with the quick durations. The score is the RMS of the distances in
dB to the eight published numbers other than the calibration target. The same is done
within the realisable rows alone (their :data:`SIMULATED` best by the screen): the best
realisable structure, reported beside the best overall (``best_realisable``,
``ranking_realisable``).

**Leave-one-out** (:func:`leave_one_out`): for each of the eight scored numbers, the
procedure is run again without it: the screen ranks the grid on the model's other
numbers, its :data:`SIMULATED` best are scored on the other seven simulated numbers,
and the chosen structure's value of the left-out number is its prediction. The
simulations are the same whichever number is left out (a structure's values do not
depend on the score), so :func:`fit` simulates once the union of the nine screens' best
(the full fit's and one per left-out number) and leaving a number out only re-ranks. The
realisable structures get their own leave-one-out (``leave_one_out_realisable``: the same
procedure within the realisable rows).
"""

from __future__ import annotations

import itertools
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.experiments import paper
from itd_pin.experiments.calibration import PAPER_FIG4_PD_TRANSFER
from itd_pin.experiments.fit_targets import (
    CALIBRATION_KEY,
    FITTED_PROFILES,
    INPUTS,
    NUMBERS,
    RESULT_PATHS,
    ROLES,
    result_roles,
)
from itd_pin.experiments.paper import Profile

if TYPE_CHECKING:
    from collections.abc import Callable

    from itd_pin.experiments.executor import DaskClient

TS = paper.COMMON["sample_time"]
SENSOR_SAMPLES = (0, 1)
COMPUTATION_SAMPLES = (0, 1)
REFERENCE_SAMPLES = (0, 1)
FEEDFORWARD_SAMPLES = (0, 1, 2, 3)
FIT_SEEDS = 2
SIMULATED = 8
"""Structures simulated after the screen (the model's best)."""
MODELLED = ("fig4_ff", "fig5_pd", "fig5_ff", "fig8_delay")
"""The numbers the analytic model predicts (Fig. 9 is noise-driven: simulation only)."""
MODEL_MISS_DB = 60.0
"""[dB] the screen's score for a number the model predicts as exactly 0 (no lag anywhere)."""
CALIBRATION_TOL_DB = 0.2
LOO_NEAR_DB = 0.5
"""[dB] structures whose leave-one-out score is this close to the chosen one's are reported
beside it (how much the left-out number was decided by the others)."""


def db(value: float | None, reference: float) -> float | None:
    """Distance in dB (20 log10 of the ratio); ``None`` if there is no value."""
    if value is None or not value > 0:
        return None
    return 20.0 * math.log10(value / reference)


def grid() -> list[Profile]:
    """The documented grid of timing structures (module doc). Names: ``r{n}-f{n}-{hold}-g{f|r}``
    for the paper's own mechanisms, prefixed ``s{n}-c{n}-{s|d}-`` (sensor, computation,
    rates) where any of the three is not 0, 0, sensed."""
    from itd_pin.experiments.timing import RATES

    out = []
    for ns, nc, rates, nr, nf, hold, gravity in itertools.product(
        SENSOR_SAMPLES,
        COMPUTATION_SAMPLES,
        RATES,
        REFERENCE_SAMPLES,
        FEEDFORWARD_SAMPLES,
        ("zoh", "compensated"),
        ("feedforward", "reference"),
    ):
        if nf == nr and gravity == "reference":
            continue  # one path: the gravity switch changes nothing
        name = f"r{nr}-f{nf}-{hold}-g{gravity[0]}"
        if (ns, nc, rates) != (0, 0, "sensed"):
            name = f"s{ns}-c{nc}-{rates[0]}-{name}"
        out.append(
            Profile(
                name,
                ns * TS,
                nr * TS,
                nf * TS,
                gravity,
                hold,
                paper.DEVICE.slider_mass,
                computation_delay=nc * TS,
                rates=rates,
            )
        )
    return out


def realisable(row: dict) -> bool:
    """Whether a screen or fit row's structure is realisable
    (:attr:`~itd_pin.experiments.paper.Profile.realisable`)."""
    return paper.profile(row["profile"]).realisable


def _model(prof: Profile, frequency: float, feedforward: str, sensor_delay=None) -> float:
    from itd_pin.experiments import timing
    from itd_pin.robots.itd2.robot import Robot

    robot = Robot(prof.params())
    cfg = prof.controller(feedforward)
    delay = prof.sensor_delay if sensor_delay is None else sensor_delay
    lags = timing.path_lags(cfg, delay, prof.rates)
    share, gamma = timing.slider_share(robot), timing.gravity_stiffness(robot)
    return abs(timing.transfer_estimate(frequency, cfg.omega, share, gamma, lags))


def model_slider_mass(prof: Profile, target: float = PAPER_FIG4_PD_TRANSFER) -> float | None:
    """[kg] the slider mass at which the timing model gives Fig. 4 PD = ``target``
    (``None`` if no mass in 20 g … 3 kg does)."""
    from scipy.optimize import brentq

    masses = np.exp(np.linspace(np.log(0.02), np.log(3.0), 25))
    f = [_model(prof.with_mass(m), 12.0, "none") - target for m in masses]
    for k in range(len(masses) - 1):
        if f[k] * f[k + 1] < 0:
            return float(
                brentq(
                    lambda m: _model(prof.with_mass(m), 12.0, "none") - target,
                    masses[k],
                    masses[k + 1],
                    xtol=1e-4,
                )
            )
    return None


def model_scores(prof: Profile) -> dict:
    """The analytic screen of one structure: calibrated mass, predicted numbers, score."""
    from scipy.optimize import brentq

    mass = model_slider_mass(prof)
    out = {"profile": prof.as_dict(), "describe": prof.describe(), "slider_mass": mass}
    out["realisable"] = prof.realisable
    if mass is None:
        out.update(values={}, errors_db={}, score_db=None)
        return out
    p = prof.with_mass(mass)
    amp = paper.STIMULI["fig8"][1]
    values = {
        "fig4_ff": _model(p, 12.0, "closed_form"),
        "fig5_pd": _model(p, 1.0, "none"),
        "fig5_ff": _model(p, 1.0, "closed_form"),
    }
    try:
        values["fig8_delay"] = float(
            brentq(lambda d: _model(p, 1.0, "closed_form", d) * amp - 0.3e-3, 0.0, 0.02)
        )
    except ValueError:
        values["fig8_delay"] = None
    ref = {key: r for key, _, r in NUMBERS}
    errors = {key: db(values[key], ref[key]) for key in MODELLED}
    # the model predicts no error at all (no lag on any path): a miss, scored MODEL_MISS_DB
    scored = [MODEL_MISS_DB if e is None else e for e in errors.values()]
    out.update(values=values, errors_db=errors)
    out["score_db"] = float(np.sqrt(np.mean(np.square(scored))))
    return out


def _rms(values: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def screen_score(row: dict, keys: tuple[str, ...] = MODELLED) -> float | None:
    """The screen's score of one :func:`model_scores` row over ``keys`` (RMS dB; a number the
    model predicts as exactly 0 counts :data:`MODEL_MISS_DB`)."""
    if row["score_db"] is None:
        return None
    errors = row["errors_db"]
    return _rms([MODEL_MISS_DB if errors[k] is None else errors[k] for k in keys])


def fit_score(errors: dict, keys: tuple[str, ...] | None = None) -> float | None:
    """The fit's score over ``keys`` (default: every number of :data:`NUMBERS`): the RMS of
    the finite distances [dB] (``None`` if none is)."""
    keys = tuple(k for k, _, _ in NUMBERS) if keys is None else keys
    finite = [errors[k] for k in keys if errors.get(k) is not None]
    return _rms(finite) if finite else None


def screened(
    screen: list[dict], left_out: str | None = None, only_realisable: bool = False
) -> list[dict]:
    """The :data:`SIMULATED` best of the screen (of its realisable rows with
    ``only_realisable``), ranked without ``left_out``."""
    keys = tuple(k for k in MODELLED if k != left_out)
    rows = [r for r in screen if realisable(r)] if only_realisable else screen
    scored = [(screen_score(r, keys), r) for r in rows]
    scored = [(sc, r) for sc, r in scored if sc is not None]
    scored.sort(key=lambda sr: sr[0])  # stable: ties keep the screen's order
    return [r for _, r in scored[:SIMULATED]]


def leave_one_out(res: dict, only_realisable: bool = False) -> list[dict]:
    """One row per scored number: the fit run without it (module doc), and what the chosen
    structure predicts for it.

    Args:
        res: a :func:`fit` result (its ``screen``, ``ranking``, ``ranking_realisable`` and
            ``also_simulated``).
        only_realisable: the procedure within the realisable structures.

    Returns:
        Rows ``{"left_out", "label", "paper", "structure", "describe", "slider_mass",
        "predicted", "distance_db", "score_db" (RMS over the other seven), "near" (how many
        simulated candidates score within :data:`LOO_NEAR_DB` of it), "near_range_db"
        ([min, max] of their distances on the left-out number)}``.
    """
    runs = res["ranking"] + res.get("ranking_realisable", []) + res.get("also_simulated", [])
    simulated = {r["profile"]["name"]: r for r in runs}
    rows = []
    for key, label, ref in NUMBERS:
        others = tuple(k for k, _, _ in NUMBERS if k != key)
        cands = [
            simulated[r["profile"]["name"]] for r in screened(res["screen"], key, only_realisable)
        ]
        scored = [(fit_score(c["errors_db"], others), c) for c in cands]
        scored = [(sc, c) for sc, c in scored if sc is not None]
        scored.sort(key=lambda sc: sc[0])
        best_score, best = scored[0]
        near = [c for sc, c in scored if sc <= best_score + LOO_NEAR_DB]
        spread = [c["errors_db"][key] for c in near if c["errors_db"][key] is not None]
        rows.append(
            {
                "left_out": key,
                "label": label,
                "paper": ref,
                "structure": best["profile"]["name"],
                "describe": best["describe"],
                "slider_mass": best["profile"]["slider_mass"],
                "predicted": best["values"][key],
                "distance_db": best["errors_db"][key],
                "score_db": best_score,
                "near": len(near),
                "near_range_db": [min(spread), max(spread)] if spread else None,
            }
        )
    return rows


def _run(prof: Profile, experiment: str, ff: str, **kw) -> dict:
    case = {
        "experiment": experiment,
        "ff": ff,
        "duration": paper.QUICK_DURATIONS[experiment],
        "profile": prof.as_dict(),
        **kw,
    }
    return paper.run_case(case)


def calibrate(
    prof: Profile, target: float = PAPER_FIG4_PD_TRANSFER, max_runs: int = 5
) -> tuple[float | None, float | None, list[tuple[float, float]]]:
    """Slider mass [kg] for Fig. 4 PD = ``target`` by simulation, from the model's guess.

    Returns:
        ``(mass, transfer, [(mass, transfer), …])`` or ``(None, None, scan)``.
    """
    m0 = model_slider_mass(prof, target)
    scan: list[tuple[float, float]] = []
    if m0 is None:
        return None, None, scan
    masses = [m0]
    for _ in range(max_runs):
        m = masses[-1]
        t = _run(prof.with_mass(m), "fig4", "none")["transfer"]
        scan.append((m, t))
        if t is None:
            return None, None, scan
        if abs(db(t, target)) <= CALIBRATION_TOL_DB:
            return m, t, scan
        if len(scan) == 1:  # the model's slope, corrected by its error at m0
            corrected = target * _model(prof.with_mass(m), 12.0, "none") / t
            nxt = model_slider_mass(prof, corrected)
        else:  # secant on log mass vs log transfer
            (ma, ta), (mb, tb) = scan[-2], scan[-1]
            slope = (math.log(tb) - math.log(ta)) / (math.log(mb) - math.log(ma))
            nxt = math.exp(math.log(mb) + (math.log(target) - math.log(tb)) / slope)
        if nxt is None or not (0.01 < nxt < 5.0):
            break
        masses.append(nxt)
    best = min(scan, key=lambda mt: abs(math.log(mt[1] / target)))
    return best[0], best[1], scan


def _fig8(prof: Profile) -> float | None:
    """[s] sensor delay at which the PD+FF error amplitude reaches 0.3 mm."""
    from scipy.optimize import brentq

    amp = paper.STIMULI["fig8"][1]
    step = paper.COMMON["plant_step"]

    def model(d):
        return _model(prof, 1.0, "closed_form", d) * amp - 0.3e-3

    try:
        guess = brentq(model, 0.0, 0.02)
    except ValueError:
        return None
    lo = max(0.0, math.floor(guess / step) * step)
    delays = [lo, lo + step]
    errs = [_run(prof, "fig8", "closed_form", delay=d)["amplitude"] for d in delays]
    if None in errs or errs[1] == errs[0]:
        return None
    # linear through the two (the floor A ω τ is linear in the delay)
    return float(delays[0] + (0.3e-3 - errs[0]) / (errs[1] - errs[0]) * (delays[1] - delays[0]))


def fit_structure(prof_dict: dict) -> dict:
    """Calibrate and score one structure (a pure function: one executor job)."""
    t0 = time.perf_counter()
    prof = paper.profile(prof_dict)
    mass, fig4_pd, scan = calibrate(prof)
    out = {"profile": prof.as_dict(), "describe": prof.describe(), "calibration_scan": scan}
    out["realisable"] = prof.realisable
    if mass is None:
        out.update(status="no slider mass reaches Fig. 4 PD = 0.3", values={}, errors_db={})
        out["score_db"] = None
        return out
    prof = prof.with_mass(mass)
    values = {"fig4_pd": fig4_pd}
    values["fig4_ff"] = _run(prof, "fig4", "closed_form")["transfer"]
    values["fig5_pd"] = _run(prof, "fig5", "none")["transfer"]
    values["fig5_ff"] = _run(prof, "fig5", "closed_form")["transfer"]
    values["fig8_delay"] = _fig8(prof)
    for mode, ff in (("pd", "none"), ("ff", "closed_form")):
        runs = [_run(prof, "fig9", ff, seed=s) for s in range(FIT_SEEDS)]
        values[f"fig9_{mode}_mean"] = float(np.mean([r["mean_m"] for r in runs]))
        values[f"fig9_{mode}_std"] = float(np.mean([r["std_m"] for r in runs]))
    errors = {key: db(values[key], ref) for key, _, ref in NUMBERS}
    errors["fig4_pd"] = db(fig4_pd, PAPER_FIG4_PD_TRANSFER)
    scored = [errors[key] for key, _, _ in NUMBERS]
    out["profile"] = prof.as_dict()
    out["status"] = "ok" if None not in scored else "a number is missing"
    out["values"], out["errors_db"] = values, errors
    finite = [e for e in scored if e is not None]
    out["score_db"] = fit_score(errors)
    out["worst_db"] = float(max(abs(e) for e in finite)) if finite else None
    out["wall_s"] = time.perf_counter() - t0
    return out


def fit(
    executor: str | DaskClient = "process",
    structures: list[Profile] | None = None,
    log: Callable[[str], object] = print,
) -> dict:
    """Run the grid; structures ranked by score (best first)."""
    from itd_pin.experiments.executor import map_jobs
    from itd_pin.experiments.timing import RATES
    from itd_pin.summary import versions

    structures = structures or grid()
    t0 = time.perf_counter()
    screen = [model_scores(p) for p in structures]
    screen.sort(key=lambda r: (r["score_db"] is None, r["score_db"] or 0.0))
    chosen = screened(screen)
    chosen_r = [r for r in screened(screen, only_realisable=True) if r not in chosen]
    names = {r["profile"]["name"] for r in chosen + chosen_r}
    extra = []  # the leave-one-out screens' best that the two full screens did not pick
    for key, _, _ in NUMBERS:
        for only in (False, True):
            for r in screened(screen, key, only):
                if r["profile"]["name"] not in names:
                    names.add(r["profile"]["name"])
                    extra.append(r)
    log(
        f"screened {len(screen)} structures with the model; simulating the best {len(chosen)},"
        f" {len(chosen_r)} more realisable and {len(extra)} more for the leave-one-out…"
    )
    jobs = chosen + chosen_r + extra
    runs = dict(
        zip(
            [r["profile"]["name"] for r in jobs],
            map_jobs(fit_structure, [r["profile"] for r in jobs], executor),
            strict=True,
        )
    )
    wall = time.perf_counter() - t0

    def rank(rs: list[dict]) -> list[dict]:
        return sorted(rs, key=lambda r: (r["score_db"] is None, r["score_db"] or 0.0))

    rows = rank([runs[r["profile"]["name"]] for r in chosen])
    rows_r = rank([runs[r["profile"]["name"]] for r in screened(screen, only_realisable=True)])
    shown = {r["profile"]["name"] for r in rows + rows_r}
    also = rank([r for name, r in runs.items() if name not in shown])
    best_r = next((r for r in rows_r if r["score_db"] is not None), None)
    out = {
        "ranking": rows,
        "ranking_realisable": rows_r,
        "also_simulated": also,
        "screen": screen,
        "best": rows[0]["profile"],
        "best_realisable": None if best_r is None else best_r["profile"],
        "numbers": [{"key": k, "label": lab, "paper": ref} for k, lab, ref in NUMBERS],
        "grid": {
            "sensor_samples": list(SENSOR_SAMPLES),
            "computation_samples": list(COMPUTATION_SAMPLES),
            "rates": list(RATES),
            "reference_samples": list(REFERENCE_SAMPLES),
            "feedforward_samples": list(FEEDFORWARD_SAMPLES),
            "hold": ["zoh", "compensated"],
            "gravity_path": ["feedforward", "reference"],
            "structures": len(screen),
            "realisable": sum(realisable(r) for r in screen),
            "fit_seeds": FIT_SEEDS,
            "simulated": SIMULATED,
            "loo_near_db": LOO_NEAR_DB,
            "durations_s": paper.QUICK_DURATIONS,
        },
        "wall_time_s": wall,
        "versions": versions(),
    }
    out["leave_one_out"] = leave_one_out(out)
    out["leave_one_out_realisable"] = leave_one_out(out, only_realisable=True)
    return out


__all__ = [
    "CALIBRATION_KEY",
    "FITTED_PROFILES",
    "INPUTS",
    "NUMBERS",
    "RESULT_PATHS",
    "ROLES",
    "calibrate",
    "fit",
    "fit_score",
    "fit_structure",
    "grid",
    "leave_one_out",
    "model_scores",
    "realisable",
    "result_roles",
    "screen_score",
    "screened",
]
