"""A design search's report: the top designs re-simulated in the time domain on the realistic
plant, the Pareto front's figure, ``designs.json``, one URDF per Pareto design, ``report.md``.

**Re-simulation.** Each design's robot (the loop robot the criteria analyse: the ITD II's
closed-form ``Robot``, else the chain) runs :func:`~itd_pin.simulation.loop.simulate` under the
target's design load (:meth:`Target.load <itd_pin.design.target.Target.load>`), the tool held
at the chain's workspace home, on the realistic plant (:func:`realistic_plant`): actuator
friction (:class:`~itd_pin.simulation.friction.Friction`'s defaults, 2 N s/m + 0.2 N, on
sliders; :meth:`Friction.revolute <itd_pin.simulation.friction.Friction.revolute>`,
0.02 N m s/rad + 0.02 N m, on motors), noisy sensing (the target's
:class:`~itd_pin.design.sensing.Sensing` through the estimator, or, with ideal sensing asked,
the paper's noisy base sensor ``BaseSensor.paper`` at the target's delay), the plant
integrating the distributed-mass links at the step that resolves the friction
(:func:`~itd_pin.design._realistic.plant_step`: 1 ms on the ITD II, 0.11 ms on the
Gough–Stewart's light legs, 0.5 ms on the Delta). The run is :data:`SETTLE_S` plus one period
of the load (:data:`~itd_pin.design.load.PERIOD_S`, 4 s: its drift tones are 0.25 Hz apart,
so a shorter record cannot tell them apart, and the tones' fit is refused when its basis's
condition number exceeds :data:`MAX_CONDITION`). Measured on the settled record:

* ``attenuation_db``: the criteria's definition (:mod:`itd_pin.design._response`) read from the
  time series: at each tremor tone inside the band, the least-squares amplitude of the tip's
  deviation per handle axis (the tip ``tip_in_tool`` from the tool frame) and of the hand's
  motion; ``-10 log10`` of the tip's summed power over the hand's, the tones weighted as the
  load weights them (its amplitudes);
* ``peak_force_N``: the largest actuator force applied.

**Prediction of the same plant.** Beside each run, :mod:`itd_pin.design._realistic` predicts
that plant with the criteria's linearised loop plus what the criteria leave out, read the same
way on the same record: the friction (its steady state through the loop, solved by
Newton–Krylov) and the sensing's error (the same seeded draws the run makes, through the
loop's transfer from each measured signal). The report shows the criteria, that prediction
and the re-simulation side by side against the issue's bounds (1 dB, 5 %,
:func:`agreement`) and does not adjust any of them.

Outputs are checked before the work (:func:`~itd_pin._io.check_output_path`) and written with
the atomic writers, so inside an :class:`~itd_pin._io.OutputSet` (the CLI's) they appear together
or not at all.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.design._realistic import MAX_CONDITION, attenuation_of_tip
from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    import matplotlib.figure

    from itd_pin.design.criteria import Evaluation
    from itd_pin.design.families import Family
    from itd_pin.design.search import SearchResult
    from itd_pin.design.target import Target
    from itd_pin.experiments.executor import DaskClient
    from itd_pin.model.chain import ClosedChain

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


def _attenuation_from_run(result, load, band_hz, tip_world: np.ndarray) -> float:
    """The criteria's attenuation read from a run's settled record: the tip's amplitudes by a
    least-squares fit of every tone of the load (tremor and drift), the hand's from the load
    itself (:func:`~itd_pin.design._realistic.attenuation_of_tip`).

    Raises:
        InvalidInputError: the settled record does not resolve the load's tones (the basis's
            condition number above :data:`MAX_CONDITION`: a record shorter than 1/Δf, the
            load's :data:`~itd_pin.design.load.PERIOD_S` for its 0.25 Hz drift spacing).
    """
    mask = result.steady()
    err = result.tool_error[mask]
    tip = err[:, :3] + np.cross(err[:, 3:], tip_world[None, :])  # δp − [r]× δθ
    return attenuation_of_tip(result.time[mask], tip, load, band_hz)


def realistic_plant(target: Target, chain: ClosedChain | None = None) -> tuple:
    """``(sensing, friction)`` of the re-simulation's realistic plant for ``target``: its
    :class:`~itd_pin.design.sensing.Sensing` through the estimator, or, with ideal sensing
    asked, the paper's noisy base sensor at the target's delay (``BaseSensor.paper``: white
    noise 0.17 mm/s², 0.17 rad/s as printed); the actuators'
    :class:`~itd_pin.simulation.friction.Friction`: its defaults on prismatic actuators
    (2 N s/m + 0.2 N Coulomb over 1 mm/s), :meth:`Friction.revolute
    <itd_pin.simulation.friction.Friction.revolute>` on revolute ones (0.02 N m s/rad +
    0.02 N m over 0.01 rad/s: the slider's friction at a 0.1 m arm).

    Args:
        target: the target.
        chain: the design's ``ClosedChain`` (its actuators' joint kinds pick the friction;
            ``None``: prismatic).

    Raises:
        InvalidInputError: a chain with both prismatic and revolute actuators (one
            smoothing velocity cannot serve both units).
    """
    from itd_pin.control.sensors import BaseSensor
    from itd_pin.simulation.friction import Friction
    from itd_pin.simulation.plant_config import actuator_kinds

    kinds = set(actuator_kinds(chain)) if chain is not None else {"prismatic"}
    if len(kinds) > 1:
        raise InvalidInputError(
            "chain", f"actuators of kinds {sorted(kinds)}: one friction model cannot serve both"
        )
    friction = Friction.revolute() if kinds == {"revolute"} else Friction()
    if target.sensing is not None:
        return target.sensing.base_sensing(), friction
    return BaseSensor.paper(target.delay_s), friction


def resimulate(
    family: Family,
    x: np.ndarray,
    target: Target,
    duration_s: float | None = None,
    seed: int = 0,
) -> dict:
    """Design ``x`` in the time domain on the realistic plant, beside the prediction of the
    same plant (module docstring).

    Args:
        family: the design's family.
        x: (n,) the design.
        target: the target (its load, controller, delay and sensing).
        duration_s: [s] the run (default: :data:`SETTLE_S` plus one period of the load,
            :data:`~itd_pin.design.load.PERIOD_S`, the shortest record that resolves its
            tones); the first :data:`SETTLE_S` settle.
        seed: the run's seed (sensor noise; the prediction runs the same draws).

    Returns:
        The run's ``attenuation_db``, ``peak_force_N``, ``rms_m`` and ``status``, and under
        ``predicted`` the prediction's ``attenuation_db``, ``peak_force_N`` and ``status``,
        each read on the settled record (NaN where the run or the prediction failed, its
        ``status`` then says why).
    """
    from itd_pin import motion
    from itd_pin.control.sensors import Sensors
    from itd_pin.design import _realistic
    from itd_pin.design.load import PERIOD_S
    from itd_pin.exceptions import ItdError
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    member = family.member(x)
    load = target.load()
    home = member.chain.workspace.home
    sensing, friction = realistic_plant(target, member.chain)
    step = _realistic.plant_step(member, target, friction)
    duration = SETTLE_S + PERIOD_S if duration_s is None else float(duration_s)
    nan = float("nan")
    try:
        pred = _realistic.predict(member, target, duration, SETTLE_S, sensing, friction, seed)
        predicted = {"attenuation_db": pred.attenuation_db, "peak_force_N": pred.peak_force_N,
                     "status": "ok"}  # fmt: skip
    except ItdError as exc:
        predicted = {"attenuation_db": nan, "peak_force_N": nan,
                     "status": f"{type(exc).__name__}: {exc}"}  # fmt: skip
    try:
        res = simulate(
            member.loop_robot, load.motion, motion.StaticPose(home), target.controller(),
            Sensors(sensing), PlantConfig(friction=friction, step=step), duration, seed=seed,
            settle=SETTLE_S, progress=False,
        )  # fmt: skip
    except ItdError as exc:
        return {"attenuation_db": nan, "peak_force_N": nan, "rms_m": nan,
                "status": f"{type(exc).__name__}: {exc}", "predicted": predicted}  # fmt: skip
    tip_world = home[:3, :3] @ member.tip_in_tool
    return {
        "attenuation_db": _attenuation_from_run(res, load, target.band_hz, tip_world),
        "peak_force_N": float(np.abs(res.force[res.steady()]).max()),
        "rms_m": res.rms_m(),
        "status": res.status,
        "predicted": predicted,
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


RESIMULATED_CRITERIA: tuple[tuple[str, float], ...] = (("attenuation_db", -1.0),
                                                       ("peak_force_N", 1.0))  # fmt: skip
"""``(criterion, sign)`` of the criteria the re-simulation measures (sign as
:data:`~itd_pin.design.criteria.OBJECTIVES`: ``sign * value`` is minimised)."""


def agreement(sim: dict | None) -> dict | None:
    """How a re-simulation (:func:`resimulate`'s dict) agrees with its prediction:
    ``{"attenuation_db": re-simulated − predicted [dB], "peak_force_N": re-simulated /
    predicted − 1, "within": both inside the issue's bounds}`` (``None`` without both)."""
    if not sim or not sim.get("predicted"):
        return None
    p = sim["predicted"]
    da = sim["attenuation_db"] - p["attenuation_db"]
    df = sim["peak_force_N"] / p["peak_force_N"] - 1.0 if p["peak_force_N"] else float("nan")
    within = bool(abs(da) <= ATTENUATION_TOLERANCE_DB and abs(df) <= FORCE_TOLERANCE)
    return {"attenuation_db": float(da), "peak_force_N": float(df), "within": within}


def confirmed_better(design: dict, baseline: dict) -> list[str]:
    """Of ``design``'s ``better_than_baseline`` (``designs.json`` entries), those that hold on
    the realistic plant: a criterion the re-simulation measures (:data:`RESIMULATED_CRITERIA`)
    only where the design's re-simulated value beats the default's and both re-simulations
    agree with their predictions (:func:`agreement`); the others (geometry, mass, the ideal
    loop's broadband error) as predicted. Empty when either was not re-simulated."""
    sim, base = design.get("resimulated"), baseline.get("resimulated")
    ok = [agreement(sim), agreement(base)]
    if not all(a and a["within"] for a in ok):
        return []
    signs = dict(RESIMULATED_CRITERIA)
    return [k for k in design["better_than_baseline"]
            if k not in signs or signs[k] * sim[k] < signs[k] * base[k]]  # fmt: skip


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
            "agreement": agreement(resimulated.get(i)),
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
            "agreement": agreement(resimulated.get(-1)),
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
        n_resimulate: Pareto designs re-simulated (the highest attenuation first; >= 0), and
            with them the baseline (none when 0: nothing is re-simulated).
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
    resimulated = {}
    if chosen:  # the baseline is re-simulated as the designs' reference only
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
    write_text_atomic(out / "report.md", report_text(doc, force_unit=fam.force_unit))
    return doc


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and not math.isfinite(v):
        return "n/a"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _comparison(crit: dict, sim: dict | None) -> tuple[str, str]:
    """``(attenuation cell, force cell)``: the criterion, and with a re-simulation the realistic
    plant's prediction / its re-simulation and their gap against the issue's bounds."""
    if not sim or not sim.get("predicted"):
        return _fmt(crit["attenuation_db"]), _fmt(crit["peak_force_N"])
    p, g = sim["predicted"], agreement(sim)
    ok_a = "within" if abs(g["attenuation_db"]) <= ATTENUATION_TOLERANCE_DB else "outside"
    ok_f = "within" if abs(g["peak_force_N"]) <= FORCE_TOLERANCE else "outside"
    return (f"{crit['attenuation_db']:.2f}; {p['attenuation_db']:.2f} / "
            f"{sim['attenuation_db']:.2f} ({g['attenuation_db']:+.2f} dB, {ok_a} 1 dB)",
            f"{crit['peak_force_N']:.3f}; {p['peak_force_N']:.3f} / {sim['peak_force_N']:.3f} "
            f"({g['peak_force_N']:+.1%}, {ok_f} 5 %)")  # fmt: skip


def report_text(doc: dict, *, force_unit: str | None = None) -> str:
    """``report.md`` from the ``designs.json`` document.

    Args:
        doc: the ``designs.json`` document.
        force_unit: the unit of the actuator forces (``"N"``, ``"N m"`` for revolute
            motors); ``None``: the registered family's (:attr:`Family.force_unit
            <itd_pin.design.space.Family.force_unit>`).
    """
    if force_unit is None:
        from itd_pin.design.families import family

        force_unit = family(doc["family"]).force_unit
    unit = force_unit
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
        "Each cell: the criterion (the search's: the linearised loop with the target's sensing, "
        "no friction; batched inverse dynamics over the design load); then, for the "
        "re-simulated designs, the realistic plant's prediction (the same loop with the "
        "actuators' friction and the sensing's error, `design._realistic`) / `simulate()` on "
        "that plant (friction, noisy sensing, distributed-mass links; one settling second and "
        "one 4 s period of the load), and their gap against the issue's bounds (1 dB, 5 %).",
        "",
        f"| design | attenuation [dB] criterion; predicted / re-simulated | peak force [{unit}] "
        "criterion; predicted / re-simulated | moving mass [kg] | envelope [m] | broadband RMS "
        "[µm] | constraints met | better than the default on |",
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
    lines += ["", "## Against the default", ""]
    bs = base.get("resimulated")
    found = False
    for d in doc["designs"]:
        if not d["resimulated"]:
            continue
        held = confirmed_better(d, base)
        s = d["resimulated"]
        verdict = ("meets every constraint" if d["constraints_met"]
                   else "misses a constraint")  # fmt: skip
        ok = d["constraints_met"] and len(held) >= 2
        found = found or ok
        lines.append(
            f"* design #{d['index']} {verdict}; better than the default on "
            f"{', '.join(d['better_than_baseline']) or 'nothing'} (criteria); re-simulated "
            f"{s['attenuation_db']:.2f} dB and {s['peak_force_N']:.3f} {unit} against the "
            f"default's {_fmt(bs and bs['attenuation_db'])} dB and "
            f"{_fmt(bs and bs['peak_force_N'])} {unit}: "
            f"better on {', '.join(held) or 'nothing'} on the realistic plant"
            f"{' (confirmed: two or more, every constraint met)' if ok else ''}."
        )
    if not found:
        lines.append("* no re-simulated design meets every constraint and beats the default on "
                     "two criteria on the realistic plant in this run.")  # fmt: skip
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
    "RESIMULATED_CRITERIA",
    "SETTLE_S",
    "agreement",
    "better_than",
    "check_outputs",
    "confirmed_better",
    "designs_document",
    "pareto_figure",
    "realistic_plant",
    "report_text",
    "resimulate",
    "write_report",
]
