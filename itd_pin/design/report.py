"""A design search's report: the top designs re-simulated in the time domain on the realistic
plant, the Pareto front's figure, ``designs.json``, one URDF per Pareto design, ``report.md``.

**Re-simulation.** Each design's robot runs :func:`~itd_pin.simulation.loop.simulate` under the
target's design load (:meth:`Target.load <itd_pin.design.target.Target.load>`), the tool held
at the chain's workspace home, with what the criteria leave out: actuator friction
(:class:`~itd_pin.simulation.friction.Friction`'s defaults, 2 N s/m + 0.2 N), noisy sensing
(the target's :class:`~itd_pin.design.sensing.Sensing` through the estimator, or, with ideal
sensing asked, the paper's noisy base sensor ``BaseSensor.paper`` at the target's delay), the
plant integrating the chain's own distributed-mass links. Measured on the settled record:

* ``attenuation_db``: the criteria's definition (:mod:`itd_pin.design._response`) read from the
  time series: at each tremor tone inside the band, the least-squares amplitude of the tip's
  deviation per handle axis (the tip ``tip_in_tool`` from the tool frame) and of the hand's
  motion; ``-10 log10`` of the tip's summed power over the hand's, the tones weighted as the
  load weights them (its amplitudes);
* ``peak_force_N``: the largest actuator force applied (``SimulationResult.limits()``).

The predictions assume none of friction, noise or the PD's share, so the report shows both
numbers side by side and how far they are apart; it does not adjust either.

Outputs are checked before the work (:func:`~itd_pin._io.check_output_path`) and written with
the atomic writers, so inside an :class:`~itd_pin._io.OutputSet` (the CLI's) they appear together
or not at all.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    import matplotlib.figure

    from itd_pin.design.criteria import Evaluation
    from itd_pin.design.families import Family
    from itd_pin.design.search import SearchResult
    from itd_pin.design.target import Target
    from itd_pin.experiments.executor import DaskClient

RESIMULATED = 3
"""How many Pareto designs :func:`write_report` re-simulates by default (the highest
attenuation first), beside the baseline."""
ATTENUATION_TOLERANCE_DB = 1.0
"""[dB] the issue's bound on predicted against re-simulated attenuation."""
FORCE_TOLERANCE = 0.05
"""The issue's relative bound on predicted against re-simulated peak force."""
SETTLE_S = 1.0
"""[s] the re-simulation's transient, dropped before the measurement (the loop's slowest
closed-loop time constant at Ω = 60 1/s is about 1/Ω = 17 ms)."""
MAX_CONDITION = 1e3
"""The largest condition number of the tones' least-squares basis accepted: a settled record
shorter than the tones' spacing resolves (1/Δf) makes the fit ill-conditioned and its
amplitudes meaningless."""


def _attenuation_from_run(result, load, band_hz, tip_world: np.ndarray) -> float:
    """The criteria's attenuation read from a run: the tip's amplitudes by a least-squares fit
    of every tone of the load (tremor and drift) on the settled record, the hand's from the
    load itself.

    Raises:
        InvalidInputError: the settled record does not resolve the load's tones (the basis's
            condition number above :data:`MAX_CONDITION`: a record shorter than 1/Δf, the
            load's :data:`~itd_pin.design.load.PERIOD_S` for its 0.25 Hz drift spacing).
    """
    from itd_pin.design.load import tremor_frequencies

    mask = result.steady()
    t = result.time[mask]
    err = result.tool_error[mask]
    tip = err[:, :3] + np.cross(err[:, 3:], tip_world[None, :])  # δp − [r]× δθ
    band = tremor_frequencies(band_hz)
    if band.size == 0:
        raise InvalidInputError("band_hz", f"no tremor tone inside {band_hz} Hz")
    tones = np.unique(load.motion.frequencies[:, :3])
    w = 2.0 * np.pi * tones
    basis = np.column_stack([np.sin(np.outer(t, w)), np.cos(np.outer(t, w)), np.ones_like(t)])
    cond = np.linalg.cond(basis)
    if not cond <= MAX_CONDITION:
        raise InvalidInputError(
            "duration_s",
            f"the settled record ({t[-1] - t[0]:.3g} s) does not resolve the load's tones "
            f"(spacing {np.diff(tones).min():g} Hz; the fit's condition number {cond:.3g}): "
            "run at least the settling time plus one period of the load",
        )
    coef = np.linalg.lstsq(basis, tip, rcond=None)[0]
    k = tones.size
    power_tip = coef[:k] ** 2 + coef[k : 2 * k] ** 2  # (tones, 3)
    in_band = np.isin(np.round(tones, 9), np.round(band, 9))
    amp = load.motion.amplitudes[:, :3]
    in_load = np.isin(np.round(load.motion.frequencies[:, :3], 9), np.round(band, 9))
    power_hand = float(np.sum((amp * in_load) ** 2))
    return -10.0 * math.log10(float(power_tip[in_band].sum()) / power_hand)


def resimulate(
    family: Family,
    x: np.ndarray,
    target: Target,
    duration_s: float | None = None,
    seed: int = 0,
) -> dict:
    """Design ``x`` in the time domain on the realistic plant (module docstring).

    Args:
        family: the design's family.
        x: (n,) the design.
        target: the target (its load, controller, delay and sensing).
        duration_s: [s] the run (default: :data:`SETTLE_S` plus one period of the load,
            :data:`~itd_pin.design.load.PERIOD_S`, the shortest record that resolves its
            tones); the first :data:`SETTLE_S` settle.
        seed: the run's seed (sensor noise).

    Returns:
        ``{"attenuation_db", "peak_force_N", "rms_m", "status"}`` (NaN where the run failed,
        ``status`` then says why).
    """
    from itd_pin import motion
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.design.load import PERIOD_S
    from itd_pin.exceptions import ItdError
    from itd_pin.simulation.friction import Friction
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    member = family.member(x)
    chain = member.chain
    load = target.load()
    home = chain.workspace.home
    if target.sensing is not None:
        sensing = target.sensing.base_sensing()
    else:
        sensing = BaseSensor.paper(target.delay_s)
    duration = SETTLE_S + PERIOD_S if duration_s is None else float(duration_s)
    nan = float("nan")
    try:
        res = simulate(
            member.loop_robot, load.motion, motion.StaticPose(home), target.controller(),
            Sensors(sensing), PlantConfig(friction=Friction()), duration, seed=seed,
            settle=SETTLE_S, progress=False,
        )  # fmt: skip
    except ItdError as exc:
        return {"attenuation_db": nan, "peak_force_N": nan, "rms_m": nan,
                "status": f"{type(exc).__name__}: {exc}"}  # fmt: skip
    tip_world = home[:3, :3] @ member.tip_in_tool
    return {
        "attenuation_db": _attenuation_from_run(res, load, target.band_hz, tip_world),
        "peak_force_N": float(res.limits()["max_force"]),
        "rms_m": res.rms_m(),
        "status": res.status,
    }


def _resimulate_job(job: tuple) -> dict:
    """One re-simulation (a picklable top-level function of one argument)."""
    return resimulate(*job)


def _criteria(e: Evaluation) -> dict:
    return {k: (bool(v) if isinstance(v, (bool, np.bool_)) else float(v))
            for k, v in e.criteria.items()}  # fmt: skip


def better_than(e: Evaluation, baseline: Evaluation) -> list[str]:
    """The objectives' criteria on which ``e`` is strictly better than ``baseline``
    (:data:`~itd_pin.design.criteria.OBJECTIVES`' senses)."""
    from itd_pin.design.criteria import OBJECTIVES

    return [k for (k, _), a, b in zip(OBJECTIVES, e.objectives(), baseline.objectives(),
                                      strict=True) if a < b]  # fmt: skip


def designs_document(
    result: SearchResult, resimulated: dict[int, dict], urdf: dict[int, str]
) -> dict:
    """The ``designs.json`` document (the issue's schema; criteria names may grow)."""
    fam = result.family
    names = [p.name for p in fam.parameters]
    pareto = set(int(i) for i in result.pareto)
    designs = []
    for i in sorted(pareto):
        e = result.evaluations[i]
        designs.append({
            "index": i,
            "parameters": dict(zip(names, map(float, e.x), strict=True)),
            "urdf": urdf.get(i),
            "actuated": list(fam.actuated(e.x)),
            "criteria": _criteria(e),
            "constraints": {k: float(v) for k, v in e.constraints.items()},
            "constraints_met": bool(e.constraints_met),
            "pareto": True,
            "better_than_baseline": better_than(e, result.baseline),
            "resimulated": resimulated.get(i),
        })  # fmt: skip
    return {
        "family": fam.name,
        "seed": result.seed,
        "budget": result.budget,
        "target": _target_dict(result.target),
        "baseline": {
            "parameters": dict(zip(names, map(float, result.baseline.x), strict=True)),
            "criteria": _criteria(result.baseline),
            "constraints_met": bool(result.baseline.constraints_met),
            "resimulated": resimulated.get(-1),
        },
        "search": {**result.settings, "generations": result.generations},
        "designs": designs,
    }


def _target_dict(target: Target) -> dict:
    import dataclasses

    out = {}
    for f in dataclasses.fields(target):
        v = getattr(target, f.name)
        out[f.name] = v.settings() if hasattr(v, "settings") else (
            list(v) if isinstance(v, tuple) else v)  # fmt: skip
    return out


def pareto_figure(result: SearchResult, x_key: str = "moving_mass_kg",
                  y_key: str = "attenuation_db") -> matplotlib.figure.Figure:  # fmt: skip
    """The figure: every feasible design evaluated (grey), the Pareto front (colour), the
    family's default (the shipped robot; the ITD II for ``itd-hexapod``) marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    ev = result.evaluations
    ok = [e for e in ev if e.constraints_met]
    if ok:
        ax.scatter([e.criteria[x_key] for e in ok], [e.criteria[y_key] for e in ok], s=8,
                   c="0.75", label="feasible designs")  # fmt: skip
    front = [ev[i] for i in result.pareto]
    kind = "Pareto front" if result.any_feasible else "least violated"
    ax.scatter([e.criteria[x_key] for e in front], [e.criteria[y_key] for e in front], s=24,
               c="tab:blue", label=kind)  # fmt: skip
    b = result.baseline
    label = (
        "default ITD II" if result.family.name == "itd-hexapod" else f"default {result.family.name}"
    )
    ax.scatter([b.criteria[x_key]], [b.criteria[y_key]], marker="*", s=160, c="tab:red",
               label=label, zorder=5)  # fmt: skip
    ax.set_xlabel(x_key)
    ax.set_ylabel(y_key)
    ax.set_title(f"{result.family.name}: {len(ev)} designs, seed {result.seed}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def check_outputs(out_dir: str | Path, json_path: str | Path | None = None) -> None:
    """Check the report's paths before any work (:func:`~itd_pin._io.check_output_path`).

    Raises:
        OutputPathError: a path that cannot be written.
    """
    from itd_pin._io import check_output_path

    check_output_path(out_dir, "out_dir", "dir")
    if json_path is not None:
        check_output_path(json_path, "json_path", "json", allow_stdout=True)


def write_report(
    result: SearchResult,
    out_dir: str | Path,
    json_path: str | Path | None = None,
    n_resimulate: int = RESIMULATED,
    executor: str | DaskClient = "serial",
    duration_s: float | None = None,
) -> dict:
    """Re-simulate the top designs and the baseline, then write ``pareto.png``,
    ``designs.json``, ``urdf/design_<i>.urdf`` per Pareto design and ``report.md`` to
    ``out_dir`` (and the document to ``json_path``).

    Args:
        result: the search's result.
        out_dir: the output folder (created).
        json_path: also write ``designs.json`` there (``"-"``: standard output).
        n_resimulate: Pareto designs re-simulated (the highest attenuation first; >= 0).
        executor: where the re-simulations run (:func:`~itd_pin.experiments.executor.map_jobs`).
        duration_s: [s] each re-simulation (default: the target's load record).

    Returns:
        The ``designs.json`` document.
    """
    from itd_pin._io import write_json_atomic, write_text_atomic
    from itd_pin.experiments.executor import map_jobs
    from itd_pin.plots import save_figure_atomic

    check_outputs(out_dir, json_path)
    if isinstance(n_resimulate, bool) or not isinstance(n_resimulate, int) or n_resimulate < 0:
        raise InvalidInputError("n_resimulate", f"expected an integer >= 0, got {n_resimulate!r}")
    out = Path(out_dir)
    ev = result.evaluations
    ranked = sorted((int(i) for i in result.pareto if ev[i].constraints_met),
                    key=lambda i: -ev[i].criteria["attenuation_db"])  # fmt: skip
    chosen = ranked[:n_resimulate]
    fam, target = result.family, result.target
    jobs = [(fam, result.baseline.x, target, duration_s)] + [
        (fam, ev[i].x, target, duration_s) for i in chosen
    ]
    runs = map_jobs(_resimulate_job, jobs, executor)
    resimulated = {-1: runs[0], **dict(zip(chosen, runs[1:], strict=True))}
    urdf = {}
    for i in result.pareto:
        rel = f"urdf/design_{int(i)}.urdf"
        write_text_atomic(out / rel, fam.urdf(ev[int(i)].x))
        urdf[int(i)] = rel
    doc = designs_document(result, resimulated, urdf)
    import matplotlib.pyplot as plt

    fig = pareto_figure(result)
    save_figure_atomic(fig, out / "pareto.png")
    plt.close(fig)
    write_json_atomic(out / "designs.json", doc)
    if json_path is not None:
        write_json_atomic(json_path, doc)
    write_text_atomic(out / "report.md", report_text(doc))
    return doc


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and not math.isfinite(v):
        return "n/a"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _comparison(pred: dict, sim: dict | None) -> tuple[str, str]:
    """``(attenuation cell, force cell)``: predicted / re-simulated and their gap."""
    if not sim:
        return _fmt(pred["attenuation_db"]), _fmt(pred["peak_force_N"])
    a, f = sim["attenuation_db"], sim["peak_force_N"]
    da = a - pred["attenuation_db"]
    df = f / pred["peak_force_N"] - 1.0 if pred["peak_force_N"] else float("nan")
    ok_a = "within" if abs(da) <= ATTENUATION_TOLERANCE_DB else "outside"
    ok_f = "within" if abs(df) <= FORCE_TOLERANCE else "outside"
    return (f"{pred['attenuation_db']:.1f} / {a:.1f} ({da:+.1f} dB, {ok_a} 1 dB)",
            f"{pred['peak_force_N']:.3g} / {f:.3g} ({df:+.0%}, {ok_f} 5 %)")  # fmt: skip


def report_text(doc: dict) -> str:
    """``report.md`` from the ``designs.json`` document."""
    base = doc["baseline"]
    lines = [
        f"# Design search: {doc['family']}",
        "",
        f"NSGA-II (pymoo), seed {doc['seed']}, budget {doc['budget']} evaluations "
        f"({doc['search'].get('evaluated')} evaluated in {doc['search'].get('generations')} "
        f"generations, population {doc['search'].get('population')}). Target: attenuation "
        f"≥ {doc['target']['attenuation_db']:g} dB over {doc['target']['band_hz'][0]:g}–"
        f"{doc['target']['band_hz'][1]:g} Hz; side load {doc['target']['side_load_N']:g} N; "
        f"sensing {'ideal' if doc['target']['sensing'] is None else doc['target']['sensing']}.",
        "",
        "Predicted: the criteria (linearised loop, batched inverse dynamics over the design "
        "load). Re-simulated: `simulate()` on the realistic plant (actuator friction, noisy "
        "sensing, the chain's distributed-mass links) under the same load; the gap is shown as "
        "it is, against the issue's bounds (1 dB, 5 %).",
        "",
        "| design | attenuation [dB] predicted / re-simulated | peak force [N] predicted / "
        "re-simulated | moving mass [kg] | envelope [m] | broadband RMS [µm] | constraints met "
        "| better than the default on |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def row(name, d, better):
        c = d["criteria"]
        att, force = _comparison(c, d.get("resimulated"))
        rms = c["broadband_rms_m"] * 1e6 if math.isfinite(c["broadband_rms_m"]) else float("nan")
        lines.append(f"| {name} | {att} | {force} | {_fmt(c['moving_mass_kg'])} | "
                     f"{_fmt(c['envelope_m'])} | {_fmt(rms)} | {_fmt(d['constraints_met'])} | "
                     f"{', '.join(better) if better is not None else '—'} |")  # fmt: skip

    row("default", base, None)
    for d in doc["designs"]:
        row(f"#{d['index']}", d, d["better_than_baseline"])
    confirmed = [
        d for d in doc["designs"]
        if d["constraints_met"] and len(d["better_than_baseline"]) >= 2 and d["resimulated"]
        and math.isfinite(d["resimulated"]["attenuation_db"])
    ]  # fmt: skip
    lines += ["", "## Against the default", ""]
    if confirmed:
        for d in confirmed:
            s = d["resimulated"]
            lines.append(
                f"* design #{d['index']} meets every constraint and is better than the default on "
                f"{', '.join(d['better_than_baseline'])} (predicted); re-simulated attenuation "
                f"{s['attenuation_db']:.1f} dB against the default's "
                f"{_fmt(base['resimulated'] and base['resimulated']['attenuation_db'])} dB."
            )
    else:
        lines.append("* no re-simulated design meets every constraint and beats the default on "
                     "two criteria in this run.")  # fmt: skip
    lines += ["", "Parameters of the Pareto designs (`designs.json` has every criterion and "
              "constraint; `urdf/` one URDF each):", ""]  # fmt: skip
    if doc["designs"]:
        names = list(doc["designs"][0]["parameters"])
        lines.append("| design | " + " | ".join(names) + " |")
        lines.append("|---|" + "---|" * len(names))
        lines.append("| default | " + " | ".join(_fmt(base["parameters"][n]) for n in names) + " |")
        for d in doc["designs"]:
            lines.append(f"| #{d['index']} | " + " | ".join(_fmt(d["parameters"][n]) for n in names)
                         + " |")  # fmt: skip
    return "\n".join(lines) + "\n"


__all__ = [
    "ATTENUATION_TOLERANCE_DB",
    "FORCE_TOLERANCE",
    "MAX_CONDITION",
    "RESIMULATED",
    "SETTLE_S",
    "better_than",
    "check_outputs",
    "designs_document",
    "pareto_figure",
    "report_text",
    "resimulate",
    "write_report",
]
