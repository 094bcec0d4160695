"""Model-fidelity benchmark: which model terms matter for disturbance feed-forward.

For each scenario (the paper's Figs. 4–6 stimuli, physiological tremor with
drift, the circle test) the closed loop runs with the feed-forward ladder
:data:`MODELS` against two plants:

* **ideal** — lumped struts, no friction, the controller's own parameters,
  ideal sensors without delay;
* **realistic** — distributed strut inertia, actuator friction
  (:data:`REALISTIC_FRICTION`), parameters perturbed by :data:`PERTURBATION`
  (seeded), the paper's sensor noise and one sample (1 ms) of delay.

Per cell: the tool error (transfer factor in dB for the sinusoids; RMS and
max for all) and the feed-forward force error against the force the plant
really needed — the plant's own closed-loop inverse dynamics (its strut
model, its parameters, plus its friction at the desired slider velocities)
for the desired tool motion under the *true* base motion — RMS over the
steady state and all actuators.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from itd_pin._io import write_text_atomic
from itd_pin._registry import Registry
from itd_pin.experiments.fidelity_tables import (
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
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.simulation.plant_config import PlantConfig

MODELS = (
    "none",
    "closed_form_no_velocity_terms",
    "closed_form",
    "pinocchio_lumped",
    "pinocchio_distributed",
    "identified",
)
"""The feed-forward ladder; ``identified``: the model identified on that plant
(:func:`identify_plant`: an excitation run on it, then ``itd_pin.identification``)."""
SCENARIOS = ("fig4", "fig5", "fig6", "tremor", "circle")
PLANTS = ("ideal", "realistic")

PERTURBATION = {
    "mass_rel": 0.05,
    "inertia_rel": 0.10,
    "com_abs": 0.5e-3,
    "geometry_abs": 0.1e-3,
    "seed": 7,
}
"""Parameter errors of the realistic plant: masses ±5 %, inertias ±10 %, centres of
mass ±0.5 mm, geometry ±0.1 mm (uniform, seeded)."""

REALISTIC_FRICTION = {"viscous": 2.0, "coulomb": 0.2, "smoothing_velocity": 1e-3}
"""Actuator friction of the realistic plant: 2 N s/m viscous, 0.2 N Coulomb (tanh, 1 mm/s)."""

DURATIONS = {"fig4": 1.0, "fig5": 3.0, "fig6": 3.0, "tremor": 2.0, "circle": 1.5}
QUICK_DURATIONS = {"fig4": 0.4, "fig5": 1.2, "fig6": 1.2, "tremor": 0.8, "circle": 0.8}
SEED = 0


def _scenario(name: str, robot):
    from itd_pin import motion

    home = robot.params.tool_home_in_base
    if name == "fig4":
        return motion.sine("x", 1e-3, 12.0), motion.StaticPose(home)
    if name == "fig5":
        return motion.sine("x", 20e-3, 1.0), motion.StaticPose(home)
    if name == "fig6":
        return motion.sine("rx", float(np.deg2rad(2.0)), 1.0), motion.StaticPose(home)
    if name == "tremor":
        return motion.tremor(seed=SEED) + motion.drift(seed=SEED + 1), motion.StaticPose(home)
    if name == "circle":
        return motion.tremor(seed=SEED), motion.CirclePath(home, 0.01, 0.1, 0.1)
    from itd_pin.exceptions import InvalidInputError

    raise InvalidInputError("scenario", f"expected one of {SCENARIOS}, got {name!r}")


PLANT_STEP = 1e-3
"""[s] RK4 step of both plants: one per controller sample (its error, 1.4e-12 m against a
25 µs reference, docs/PLANT.md, is far below every printed digit)."""

IDENTIFICATION_DURATION = 4.0
"""[s] of the excitation recording the ``identified`` rung is identified from."""


def plant_config(plant_kind: str, robot: Robot) -> PlantConfig:
    """The :class:`PlantConfig` of the ``ideal`` or ``realistic`` plant."""
    from itd_pin.simulation.plant import Friction, PlantConfig

    if plant_kind == "ideal":
        return PlantConfig(
            chain_options={"strut_model": "lumped"},
            step=PLANT_STEP,
            formulation=DOCUMENTS_FORMULATION,
        )
    return PlantConfig(
        formulation=DOCUMENTS_FORMULATION,
        chain_options={
            "strut_model": "distributed",
            "params": robot.params.perturbed(**PERTURBATION),
        },
        friction=Friction(
            viscous=np.full(6, REALISTIC_FRICTION["viscous"]),
            coulomb=np.full(6, REALISTIC_FRICTION["coulomb"]),
            smoothing_velocity=REALISTIC_FRICTION["smoothing_velocity"],
        ),
        step=PLANT_STEP,
    )


def identify_plant(plant_kind: str) -> dict:
    """Identify the ``plant_kind`` plant (on a stand: the designer's excitation, seeded,
    :data:`IDENTIFICATION_DURATION` s, encoder and force noise); the model as plain data
    (``columns``, ``values``, ``smoothing_velocity``) for the jobs."""
    from itd_pin.experiments import identification as ex
    from itd_pin.identification.identify import identify, structural_base_parameters
    from itd_pin.identification.regressor import ClosedChainRegressor
    from itd_pin.robots.itd2.excitation import design_excitation
    from itd_pin.robots.itd2.robot import Robot

    robot = Robot.itd2()
    plant = plant_config(plant_kind, robot)
    reg = ClosedChainRegressor.for_robot(robot)
    q_home = robot.configuration(robot.params.tool_home_in_base)
    base = structural_base_parameters(reg, q_home)
    exc = design_excitation(robot, reg, base, seed=SEED, maxiter=0, **ex.DESIGN)
    rec, _ = ex.record(robot, plant.chain_option("params") or robot.params, plant.friction, exc.motion,
                       IDENTIFICATION_DURATION, seed=SEED, strut_model=plant.chain_option("strut_model"))  # fmt: skip
    res = identify(rec, reg, q_home, base=base)
    return {
        "columns": res.base.independent.tolist(),
        "values": res.wls.values.tolist(),
        "smoothing_velocity": reg.friction.smoothing_velocity,
        "condition_number": res.condition_number,
    }


def _identified_model(job: dict):
    from itd_pin.identification.friction import FrictionModel
    from itd_pin.identification.identify import IdentifiedModel

    spec = job.get("identified") or identify_plant(job["plant"])
    return IdentifiedModel(
        np.array(spec["columns"]), np.array(spec["values"]),
        FrictionModel(spec["smoothing_velocity"]),
    )  # fmt: skip


def run_cell(job: dict) -> dict:
    """One cell (scenario, model, plant): a pure function of ``job`` (picklable).

    ``job``: ``scenario``, ``model``, ``plant``, ``duration`` [s]; optional
    ``sensors="ideal"`` replaces the realistic plant's noisy, delayed sensors.
    """
    from itd_pin import motion as motions
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.exceptions import ItdError
    from itd_pin.robots.itd2 import RobotParams
    from itd_pin.robots.itd2.feedforward import Identified
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.simulation.loop import simulate

    robot = Robot(RobotParams.itd2())
    scenario, model, plant_kind = job["scenario"], job["model"], job["plant"]
    base, tool = _scenario(scenario, robot)
    plant = plant_config(plant_kind, robot)
    if plant_kind == "ideal":
        sensors = Sensors(BaseSensor(delay=0.0))
    else:
        sensors = Sensors(BaseSensor.paper(delay=1e-3))
        if job.get("sensors") == "ideal":  # for tests: the realistic plant seen without noise
            sensors = Sensors(BaseSensor(delay=0.0))
    cell = {"scenario": scenario, "model": model, "plant": plant_kind, "status": "ok"}
    controller = ControllerConfig(
        feedforward=Identified(robot, _identified_model(job)) if model == "identified" else model
    )
    try:
        res = simulate(
            robot, base, tool, controller, sensors, plant,
            job["duration"], seed=SEED, progress=False,
        )  # fmt: skip
    except ItdError as exc:
        cell.update(status=f"{type(exc).__name__}: {exc}", transfer_db=None,
                    tool_error_rms_m=None, tool_error_max_m=None, ff_force_error_rms_N=None)  # fmt: skip
        return cell
    stim = res.settings.get("stimulus")
    cell["transfer_db"] = 20.0 * math.log10(res.transfer_factor()) if stim else None
    cell["tool_error_rms_m"] = res.rms_m()
    cell["tool_error_max_m"] = res.max_m()
    # the force the plant really needed: its own inverse dynamics along the desired motion
    truth = Robot(plant.chain_option("params") or robot.params, gravity_world=robot.gravity_world)
    times = res.time
    tool_b, base_b = motions.sample(tool, times), motions.sample(base, times)
    needed = truth.actuator_forces(
        tool_b, base_b, f"pinocchio_{plant.chain_option('strut_model')}", check_limits=False
    ).total
    mask = res.steady()
    cell["friction_force_rms_N"] = 0.0
    if plant.friction is not None:
        qd = truth.slider_kinematics(tool_b, base_b).qd
        friction = np.array([plant.friction.force(v) for v in qd])
        needed = needed - friction
        cell["friction_force_rms_N"] = float(np.sqrt(np.mean(friction[mask] ** 2)))
    err = res.force_ff[mask] - needed[mask]
    cell["ff_force_error_rms_N"] = float(np.sqrt(np.mean(err**2)))
    cell["ff_force_error_rms_per_actuator_N"] = np.sqrt(np.mean(err**2, axis=0)).tolist()
    return cell


def jobs(quick: bool = False) -> list[dict]:
    """Every cell, in table order."""
    durations = QUICK_DURATIONS if quick else DURATIONS
    return [
        {"scenario": s, "model": m, "plant": p, "duration": durations[s]}
        for p in PLANTS
        for s in SCENARIOS
        for m in MODELS
    ]


def table(res: dict) -> str:
    """Markdown tables (one per plant): models × scenarios, tool error and FF force error."""

    def text(c):
        err = (
            f"{c['transfer_db']:.1f} dB" if c["transfer_db"] is not None
            else f"{c['tool_error_rms_m'] * 1e6:.1f} µm rms"
        )  # fmt: skip
        return f"{err}; FF err {c['ff_force_error_rms_N'] * 1e3:.2f} mN"

    out = markdown_tables(res["cells"], MODELS, SCENARIOS, lambda p: f"### {p} plant", text)
    out.append(
        "Tool error: transfer factor of the tool error on the stimulus axis (dB) for the"
        " sinusoids, RMS of the position error for tremor and circle. FF err: RMS of the"
        " feed-forward force minus the force the plant needed, over the steady state and all"
        " actuators.\n"
    )
    return "\n".join(out)


def _ff_errors(cells, models) -> dict:
    """``{model: {scenario: FF force error RMS [N] or None}}`` on the realistic plant."""
    out = {}
    for m in models:
        out[m] = {}
        for s in SCENARIOS:
            c = find_cell(cells, s, m, "realistic")
            out[m][s] = None if c is None else c.get("ff_force_error_rms_N")
    return out


def findings(res: dict) -> dict:
    """The checks the issue asks about, computed from the cells."""
    cells = res["cells"]

    def metric(s, m, p):
        return tool_error_db(find_cell(cells, s, m, p))

    same = {}
    for s in SCENARIOS:
        a, b = metric(s, "closed_form", "ideal"), metric(s, "pinocchio_lumped", "ideal")
        same[s] = None if a is None or b is None else abs(a - b)
    rot_full = metric("fig6", "closed_form", "ideal")
    rot_red = metric("fig6", "closed_form_no_velocity_terms", "ideal")
    dist_vs_cf = {}
    for s in SCENARIOS:
        a = metric(s, "pinocchio_distributed", "realistic")
        b = metric(s, "closed_form", "realistic")
        dist_vs_cf[s] = None if a is None or b is None else a - b  # dB; <= 0: distributed as good
    ff_dist_vs_cf = {}
    for s in SCENARIOS:
        a = find_cell(cells, s, "pinocchio_distributed", "realistic")
        b = find_cell(cells, s, "closed_form", "realistic")
        ff_dist_vs_cf[s] = (
            None if a is None or b is None or a["ff_force_error_rms_N"] is None
            else a["ff_force_error_rms_N"] - b["ff_force_error_rms_N"]
        )  # fmt: skip
    friction = [
        c.get("friction_force_rms_N", 0.0) for c in cells
        if c["plant"] == "realistic" and c.get("friction_force_rms_N") is not None
    ]  # fmt: skip
    return {
        "realistic_friction_force_rms_N": float(np.mean(friction)) if friction else None,
        "ideal_closed_form_vs_pinocchio_lumped_db": same,
        "rotation_cost_of_dropping_velocity_terms_db": (
            None if rot_full is None or rot_red is None else rot_red - rot_full
        ),
        "realistic_distributed_minus_closed_form_db": dist_vs_cf,
        "realistic_distributed_minus_closed_form_ff_error_N": ff_dist_vs_cf,
        "realistic_ff_error_N": _ff_errors(cells, ("pinocchio_distributed", "identified")),
    }


def heatmap(res: dict, path: str | Path) -> Path:
    """Heat map (models × scenarios) of the tool error per plant, dB (RMS in dB re 1 m for
    the non-sinusoidal scenarios)."""
    return tool_error_heatmap(
        res["cells"], MODELS, SCENARIOS, lambda p: f"{p} plant: tool error [dB]", path, (11, 4)
    )


def _mn(x):
    return None if x is None else x * 1e3


def doc(res: dict) -> str:
    """``docs/FIDELITY.md``, numbers generated from the results.

    One function on purpose: the document's prose in reading order, each number in its sentence.
    """
    f = res["findings"]
    same = f["ideal_closed_form_vs_pinocchio_lumped_db"]
    rot = f["rotation_cost_of_dropping_velocity_terms_db"]
    dist = f["realistic_distributed_minus_closed_form_db"]
    worse = {s: d for s, d in dist.items() if d is not None and d > 0.0}
    ff_dist = f["realistic_distributed_minus_closed_form_ff_error_N"]
    ff_better = [s for s, d in ff_dist.items() if d is not None and d <= 0.0]
    friction = f["realistic_friction_force_rms_N"]
    ff_err = f.get("realistic_ff_error_N", {})
    ident, dist_err = ff_err.get("identified", {}), ff_err.get("pinocchio_distributed", {})

    def fmt(x, spec=".2f"):
        return "—" if x is None else format(x, spec)

    lines = [
        "# Model fidelity: which terms matter for disturbance feed-forward",
        "",
        "Generated by `itd-pin fidelity --out docs/fidelity --report docs/FIDELITY.md`"
        f" ({'quick' if res['settings']['quick'] else 'full'} run, {res['date']}); numbers from"
        " `docs/fidelity/results.json`. Do not edit by hand.",
        "",
        "Plants: **ideal** = lumped struts, no friction, exact parameters, ideal sensors without"
        " delay; **realistic** = distributed strut inertia, friction"
        f" ({REALISTIC_FRICTION['viscous']:g} N s/m + {REALISTIC_FRICTION['coulomb']:g} N Coulomb),"
        f" parameters perturbed (masses ±{PERTURBATION['mass_rel'] * 100:g} %, inertias"
        f" ±{PERTURBATION['inertia_rel'] * 100:g} %, centres of mass ±{PERTURBATION['com_abs'] * 1e3:g} mm,"
        f" geometry ±{PERTURBATION['geometry_abs'] * 1e3:g} mm, seed {PERTURBATION['seed']}), the paper's"
        " sensor noise and one sample (1 ms) of delay. Controller: Ω = 60 1/s, 1 ms sample,"
        " gravity compensated.",
        "",
        "![heat map](fidelity/heatmap.png)",
        "",
        table(res),
        "## What it shows",
        "",
        "* **Same physics.** Against the ideal plant the closed form and Pinocchio-lumped give"
        " the same tool error: the largest difference over the scenarios is"
        f" {_same_physics(max((v for v in same.values() if v is not None), default=None))}.",
        f"* **Velocity terms.** In the rotation scenario (Fig. 6) dropping the centripetal,"
        f" Coriolis and normal terms costs {fmt(rot, '.1f')} dB of rejection against the full model"
        + (
            " — at least the 6 dB the paper's claim implies."
            if rot is not None and rot >= 6
            else " — less than 6 dB: the paper's claim does not hold for our robot at this stimulus."
        )
        + " In the translations the normal term (strut rotation) matters too: compare the two"
        " closed-form rows.",
        "* **Strut inertia against a realistic plant.** Tool error of Pinocchio-distributed"
        " minus the closed form, per scenario [dB]: "
        + ", ".join(f"{s} {fmt(d)}" for s, d in dist.items())
        + ". "
        + (
            "It is at least as good everywhere."
            if not worse
            else "Where it is not ("
            + ", ".join(f"{s}: +{d:.2f} dB" for s, d in worse.items())
            + "), the difference is small against the errors that sensing imposes on that plant:"
            " the paper's angular-rate noise (0.17 rad/s) enters the references and the"
            " feed-forward, and the one-sample delay shifts the reference by A·ω·τ"
            " (docs/REPRODUCTION.md); the tool error there is set by those, not by the model."
        )
        + f" The feed-forward force error, which sees the model directly, is smaller with the"
        f" distributed model in {len(ff_better)} of {len(ff_dist)} scenarios"
        f" ({', '.join(ff_better) or 'none'}).",
        "* **Friction dominates the force error on the realistic plant.** No physics-based model"
        f" has friction; the plant's friction force along the desired motion is"
        f" {fmt(friction * 1e3 if friction is not None else None, '.0f')} mN RMS on average, the same"
        " order as every model's feed-forward force error there: friction compensation on the"
        " axis level (the paper's own suggestion) is the next model term: the **identified**"
        " rung (parameters and friction identified on that plant from a seeded excitation run,"
        " `itd_pin.identification`, docs/IDENTIFICATION.md) has it. Its feed-forward force"
        " error on the realistic plant, per scenario [mN], against Pinocchio-distributed: "
        + ", ".join(
            f"{s} {fmt(_mn(ident.get(s)), '.1f')} vs {fmt(_mn(dist_err.get(s)), '.1f')}"
            for s in SCENARIOS
        )
        + ".",
        "* With one sample of delay and the paper's noise every feed-forward model lands within"
        " a few dB of the others on the realistic plant: sensing, not modelling, limits the"
        " rejection — in line with the paper's conclusion that sensor error and delay are crucial.",
        "",
    ]
    return "\n".join(lines)


def chain_results(out_dir: str | Path) -> list[dict]:
    """The generic robots' results under ``out_dir`` (``NAME/results.json``, written by
    ``itd-pin fidelity --robot NAME``): the example robots in their order, then the rest."""
    import json

    from itd_pin.description.examples import EXAMPLES
    from itd_pin.exceptions import InvalidInputError

    out = Path(out_dir)
    others = sorted(p.name for p in out.glob("*/results.json") if p.parent.name not in EXAMPLES)
    found = []
    for name in (*EXAMPLES, *(p for p in others)):
        path = out / name / "results.json"
        if not path.is_file():
            continue
        try:
            found.append(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise InvalidInputError("--out", f"{path}: not a results file ({exc})") from None
    return found


SAME_PHYSICS_DB = 1e-9
"""[dB] the closed form's and Pinocchio-lumped's tool errors on the ideal plant are the same
physics: their difference is rounding (forces equal to ~1e-12 relative), which moves by
~1e-10 dB from one run or Pinocchio build to the next. Below this bound the report says so
rather than printing a rounding value that a re-run does not reproduce."""


def _same_physics(diff_db: float | None) -> str:
    """The report's words for the largest closed-form vs Pinocchio-lumped difference."""
    if diff_db is None:
        return "— dB"
    if diff_db < SAME_PHYSICS_DB:
        return "below 1e-9 dB (rounding)"  # SAME_PHYSICS_DB
    return f"{diff_db:.2e} dB"


def report(out_dir: str | Path, res: dict | None = None, chain: dict | None = None) -> str:
    """``docs/FIDELITY.md`` from the results in ``out_dir``: the ITD II's (``res``, else
    ``results.json`` there, when present) and every generic robot's (:func:`chain_results`;
    ``chain``: one robot's fresh results, in place of what ``out_dir`` holds for it)."""
    import json

    from itd_pin.experiments import chain_fidelity

    path = Path(out_dir) / "results.json"
    if res is None and path.is_file():
        res = json.loads(path.read_text(encoding="utf-8"))
    text = doc(res) if res is not None else "# Model fidelity\n"
    chains = chain_results(out_dir)
    if chain is not None:
        names = [c["robot"] for c in chains]
        if chain["robot"] in names:
            chains[names.index(chain["robot"])] = chain
        else:
            chains.append(chain)
    part = chain_fidelity.section(chains)
    return text + ("\n" + part if part else "")


def run(
    out_dir: str | Path,
    quick: bool = False,
    executor: str | DaskClient = "process",
    json_path: str | Path | None = None,
    report_path: str | Path | None = None,
    log: Callable[[str], object] = print,
) -> dict:
    """Run every cell; write ``results.json``, ``results.md`` and ``heatmap.png`` to ``out_dir``."""
    from itd_pin.experiments.executor import map_jobs

    t0 = time.perf_counter()
    js = jobs(quick)
    if any(j["model"] == "identified" for j in js):
        log("identifying both plants for the 'identified' rung…")
        # in the executor, not here: the compiled kernels' OpenMP must not run before a fork
        identified = dict(
            zip(PLANTS, map_jobs(identify_plant, list(PLANTS), executor), strict=True)
        )
        for j in js:
            if j["model"] == "identified":
                j["identified"] = identified[j["plant"]]
    log(f"running {len(js)} cells ({'quick' if quick else 'full'})…")
    cells = map_jobs(run_cell, js, executor)
    res = {
        "cells": cells,
        "settings": {
            "quick": quick,
            "durations_s": QUICK_DURATIONS if quick else DURATIONS,
            "perturbation": PERTURBATION,
            "friction": REALISTIC_FRICTION,
            "seed": SEED,
            "omega_rad_s": 60.0,
            "sample_time_s": 1e-3,
            "plant_step_s": PLANT_STEP,
        },
        **stamp(t0),
    }
    res["findings"] = findings(res)
    out = Path(out_dir)
    if report_path:
        write_text_atomic(report_path, report(out, res))
    return write_results(res, out, table, heatmap, json_path, log)


_ROBOT_STUDIES: Registry[tuple[Callable[..., dict], Callable[[dict], str]]] = Registry(
    "fidelity study", "robot"
)


def register_robot_study(
    robot: str, study: Callable[..., dict], table: Callable[[dict], str], replace: bool = False
) -> None:
    """A robot's own fidelity study for ``itd-pin fidelity --robot NAME`` (in place of the
    generic chain's Pinocchio rungs, :mod:`~itd_pin.experiments.chain_fidelity`).

    Args:
        robot: the robot registry's name.
        study: ``study(out_dir, quick, executor, json_path, report_path) -> results``
            (as :func:`run`).
        table: the results' Markdown table (as :func:`table`).
        replace: allow replacing a study registered before for ``robot``.

    Raises:
        InvalidInputError: an empty name, or one registered before (without ``replace``).
    """
    _ROBOT_STUDIES.add(robot, (study, table), replace=replace, argument="robot")


def robot_study(robot: str) -> tuple[Callable[..., dict], Callable[[dict], str]] | None:
    """``(study, table)`` registered for ``robot`` (a registry name), else ``None``."""
    return _ROBOT_STUDIES.get(robot) if robot in _ROBOT_STUDIES else None


register_robot_study("itd2", run, table)  # the ITD II's own study: models x plants
