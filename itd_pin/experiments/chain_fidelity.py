"""Model-fidelity benchmark for any closed chain: the Pinocchio rungs of the ladder.

The ITD II's benchmark (:mod:`itd_pin.experiments.fidelity`) climbs its closed
forms; a :class:`~itd_pin.model.chain.ClosedChain` has one model, Pinocchio's
closed-loop inverse dynamics, so its ladder (:data:`MODELS`) is

* ``none`` — PD only (gravity compensated);
* ``pinocchio_no_velocity_terms`` — the chain's closed-loop inverse dynamics
  with ``v = 0`` (gravity and inertia ``M(q) a``; no Coriolis, centripetal or
  root-twist terms);
* ``pinocchio`` — the full model.

Each runs against two plants (:data:`PLANTS`):

* **ideal** — the chain itself, ideal sensors without delay;
* **realistic** — the chain with its inertial parameters perturbed
  (:data:`PERTURBATION`, seeded: :meth:`ClosedChain.perturbed`), viscous and
  Coulomb friction on every actuator (:data:`FRICTION`, by joint kind) and,
  for a hand-held root, the paper's sensor noise and one sample (1 ms) of delay.

Scenarios (:func:`scenarios`): a hand-held root shakes (a sine along x at a low
and at a high frequency, tremor with drift) while the tool holds still in the
world; a fixed root has no hand, so the tool tracks a sine along its first
task axis at a low and a high frequency. Amplitudes are a fraction of the
chain's workspace (:data:`AMPLITUDE_SHARE`).

Per cell: the tool error (transfer factor in dB on the stimulus axis for the
shaking sines, RMS otherwise) and the feed-forward force error against the
force the plant needed: the plant chain's own closed-loop inverse dynamics
along the desired motion under the true root motion, plus its friction.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.control.controller import PinocchioControlModel
from itd_pin.control.feedforward import Pinocchio
from itd_pin.experiments.fidelity_tables import (
    PLANTS,
    find_cell,
    markdown_tables,
    stamp,
    tool_error_db,
    tool_error_heatmap,
    write_results,
)
from itd_pin.numerics.formulations import DOCUMENTS_FORMULATION

if TYPE_CHECKING:
    from collections.abc import Callable

    from itd_pin.experiments.executor import DaskClient
    from itd_pin.model.chain import ClosedChain
    from itd_pin.motion import Motion
    from itd_pin.simulation.friction import Friction
    from itd_pin.simulation.plant import Plant
    from itd_pin.state import BodyState

MODELS = ("none", "pinocchio_no_velocity_terms", "pinocchio")
"""The feed-forward ladder of a generic chain."""
HAND_HELD_SCENARIOS = ("shake_low", "shake_high", "tremor")
FIXED_SCENARIOS = ("track_low", "track_high")
FREQUENCIES = {"low": 1.0, "high": 12.0}
"""[Hz] of the sines (the ITD's Figs. 5 and 4)."""
AMPLITUDE_SHARE = 1.0 / 3.0
"""Sine amplitude (both frequencies) as a share of the workspace's half-range on the axis."""
DEFAULT_HALF_RANGE = 3e-3
"""[m] half-range used for a chain without a :class:`Workspace`."""

PERTURBATION = {"mass_rel": 0.05, "inertia_rel": 0.10, "com_abs": 0.5e-3, "seed": 7}
"""Inertial errors of the realistic plant: masses ±5 %, inertias ±10 %, centres of mass
±0.5 mm (uniform, seeded; the ITD's :data:`~itd_pin.experiments.fidelity.PERTURBATION`
without its geometry)."""
FRICTION = {
    "prismatic": {"viscous": 2.0, "coulomb": 0.2},
    "revolute": {"viscous": 2e-3, "coulomb": 2e-3},
    "smoothing_velocity": 1e-3,
}
"""Actuator friction of the realistic plant: a slider 2 N s/m + 0.2 N Coulomb (the ITD's),
a motor 2 mN m s/rad + 2 mN m Coulomb; tanh over 1 mm/s or 1 mrad/s."""

DURATIONS = {"shake_low": 3.0, "shake_high": 1.0, "tremor": 2.0, "track_low": 3.0,
             "track_high": 1.0}  # fmt: skip
QUICK_DURATIONS = {"shake_low": 1.2, "shake_high": 0.4, "tremor": 0.8, "track_low": 1.2,
                   "track_high": 0.4}  # fmt: skip
PLANT_STEP = 1e-3
"""[s] the ideal plant's step: one per controller sample (as the ITD's benchmark); the
realistic plant's is :func:`plant_step`."""
SAMPLE_TIME = 1e-3
"""[s] the controller's sample (``ControllerConfig``'s default)."""
SEED = 0


def load(spec: str | dict) -> ClosedChain:
    """The :class:`ClosedChain` of ``spec``: an example's name, or ``{"path": ..., "actuated":
    ..., "root": ..., "tool": ..., "task_axes": ...}`` (:meth:`ClosedChain.load`)."""
    from itd_pin.model.chain import ClosedChain

    if isinstance(spec, str):
        return ClosedChain.example(spec)
    kw = {k: spec[k] for k in ("tool", "task_axes") if spec.get(k)}
    return ClosedChain.load(spec["path"], spec.get("actuated"), spec.get("root", "fixed"), **kw)


def name_of(spec: str | dict) -> str:
    """The robot's name in results and folders: the example's, or the file's stem."""
    return spec if isinstance(spec, str) else Path(spec["path"]).stem


def scenarios(chain: ClosedChain) -> tuple[str, ...]:
    """The scenarios of ``chain``: shaking for a hand-held root, tracking for a fixed one."""
    return HAND_HELD_SCENARIOS if chain.root == "free" else FIXED_SCENARIOS


def _half_range(chain: ClosedChain, axis: int) -> float:
    ws = chain.workspace
    if ws is None:
        return DEFAULT_HALF_RANGE
    return float(np.asarray(ws.half_range)[axis]) or DEFAULT_HALF_RANGE


def motions(chain: ClosedChain, scenario: str) -> tuple[Motion | None, Motion]:
    """``(base, tool)`` motions of a scenario (``base`` ``None`` for a fixed root)."""
    from itd_pin import motion
    from itd_pin.exceptions import InvalidInputError

    if scenario not in scenarios(chain):
        raise InvalidInputError(
            "scenario", f"{chain.source} runs {scenarios(chain)}, got {scenario!r}"
        )
    home = chain.tool_pose(chain.q_reference)  # the tool at the reference assembly
    if chain.root == "free":
        if scenario == "tremor":
            base = motion.tremor(seed=SEED) + motion.drift(seed=SEED + 1)
        else:
            band = scenario.split("_")[1]
            amp = AMPLITUDE_SHARE * _half_range(chain, 0)
            base = motion.sine("x", amp, FREQUENCIES[band])
        return base, motion.StaticPose(getattr(base, "center", np.eye(4)) @ home)
    axis = chain.task_axes[0]
    band = scenario.split("_")[1]
    amp = AMPLITUDE_SHARE * _half_range(chain, axis)
    names = ("x", "y", "z", "rx", "ry", "rz")
    return None, motion.sine(names[axis], amp, FREQUENCIES[band], center=home)


def friction(chain: ClosedChain) -> Friction:
    """The realistic plant's :class:`Friction`, one coefficient per actuator by its kind."""
    from itd_pin.simulation.plant import Friction, actuator_kinds

    kinds = actuator_kinds(chain)
    return Friction(
        viscous=np.array([FRICTION[k]["viscous"] for k in kinds]),
        coulomb=np.array([FRICTION[k]["coulomb"] for k in kinds]),
        smoothing_velocity=FRICTION["smoothing_velocity"],
    )


def plant_step(truth: ClosedChain, friction_model: Friction) -> float:
    """[s] the realistic plant's step: the controller's sample over the fewest whole
    sub-steps RK4 is stable for against the friction's fastest rate on ``truth`` (the
    smoothed Coulomb friction is a stiff damper near rest:
    :func:`~itd_pin.simulation.stiffness.sample_substep`). Gough–Stewart 1/7 ms (its light
    legs: 17 400 1/s), five-bar 0.5 ms (3 290 1/s), Delta 1 ms (2 040 1/s)."""
    from itd_pin.simulation.stiffness import chain_friction_rate, sample_substep

    return sample_substep(SAMPLE_TIME, chain_friction_rate(truth, friction_model), "rk4")


def plant(chain: ClosedChain, plant_kind: str) -> Plant:
    """The ``ideal`` or ``realistic`` :class:`Plant` of ``chain``."""
    from itd_pin.simulation.plant import Plant, PlantConfig

    if plant_kind == "ideal":
        return Plant(chain, PlantConfig(step=PLANT_STEP, formulation=DOCUMENTS_FORMULATION))
    truth = chain.perturbed(**PERTURBATION)
    fr = friction(chain)
    config = PlantConfig(friction=fr, step=plant_step(truth, fr), formulation=DOCUMENTS_FORMULATION)
    return Plant(truth, config)


def _controller(chain, model: str):
    from itd_pin.control.controller import Controller, ControllerConfig

    return Controller(chain, ControllerConfig(feedforward=model))


def needed_force(
    truth: ClosedChain,
    friction_model: Friction | None,
    tool_states: BodyState,
    base_states: BodyState | None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(force (n, n_a), friction (n, n_a))``: what the plant chain ``truth`` needs to move
    along the desired tool motion under the true base motion (its closed-loop inverse
    dynamics), friction included."""
    model = PinocchioControlModel(truth)
    force, _ = Pinocchio(truth).forces(tool_states, base_states)
    if friction_model is None:
        return force, np.zeros_like(force)
    _, qd, _ = model.references(tool_states, base_states)
    fr = np.array([friction_model.force(v) for v in qd])
    return force - fr, fr


def run_cell(job: dict) -> dict:
    """One cell (robot, scenario, model, plant): a pure function of ``job`` (picklable).

    ``job``: ``robot`` (a :func:`load` spec), ``scenario``, ``model``, ``plant``,
    ``duration`` [s]; optional ``sensors="ideal"`` for noise-free realistic sensing.
    """
    from itd_pin import motion as motions_
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.exceptions import ItdError
    from itd_pin.simulation.loop import simulate

    chain = load(job["robot"])
    scenario, model, plant_kind = job["scenario"], job["model"], job["plant"]
    base, tool = motions(chain, scenario)
    pl = plant(chain, plant_kind)
    sensors = None
    if chain.root == "free":
        noisy = plant_kind == "realistic" and job.get("sensors") != "ideal"
        sensors = Sensors(BaseSensor.paper(delay=1e-3) if noisy else BaseSensor(delay=0.0))
    cell = {"robot": name_of(job["robot"]), "scenario": scenario, "model": model,
            "plant": plant_kind, "status": "ok"}  # fmt: skip
    try:
        res = simulate(
            chain, base, tool, _controller(chain, model), sensors, pl,
            job["duration"], seed=SEED, progress=False,
        )  # fmt: skip
    except ItdError as exc:
        none = dict.fromkeys(("transfer_db", "tool_error_rms_m", "tool_error_max_m",
                              "ff_force_error_rms"))  # fmt: skip
        cell.update(status=f"{type(exc).__name__}: {exc}", **none)
        return cell
    stim = res.settings.get("stimulus")
    cell["transfer_db"] = 20.0 * math.log10(res.transfer_factor()) if stim else None
    cell["tool_error_rms_m"] = res.rms_m()
    cell["tool_error_max_m"] = res.max_m()
    times = res.time
    tool_b = motions_.sample(tool, times)
    base_b = None if base is None else motions_.sample(base, times)
    needed, fr = needed_force(pl.chain, pl.friction, tool_b, base_b)
    mask = res.steady()
    err = res.force_ff[mask] - needed[mask]
    cell["needed_force_rms"] = float(np.sqrt(np.mean(needed[mask] ** 2)))
    cell["friction_force_rms"] = float(np.sqrt(np.mean(fr[mask] ** 2)))
    cell["ff_force_error_rms"] = float(np.sqrt(np.mean(err**2)))
    cell["ff_force_error_rms_per_actuator"] = np.sqrt(np.mean(err**2, axis=0)).tolist()
    return cell


def jobs(spec: str | dict, quick: bool = False) -> list[dict]:
    """Every cell of robot ``spec``, in table order."""
    durations = QUICK_DURATIONS if quick else DURATIONS
    chain = load(spec)
    return [
        {"robot": spec, "scenario": s, "model": m, "plant": p, "duration": durations[s]}
        for p in PLANTS
        for s in scenarios(chain)
        for m in MODELS
    ]


def table(res: dict) -> str:
    """Markdown tables (one per plant): models × scenarios, tool error and FF force error."""
    unit = res["force_unit"]

    def text(c):
        err = (
            f"{c['transfer_db']:.1f} dB" if c["transfer_db"] is not None
            else f"{c['tool_error_rms_m'] * 1e6:.2f} µm rms"
        )  # fmt: skip
        return f"{err}; FF err {c['ff_force_error_rms']:.2e} {unit}"

    heading = lambda plant_kind: f"#### {res['robot']}: {plant_kind} plant"  # noqa: E731
    return "\n".join(markdown_tables(res["cells"], MODELS, res["scenarios"], heading, text))


def findings(res: dict) -> dict:
    """What the cells show: the full model is the ideal plant's own (force error relative to
    the force), and what dropping the velocity terms costs at the high frequency."""
    cells, scen = res["cells"], res["scenarios"]
    high = next(s for s in scen if s.endswith("high"))
    rel = {}
    for s in scen:
        c = find_cell(cells, s, "pinocchio", "ideal")
        ok = c is not None and c.get("ff_force_error_rms") is not None
        rel[s] = c["ff_force_error_rms"] / c["needed_force_rms"] if ok else None
    full, reduced = (
        find_cell(cells, high, "pinocchio", "ideal"),
        find_cell(cells, high, "pinocchio_no_velocity_terms", "ideal"),
    )
    ok = all(c is not None and c.get("ff_force_error_rms") is not None for c in (full, reduced))
    none_, full_r = (
        find_cell(cells, high, "none", "realistic"),
        find_cell(cells, high, "pinocchio", "realistic"),
    )
    return {
        "high_scenario": high,
        "ideal_full_model_relative_force_error": rel,
        "ideal_high_no_velocity_terms_force_error": reduced["ff_force_error_rms"] if ok else None,
        "ideal_high_no_velocity_terms_relative_force_error": (
            reduced["ff_force_error_rms"] / reduced["needed_force_rms"] if ok else None
        ),
        "ideal_high_no_velocity_terms_cost_db": (
            None
            if not ok or tool_error_db(full) is None
            else tool_error_db(reduced) - tool_error_db(full)
        ),
        "realistic_high_full_model_gain_over_pd_db": (
            None
            if tool_error_db(none_) is None or tool_error_db(full_r) is None
            else tool_error_db(none_) - tool_error_db(full_r)
        ),
        "realistic_friction_force_rms": _mean(cells, "friction_force_rms"),
        "realistic_friction_share": _mean(cells, "friction_force_rms")
        / _mean(cells, "needed_force_rms"),
    }


def _step_text(settings: dict) -> str:
    """The realistic plant's step as the section prints it: ``1/7 ms`` for a sample's
    seventh (a run from before the step was chosen ran at the ideal plant's)."""
    step = settings.get("realistic_plant_step_s", settings["plant_step_s"])
    n = round(settings["sample_time_s"] / step)
    ms = settings["sample_time_s"] * 1e3
    return f"{ms:g} ms" if n == 1 else f"{ms:g}/{n} ms"


def _mean(cells, key: str) -> float:
    """Mean of ``key`` over the realistic plant's cells that ran."""
    vals = [c[key] for c in cells if c["plant"] == "realistic" and c.get(key) is not None]
    return float(np.mean(vals)) if vals else float("nan")


def heatmap(res: dict, path: str | Path) -> Path:
    """Heat map (models × scenarios) of the tool error per plant [dB]."""
    return tool_error_heatmap(
        res["cells"], MODELS, res["scenarios"],
        lambda plant_kind: f"{res['robot']}, {plant_kind} plant: tool error [dB]",
        path, (9, 3.2), fontsize=9,
    )  # fmt: skip


def section(results: list[dict], figure_dir: str = "fidelity") -> str:
    """The generic robots' part of ``docs/FIDELITY.md`` (markdown), from their results."""
    if not results:
        return ""
    lines = [
        "## Any closed chain: the Pinocchio rungs",
        "",
        "Generated by `itd-pin fidelity --robot NAME --out docs/fidelity --report"
        " docs/FIDELITY.md` for each robot below; numbers from"
        " `docs/fidelity/NAME/results.json`.",
        "",
        "Ladder: **none** (PD only, gravity compensated), **pinocchio_no_velocity_terms** (the"
        " chain's closed-loop inverse dynamics at v = 0: gravity and M(q)a), **pinocchio** (the"
        " full model). Plants: **ideal** = the chain itself, ideal sensors; **realistic** = its"
        f" inertial parameters perturbed (masses ±{PERTURBATION['mass_rel'] * 100:g} %,"
        f" inertias ±{PERTURBATION['inertia_rel'] * 100:g} %, centres of mass"
        f" ±{PERTURBATION['com_abs'] * 1e3:g} mm, seed {PERTURBATION['seed']}), actuator friction"
        f" (sliders {FRICTION['prismatic']['viscous']:g} N s/m +"
        f" {FRICTION['prismatic']['coulomb']:g} N, motors"
        f" {FRICTION['revolute']['viscous'] * 1e3:g} mN m s/rad +"
        f" {FRICTION['revolute']['coulomb'] * 1e3:g} mN m Coulomb) and, where the root is"
        " hand-held, the paper's sensor noise and 1 ms of delay. The realistic plant's RK4"
        " step is the controller's 1 ms sample over the fewest whole sub-steps stable"
        " against its friction's fastest rate (the smoothed Coulomb friction is a stiff"
        " damper near rest: `itd_pin.simulation.stiffness`; a step past RK4's bound"
        " chatters); each robot's line says which. A hand-held root shakes"
        f" along x ({FREQUENCIES['low']:g} Hz and {FREQUENCIES['high']:g} Hz, amplitude"
        f" {AMPLITUDE_SHARE:.2g} of the workspace's half-range; tremor with drift) while the"
        " tool holds still; a fixed root's tool tracks a sine on its first task axis at the"
        " same frequencies and amplitude. FF err: RMS of the"
        " feed-forward force minus the force the plant needed (its own closed-loop inverse"
        " dynamics along the desired motion, plus its friction) over the steady state and all"
        " actuators.",
        "",
    ]
    for res in results:
        f = findings(res)  # from the cells, as the run computed them
        rel = f["ideal_full_model_relative_force_error"]
        worst = max((v for v in rel.values() if v is not None), default=None)
        high, unit = f["high_scenario"], res["force_unit"]
        cost = f["ideal_high_no_velocity_terms_cost_db"]
        gain = f["realistic_high_full_model_gain_over_pd_db"]

        def fmt(x, spec):
            return "—" if x is None else format(x, spec)

        lines += [
            f"### {res['robot']} ({res['root']} root, {res['n_actuated']} actuators;"
            f" {'quick' if res['settings']['quick'] else 'full'} run, {res['date']})",
            "",
            f"Plant step: ideal {res['settings']['plant_step_s'] * 1e3:g} ms, realistic"
            f" {_step_text(res['settings'])}.",
            "",
            f"![{res['robot']} heat map]({figure_dir}/{res['robot']}/heatmap.png)",
            "",
            table(res),
            "* **Same model.** On the ideal plant the full model's feed-forward force error"
            f" is {fmt(worst, '.1e')} of the force the plant needed (largest over the"
            " scenarios): the plant is the model, and the tool error left is the sampled"
            " (zero-order-hold) feed-forward's.",
            f"* **Velocity terms.** In {high} dropping them leaves a force error of"
            f" {fmt(f['ideal_high_no_velocity_terms_force_error'], '.2e')} {unit}"
            f" ({fmt(f['ideal_high_no_velocity_terms_relative_force_error'], '.1e')} of the"
            f" force) on the ideal plant, and the tool error changes by"
            f" {fmt(cost, '+.1f')} dB"
            + (
                ": the velocity terms matter at this speed."
                if cost is not None and cost >= 1.0
                else ": at this speed the zero-order hold, not these terms, sets the tool error."
            ),
            f"* **Realistic plant.** In {high} the full model changes the tool error by"
            f" {fmt(None if gain is None else -gain, '+.1f')} dB against PD only; friction is"
            f" {fmt(f['realistic_friction_share'] * 100, '.0f')} % of the force the plant needs"
            f" ({fmt(f['realistic_friction_force_rms'], '.2e')} {unit} RMS, mean over its cells)"
            + (
                ", and with no friction term no Pinocchio rung gets far: friction compensation"
                " (the ITD II's identified rung, docs/FIDELITY.md) is the next term."
                if gain is None or gain < 3.0
                else "."
            ),
            "",
        ]
    return "\n".join(lines)


def run(
    spec: str | dict,
    out_dir: str | Path,
    quick: bool = False,
    executor: str | DaskClient = "process",
    json_path: str | Path | None = None,
    log: Callable[[str], object] = print,
) -> dict:
    """Run every cell of robot ``spec``; write ``results.json``, ``results.md`` and
    ``heatmap.png`` to ``out_dir/NAME/``."""
    from itd_pin.experiments.executor import map_jobs
    from itd_pin.simulation.loop import actuator_units

    t0 = time.perf_counter()
    chain = load(spec)
    truth = chain.perturbed(**PERTURBATION)
    js = jobs(spec, quick)
    name = name_of(spec)
    log(f"{name}: running {len(js)} cells ({'quick' if quick else 'full'})…")
    cells = map_jobs(run_cell, js, executor)
    res = {
        "robot": name,
        "source": chain.source,
        "root": chain.root,
        "n_actuated": chain.n_actuated,
        "force_unit": actuator_units(chain)["force"],
        "scenarios": list(scenarios(chain)),
        "cells": cells,
        "settings": {
            "quick": quick,
            "durations_s": {
                s: (QUICK_DURATIONS if quick else DURATIONS)[s] for s in scenarios(chain)
            },
            "perturbation": PERTURBATION,
            "friction": FRICTION,
            "frequencies_hz": FREQUENCIES,
            "amplitude_share": AMPLITUDE_SHARE,
            "seed": SEED,
            "omega_rad_s": 60.0,
            "sample_time_s": SAMPLE_TIME,
            "plant_step_s": PLANT_STEP,
            "realistic_plant_step_s": plant_step(truth, friction(chain)),
        },
        **stamp(t0),
    }
    res["findings"] = findings(res)
    return write_results(res, Path(out_dir) / name, table, heatmap, json_path, log)
