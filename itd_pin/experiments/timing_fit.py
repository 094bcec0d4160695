"""``itd-pin reproduce --fit-timing``: which loop timing did the paper simulate?

The grid (:func:`grid`): the sensor itself undelayed and, in whole 1 ms samples,
the reference path delayed by 0 or 1 sample, the feed-forward path by 0–3,
the hold plain or compensated, gravity from the feed-forward's path or the
reference's (where the two paths differ; on one path the switch changes
nothing and that structure is run once). 28 structures.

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
dB to the eight published numbers other than the calibration target.

**Leave-one-out** (:func:`leave_one_out`): for each of the eight scored numbers, the
procedure is run again without it: the screen ranks the grid on the model's other
numbers, its :data:`SIMULATED` best are scored on the other seven simulated numbers,
and the chosen structure's value of the left-out number is its prediction. The
simulations are the same whichever number is left out (a structure's values do not
depend on the score), so :func:`fit` simulates once the union of the nine screens' best
(the full fit's and one per left-out number) and leaving a number out only re-ranks.
"""

from __future__ import annotations

import itertools
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.experiments import paper
from itd_pin.experiments.calibration import PAPER_FIG4_PD_TRANSFER
from itd_pin.experiments.paper import Profile

if TYPE_CHECKING:
    from collections.abc import Callable

    from itd_pin.experiments.executor import DaskClient

TS = paper.COMMON["sample_time"]
REFERENCE_SAMPLES = (0, 1)
FEEDFORWARD_SAMPLES = (0, 1, 2, 3)
FIT_SEEDS = 2
SIMULATED = 8
"""Structures simulated after the screen (the model's best)."""
MODELLED = ("fig4_ff", "fig5_pd", "fig5_ff", "fig8_delay")
MODEL_MISS_DB = 60.0
"""[dB] the screen's score for a number the model predicts as exactly 0 (no lag anywhere)."""
"""The numbers the analytic model predicts (Fig. 9 is noise-driven: simulation only)."""
CALIBRATION_TOL_DB = 0.2
LOO_NEAR_DB = 0.5
"""[dB] structures whose leave-one-out score is this close to the chosen one's are reported
beside it (how much the left-out number was decided by the others)."""

NUMBERS = (
    ("fig4_ff", "Fig. 4 PD+FF transfer", 0.06),
    ("fig5_pd", "Fig. 5 PD transfer", 6e-3),
    ("fig5_ff", "Fig. 5 PD+FF transfer", 6.5e-5),
    ("fig8_delay", "Fig. 8 delay for 0.3 mm", 3e-3),
    ("fig9_pd_mean", "Fig. 9 PD mean error", 0.35e-3),
    ("fig9_pd_std", "Fig. 9 PD std", 0.051e-3),
    ("fig9_ff_mean", "Fig. 9 PD+FF mean error", 0.10e-3),
    ("fig9_ff_std", "Fig. 9 PD+FF std", 0.052e-3),
)
"""The published numbers the fit scores (key, label, paper's value)."""

CALIBRATION_KEY = "fig4_pd"
"""The number the slider mass is calibrated to under every structure (:func:`calibrate`)."""

RESULT_PATHS = {
    "fig4_pd": "fig4.pd.transfer",
    "fig4_ff": "fig4.ff.transfer",
    "fig5_pd": "fig5.pd.transfer",
    "fig5_ff": "fig5.ff.transfer",
    "fig8_delay": "fig8.max_delay_for_0p3mm_s",
    "fig9_pd_mean": "fig9.pd.mean_m",
    "fig9_pd_std": "fig9.pd.std_m",
    "fig9_ff_mean": "fig9.ff.mean_m",
    "fig9_ff_std": "fig9.ff.std_m",
}
"""Where each of the fit's numbers sits in ``itd-pin reproduce``'s ``experiments`` (dotted)."""

FITTED_PROFILES = ("paper",)
"""The profiles whose loop timing is the fit's choice (``paper.PAPER_PROFILE``); any other
profile's timing is fixed beforehand and only its slider mass is calibrated."""

ROLES = ("calibration", "fit target", "prediction", "input")
"""What a number of ``itd-pin reproduce``'s results is: ``calibration`` (a parameter, the
slider mass, was set to make it equal the paper's), ``fit target`` (the loop timing was
chosen to bring it close to the paper's), ``prediction`` (nothing was tuned against it)
or ``input`` (a setting the run was given: a swept Ω, delay or pivot height, a seed count,
a run's status)."""

INPUTS = (
    "fig6.pivot_height_m",
    "fig6.pivot.height_m",
    "fig6.pivot.model_height_m",
    "fig7.omega",
    "fig7.status",
    "fig8.delay_s",
    "fig9.pd.seeds",
    "fig9.ff.seeds",
)
"""The leaves of the results that are settings, not results (role ``input``)."""


def _leaves(tree: dict, prefix: str = "") -> list[str]:
    """Dotted paths of every leaf (a number, a list of numbers, a string) of a nested dict."""
    out = []
    for key, value in tree.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out += _leaves(value, path + ".")
        else:
            out.append(path)
    return out


def result_roles(profile_name: str, experiments: dict) -> dict[str, str]:
    """The role (:data:`ROLES`) of every number of an ``itd-pin reproduce`` result.

    The calibration target is :data:`CALIBRATION_KEY`'s number. Under a fitted profile
    (:data:`FITTED_PROFILES`) the numbers of :data:`NUMBERS` are fit targets, and so are
    the same quantities read otherwise: Fig. 9's mean error and std at the tool centre
    averaged over the noise seeds, Fig. 8's PD+FF sweep that the delay is read from.
    Everything else (Figs. 6 and 7, Fig. 8's PD sweep and its RMS and peak readings,
    Fig. 9 at the drill tip, signed, or with the other gyro σ) is a prediction.

    Args:
        profile_name: the results' profile (``"paper"``, ``"device"``, …).
        experiments: the results' ``experiments`` (its leaves are the keys returned).

    Returns:
        ``{dotted path under experiments: role}`` for every leaf.
    """
    targets: set[str] = set()
    if profile_name in FITTED_PROFILES:
        targets = {RESULT_PATHS[k] for k, _, _ in NUMBERS} | {"fig8.ff"}
        for mode in ("pd", "ff"):
            for q in ("mean_m", "std_m"):
                targets.add(f"fig9.{mode}.over_seeds.centre_unsigned_{q}.mean")

    def role(path: str) -> str:
        if path == RESULT_PATHS[CALIBRATION_KEY]:
            return "calibration"
        if path in INPUTS:
            return "input"
        return "fit target" if path in targets else "prediction"

    return {path: role(path) for path in _leaves(experiments)}


def db(value: float | None, reference: float) -> float | None:
    """Distance in dB (20 log10 of the ratio); ``None`` if there is no value."""
    if value is None or not value > 0:
        return None
    return 20.0 * math.log10(value / reference)


def grid() -> list[Profile]:
    """The documented grid of timing structures (module doc)."""
    out = []
    for nr, nf, hold, gravity in itertools.product(
        REFERENCE_SAMPLES, FEEDFORWARD_SAMPLES, ("zoh", "compensated"), ("feedforward", "reference")
    ):
        if nf == nr and gravity == "reference":
            continue  # one path: the gravity switch changes nothing
        name = f"r{nr}-f{nf}-{hold}-g{gravity[0]}"
        out.append(Profile(name, 0.0, nr * TS, nf * TS, gravity, hold, paper.DEVICE.slider_mass))
    return out


def _model(prof: Profile, frequency: float, feedforward: str, sensor_delay=None) -> float:
    from itd_pin.experiments import timing
    from itd_pin.robots.itd2.robot import Robot

    robot = Robot(prof.params())
    cfg = prof.controller(feedforward)
    lags = timing.path_lags(cfg, prof.sensor_delay if sensor_delay is None else sensor_delay)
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


def screened(screen: list[dict], left_out: str | None = None) -> list[dict]:
    """The :data:`SIMULATED` best of the screen, ranked without ``left_out``."""
    keys = tuple(k for k in MODELLED if k != left_out)
    scored = [(screen_score(r, keys), r) for r in screen]
    scored = [(sc, r) for sc, r in scored if sc is not None]
    scored.sort(key=lambda sr: sr[0])  # stable: ties keep the screen's order
    return [r for _, r in scored[:SIMULATED]]


def leave_one_out(res: dict) -> list[dict]:
    """One row per scored number: the fit run without it (module doc), and what the chosen
    structure predicts for it.

    Args:
        res: a :func:`fit` result (its ``screen``, ``ranking`` and ``also_simulated``).

    Returns:
        Rows ``{"left_out", "label", "paper", "structure", "describe", "slider_mass",
        "predicted", "distance_db", "score_db" (RMS over the other seven), "near" (how many
        simulated candidates score within :data:`LOO_NEAR_DB` of it), "near_range_db"
        ([min, max] of their distances on the left-out number)}``.
    """
    simulated = {r["profile"]["name"]: r for r in res["ranking"] + res.get("also_simulated", [])}
    rows = []
    for key, label, ref in NUMBERS:
        others = tuple(k for k, _, _ in NUMBERS if k != key)
        cands = [simulated[r["profile"]["name"]] for r in screened(res["screen"], key)]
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
    from itd_pin.summary import versions

    structures = structures or grid()
    t0 = time.perf_counter()
    screen = [model_scores(p) for p in structures]
    screen.sort(key=lambda r: (r["score_db"] is None, r["score_db"] or 0.0))
    chosen = [r for r in screen if r["score_db"] is not None][:SIMULATED]
    names = {r["profile"]["name"] for r in chosen}
    extra = []  # the leave-one-out screens' best that the full screen did not pick
    for key, _, _ in NUMBERS:
        for r in screened(screen, key):
            if r["profile"]["name"] not in names:
                names.add(r["profile"]["name"])
                extra.append(r)
    log(
        f"screened {len(screen)} structures with the model; simulating the best {len(chosen)}"
        f" and {len(extra)} more for the leave-one-out…"
    )
    runs = map_jobs(fit_structure, [r["profile"] for r in chosen + extra], executor)
    wall = time.perf_counter() - t0

    def rank(rs: list[dict]) -> list[dict]:
        return sorted(rs, key=lambda r: (r["score_db"] is None, r["score_db"] or 0.0))

    rows, also = rank(runs[: len(chosen)]), rank(runs[len(chosen) :])
    out = {
        "ranking": rows,
        "also_simulated": also,
        "screen": screen,
        "best": rows[0]["profile"],
        "numbers": [{"key": k, "label": lab, "paper": ref} for k, lab, ref in NUMBERS],
        "grid": {
            "reference_samples": list(REFERENCE_SAMPLES),
            "feedforward_samples": list(FEEDFORWARD_SAMPLES),
            "hold": ["zoh", "compensated"],
            "gravity_path": ["feedforward", "reference"],
            "sensor_delay_s": 0.0,
            "fit_seeds": FIT_SEEDS,
            "simulated": SIMULATED,
            "loo_near_db": LOO_NEAR_DB,
            "durations_s": paper.QUICK_DURATIONS,
        },
        "wall_time_s": wall,
        "versions": versions(),
    }
    out["leave_one_out"] = leave_one_out(out)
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
    "result_roles",
    "screen_score",
    "screened",
]
