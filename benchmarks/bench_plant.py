"""Plant cost and accuracy: our Pinocchio plant against MuJoCo on the MJCF export, same run.

Usage: ``python benchmarks/bench_plant.py [--json PATH] [--quick]``;
``--doc-tables JSON`` prints docs/PLANT.md's cost tables from a results file.

Both plants get the same initial state and the same actuator-force history
(static holding forces plus sines, held over 1 ms samples as the controller
does) on a fixed, tilted base. The reference is
our own compiled plant at a fine step (RK4, 25 us; its distance to half that
step and to the Python backend at half that step is reported). For each plant
a ladder of settings is timed: ours over the Runge–Kutta scheme (RK4, Kutta's
RK3), the step and the projection tolerance; MuJoCo over its step (the
divisors of the 1 ms force hold), the loop closures' solref (0.5 to 2 steps)
and its integrator (RK4; Euler and implicitfast, first order, for the
record). MuJoCo runs in its native loop: ``mujoco.rollout`` with the forces
precomputed (``MujocoPlant.rollout``, one row per step), the cost that is
compared; ``MujocoPlant.run`` with ``ctrl`` set once per 1 ms hold and
``mj_step(nstep)`` between (``cpu_per_sim_s_nstep``) and the old per-step
harness (a Python force call and ``mj_step`` at every step,
``cpu_per_sim_s_per_step``) are timed beside it. MuJoCo's error is reported
against our reference and against its own converged run (RK4 at 12.5 us,
solref 0.7 steps: ``error_vs_mujoco_converged_m``). The comparison picks, per
accuracy level, the cheapest run whose tool-position and closure errors are
within it, so that the cost ratio compares equal accuracy. Goals (issue 12):
our CPU time per simulated second (``CLOCK``: process time; the wall
time of the levels' runs is recorded beside it) <= 0.5x MuJoCo's at 1e-9 m
and <= 1.0x at 1e-8 m. The forces change every 1 ms (the controller's hold),
so neither plant can take a larger step than 1 ms here.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from itd_pin import BodyState, Robot, motion
from itd_pin.exceptions import ItdError
from itd_pin.numerics.formulations import FORMULATIONS
from itd_pin.simulation.mujoco_plant import MujocoPlant
from itd_pin.simulation.plant import Plant, PlantConfig
from itd_pin.simulation.protocol import RunnablePlant

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance

ACCURACY_TARGET_M = 1e-9
FORCE_SAMPLE_S = 1e-3
ACCURACY_LEVELS_M = (1e-8, 1e-9)
OURS_METHODS = ("rk4", "rk3")
OURS_FORMULATIONS = FORMULATIONS
"""Our stages' forward dynamics (``PlantConfig.formulation``): Pinocchio's
``constraintDynamics``, and the reduced (Maggi) form, equal to it to 1e-10 relative."""
OURS_STEPS_S = (1e-3, 5e-4, 2e-4, 1e-4)
OURS_PROJECTION_TOLS_M = (1e-12, 1e-10)
"""Our closure tolerance after each step: the default, and one a decade below 1e-9 m
(the Gauss–Newton projection then runs only when a step's gap exceeds it)."""
MUJOCO_STEPS_S = (1e-3, 5e-4, 1e-3 / 3, 2.5e-4, 2e-4, 1e-4, 5e-5)
"""MuJoCo's steps: divisors of the 1 ms force hold (a step straddling a new force sample
would apply it late)."""
SOLREF_FACTORS = (0.5, 0.7, 1.0, 2.0)
"""MuJoCo's loop-closure time constant as multiples of its step (its accuracy knob)."""
MUJOCO_FIRST_ORDER = (
    ("Euler", 2e-4),
    ("Euler", 1e-4),
    ("implicitfast", 2e-4),
    ("implicitfast", 1e-4),
)
"""MuJoCo's first-order integrators, timed for the record (solref 2 steps; at 1 step both
blow up on this model)."""
REPEATS = 5
CLOCK = time.process_time
"""What is timed: the process's CPU time (every thread of it). On the shared development
machine (2 cores, several agents) a run's wall time is mostly its wait for a core; the
accuracy levels also record the wall time of their interleaved runs (``ratio_wall``)."""
INTERLEAVED_REPEATS = 11
"""Repeats of the two runs each accuracy level picks, timed alternately (ours, MuJoCo, ours,
…) so that both see the same load on a shared machine: the levels' figures."""
MUJOCO_CONVERGED = (1.25e-5, 0.7)
"""MuJoCo's own converged run: RK4 at this step [s], solref this many steps (the ladder's
most accurate factor)."""


def _setup(robot: Robot):
    rng = np.random.default_rng(7)
    base_pose = np.eye(4)
    axis = rng.normal(size=3)
    import pinocchio as pin

    base_pose[:3, :3] = pin.exp3(0.3 * axis / np.linalg.norm(axis))
    tool0 = BodyState(
        base_pose @ robot.params.tool_home_in_base,
        np.r_[0.001, -0.0006, 0.0008, 0.02, -0.01, 0.016],
        np.zeros(6),
    )
    static = robot.actuator_forces(
        BodyState.at_rest(tool0.pose), BodyState.at_rest(base_pose)
    ).total
    omega = 2 * np.pi * np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0])

    def forces(t):
        # zero-order hold at the controller's 1 ms: every step size sees the same input
        t_hold = np.floor(t / FORCE_SAMPLE_S + 1e-9) * FORCE_SAMPLE_S
        return static + 0.3 * np.sin(omega * t_hold)

    return base_pose, tool0, forces


def run(quick: bool = False) -> dict:
    robot = Robot()
    duration = 0.1 if quick else 0.25
    base_pose, tool0, forces = _setup(robot)
    base = motion.StaticPose(base_pose)

    def timed(plant: RunnablePlant, step, repeats, span, q0, v0, **options):
        """Either plant's run through the run protocol (every 10 ms recorded): the record
        and the wall time of each repeat."""
        every = max(1, round(0.01 / step))
        walls = []
        for _ in range(repeats):
            t0 = CLOCK()
            res = plant.run(base, forces, span, q0, v0, record_every=every, **options)
            walls.append(CLOCK() - t0)
        return res, walls

    def ours(
        step,
        repeats=1,
        backend="compiled",
        span=duration,
        method="rk4",
        tol=1e-12,
        formulation="constraint_dynamics",
    ):
        config = PlantConfig(
            step=step, backend=backend, method=method, projection_tol=tol, formulation=formulation
        )
        plant = Plant(robot, config)
        q0, v0 = plant.initial_state(tool0, base.state(0.0))
        res, walls = timed(plant, step, repeats, span, q0, v0)
        return res.tool_in_world[:, :3, 3], res.time, walls, res.max_closure_residual(), (q0, v0)

    def core_only(method, step, tol, formulation, repeats=REPEATS):
        """The same run as ``ours`` through the compiled core's ``steps`` alone, one call per
        step with the force callback: what Plant.simulate's per-step Python (validation,
        checks, recording) adds is the difference."""
        config = PlantConfig(step=step, method=method, projection_tol=tol, formulation=formulation)
        plant = Plant(robot, config)
        q_start, v_start = plant.initial_state(tool0, base.state(0.0))
        n = round(duration / step)
        grid = plant.base_grid(base, 0.5 * step * np.arange(2 * n + 1))
        core = plant.compiled
        walls = []
        for _ in range(repeats):
            q, v = q_start, v_start
            t0 = CLOCK()
            for k in range(n):
                sub = [g[2 * k : 2 * k + 3] for g in grid]
                qs, vs, _, status, _, _ = core.steps(q, v, forces(k * step), *sub)
                q, v = qs[-1], vs[-1]
            walls.append(CLOCK() - t0)
            assert status == 0
        return float(np.median(walls)) / duration, float(np.min(walls)) / duration

    load_before = load_average()
    ref_pos, ref_t, _, _, (q0, v0) = ours(2.5e-5)
    # how tight the reference is: the same plant at half its step over the whole run, and the
    # Python backend (the oracle) at half its step over the first 20 ms
    half_pos, _, _, _, _ = ours(1.25e-5)
    py_span = 0.02
    py_pos, py_t, _, _, _ = ours(1.25e-5, backend="python", span=py_span)
    reference_check = {
        "reference": "our compiled plant, RK4, step 2.5e-5 s, projection tol 1e-12 m",
        "vs_compiled_half_step_m": float(np.abs(half_pos - ref_pos).max()),
        "vs_python_backend_half_step_m": float(
            np.abs(py_pos[-1] - ref_pos[np.argmin(np.abs(ref_t - py_t[-1]))]).max()
        ),
        "python_backend_span_s": py_span,
    }

    def error(pos, times, against=(ref_pos, ref_t)):
        # compare at the reference's recorded instants (both record every 10 ms)
        other_pos, other_t = against
        common = np.intersect1d(np.round(times, 9), np.round(other_t, 9))
        a = pos[np.isin(np.round(times, 9), common)]
        b = other_pos[np.isin(np.round(other_t, 9), common)]
        return float(np.abs(a - b).max())

    rows = {"pinocchio": [], "mujoco": []}
    for formulation in OURS_FORMULATIONS:
        for method in OURS_METHODS:
            for step in OURS_STEPS_S:
                for tol in OURS_PROJECTION_TOLS_M:
                    pos, times, walls, closure, _ = ours(
                        step, REPEATS, method=method, tol=tol, formulation=formulation
                    )
                    rows["pinocchio"].append(
                        {
                            "method": method,
                            "formulation": formulation,
                            "step_s": step,
                            "projection_tol_m": tol,
                            "cpu_per_sim_s": float(np.median(walls)) / duration,
                            "cpu_per_sim_s_min": float(np.min(walls)) / duration,
                            "closure_residual_m": closure,
                            "error_vs_reference_m": error(pos, times),
                        }
                    )
    import mujoco

    def mujoco_plant(integrator, step, factor):
        mj = MujocoPlant(
            robot.chain(), root_in_world=base_pose, timestep=step, solref=(factor * step, 1.0)
        )
        mj.model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
        return mj

    def native(mj, step, repeats, span=duration):
        """MuJoCo's native open loop: mujoco.rollout on the forces precomputed per step (not
        timed), recorded every 10 ms as ours is; the record and the wall time of each repeat."""
        n, every = round(span / step), max(1, round(0.01 / step))
        table = np.array([forces(k * step) for k in range(n)])
        walls = []
        for _ in range(repeats):
            mj.set_state(q0, v0)
            t0 = CLOCK()
            res = mj.rollout(table, record_every=every)
            walls.append(CLOCK() - t0)
        return res, walls

    mj_step, mj_factor = MUJOCO_CONVERGED
    converged, _ = native(mujoco_plant("RK4", mj_step, mj_factor), mj_step, 1)
    converged_pos = (converged.tool_in_world[:, :3, 3], converged.time)
    half, _ = native(mujoco_plant("RK4", 2 * mj_step, mj_factor), 2 * mj_step, 1)
    reference_check["mujoco_converged"] = (
        f"MuJoCo RK4, step {mj_step:g} s, solref {mj_factor:g} steps"
    )
    reference_check["mujoco_converged_vs_ours_m"] = error(*converged_pos)
    reference_check["mujoco_converged_vs_double_step_m"] = error(
        half.tool_in_world[:, :3, 3], half.time, converged_pos
    )

    settings = [("RK4", step, f) for step in MUJOCO_STEPS_S for f in SOLREF_FACTORS]
    settings += [(name, step, f) for name, step in MUJOCO_FIRST_ORDER for f in (2.0,)]
    for integrator, step, factor in settings:
        mj = mujoco_plant(integrator, step, factor)
        try:  # MuJoCo's plant raises when its state blows up (unstable settings)
            out, walls = native(mj, step, REPEATS)
            _, walls_nstep = timed(mj, step, REPEATS, duration, q0, v0, hold=FORCE_SAMPLE_S)
            _, walls_per_step = timed(mj, step, REPEATS, duration, q0, v0)
            stable = True
        except ItdError:
            stable, walls = False, [float("inf")]
            walls_nstep = walls_per_step = walls
        pos = out.tool_in_world[:, :3, 3] if stable else None
        rows["mujoco"].append(
            {
                "integrator": integrator,
                "step_s": step,
                "solref_s": factor * step,
                "solref_factor": factor,
                "stable": stable,
                "cpu_per_sim_s": float(np.median(walls)) / duration,
                "cpu_per_sim_s_min": float(np.min(walls)) / duration,
                "cpu_per_sim_s_nstep": float(np.median(walls_nstep)) / duration,
                "cpu_per_sim_s_per_step": float(np.median(walls_per_step)) / duration,
                "closure_residual_m": float(out.closure_residual.max()) if stable else float("inf"),
                "error_vs_reference_m": error(pos, out.time) if stable else float("inf"),
                "error_vs_mujoco_converged_m": error(pos, out.time, converged_pos)
                if stable
                else float("inf"),
            }
        )

    def pick(candidates, target=ACCURACY_TARGET_M):
        """The cheapest run whose trajectory and closure errors are both within ``target``."""
        ok = [
            r
            for r in candidates
            if r["error_vs_reference_m"] <= target and r["closure_residual_m"] <= target
        ]
        if ok:
            return min(ok, key=lambda r: r["cpu_per_sim_s"])
        return min(candidates, key=lambda r: r["error_vs_reference_m"])

    def interleaved(p, m, repeats=INTERLEAVED_REPEATS):
        """The two picked runs (ours: ``Plant.run``; MuJoCo: ``rollout``) timed alternately,
        one repeat each in turn: [s per simulated s] of each repeat, ours and MuJoCo's, CPU
        then wall."""
        config = PlantConfig(
            step=p["step_s"],
            method=p["method"],
            projection_tol=p["projection_tol_m"],
            formulation=p["formulation"],
        )
        plant = Plant(robot, config)
        mj = mujoco_plant(m["integrator"], m["step_s"], m["solref_factor"])
        ours_w, mj_w, ours_wall, mj_wall = [], [], [], []
        for _ in range(repeats):
            w0 = time.perf_counter()
            ours_w += timed(plant, p["step_s"], 1, duration, q0, v0)[1]
            w1 = time.perf_counter()
            mj_w += native(mj, m["step_s"], 1)[1]
            ours_wall.append(w1 - w0)
            mj_wall.append(time.perf_counter() - w1)
        return [np.array(x) / duration for x in (ours_w, mj_w, ours_wall, mj_wall)]

    best = {name: pick(r) for name, r in rows.items()}
    by_accuracy = {}
    levels = []
    for target in (1e-8, 1e-9, 1e-10, 1e-11):
        p, m = pick(rows["pinocchio"], target), pick(rows["mujoco"], target)
        reached = all(
            r["error_vs_reference_m"] <= target and r["closure_residual_m"] <= target
            for r in (p, m)
        )
        by_accuracy[f"{target:g}"] = {
            "pinocchio_method": p["method"],
            "pinocchio_formulation": p["formulation"],
            "pinocchio_step_s": p["step_s"],
            "pinocchio_projection_tol_m": p["projection_tol_m"],
            "mujoco_integrator": m["integrator"],
            "mujoco_step_s": m["step_s"],
            "mujoco_solref_s": m["solref_s"],
            "ratio_cpu_per_sim_s": p["cpu_per_sim_s"] / m["cpu_per_sim_s"],
            "both_reach_target": reached,
        }
        if target in ACCURACY_LEVELS_M:
            floor, floor_min = core_only(
                p["method"], p["step_s"], p["projection_tol_m"], p["formulation"]
            )
            ours_w, mj_w, ours_wall, mj_wall = interleaved(p, m)
            levels.append(
                {
                    "target_m": target,
                    "timing": f"interleaved, {INTERLEAVED_REPEATS} repeats each",
                    "ours_s_per_sim_s": float(np.median(ours_w)),
                    "ours_s_per_sim_s_min": float(np.min(ours_w)),
                    "ours_step_s": p["step_s"],
                    "ours_method": p["method"],
                    "ours_formulation": p["formulation"],
                    "ours_projection_tol_m": p["projection_tol_m"],
                    "mujoco_s_per_sim_s": float(np.median(mj_w)),
                    "mujoco_s_per_sim_s_min": float(np.min(mj_w)),
                    "mujoco_step_s": m["step_s"],
                    "mujoco_solref_s": m["solref_s"],
                    "mujoco_integrator": m["integrator"],
                    "ratio": float(np.median(ours_w) / np.median(mj_w)),
                    "ratio_of_minima": float(np.min(ours_w) / np.min(mj_w)),
                    "ours_wall_s_per_sim_s": float(np.median(ours_wall)),
                    "mujoco_wall_s_per_sim_s": float(np.median(mj_wall)),
                    "ratio_wall": float(np.median(ours_wall) / np.median(mj_wall)),
                    "ratio_in_ladder": p["cpu_per_sim_s"] / m["cpu_per_sim_s"],
                    "mujoco_s_per_sim_s_nstep": m["cpu_per_sim_s_nstep"],
                    "ratio_nstep_in_ladder": p["cpu_per_sim_s"] / m["cpu_per_sim_s_nstep"],
                    "ratio_goal": 0.5 if target == 1e-9 else 1.0,
                    "both_reach_target": reached,
                    "ours_core_only_s_per_sim_s": floor,
                    "ours_core_only_s_per_sim_s_min": floor_min,
                    "ratio_core_only": floor / float(np.median(mj_w)),
                }
            )
    return {
        "pinocchio": best["pinocchio"],
        "mujoco": best["mujoco"],
        "ratio_cpu_per_sim_s": best["pinocchio"]["cpu_per_sim_s"] / best["mujoco"]["cpu_per_sim_s"],
        "accuracy_levels": levels,
        "reference_check": reference_check,
        "repeats": REPEATS,
        "ladder": rows,
        "by_accuracy_m": by_accuracy,
        "settings": {
            "duration_s": duration,
            "accuracy_target_m": ACCURACY_TARGET_M,
            "reference": "our own (compiled) Pinocchio plant, RK4, step 2.5e-5 s: a "
            "self-convergence error for ours; MuJoCo's error also holds the two models' small "
            "differences (reference_check: its distance to half the step, and to the Python "
            "backend at half the step over the first 20 ms)",
            "mujoco": f"integrator RK4 at steps {[f'{h:.3g}' for h in MUJOCO_STEPS_S]} s "
            f"with connect solref=(k*timestep, 1) for k in {SOLREF_FACTORS}, and the "
            f"first-order Euler and implicitfast at {MUJOCO_FIRST_ORDER} (k = 2; k = 1 blows "
            "up); the "
            "cheapest run within each accuracy level is chosen; solimp=(0.9999, 0.9999, "
            "0.001, 0.5, 2), Newton solver, tolerance 1e-14 (1e-10 measured no cheaper), "
            "contacts off; forces via motor ctrl: mujoco.rollout on forces precomputed per "
            "step (the timing compared), beside MujocoPlant.run with ctrl once per 1 ms hold "
            "and mj_step(nstep) (cpu_per_sim_s_nstep) and the per-step Python harness "
            "(cpu_per_sim_s_per_step); MuJoCo's error also against its own converged run "
            f"(RK4 at {MUJOCO_CONVERGED[0]:g} s, solref {MUJOCO_CONVERGED[1]:g} steps)",
            "pinocchio": "compiled core (itd_pin._core): Runge-Kutta-Munthe-Kaas "
            f"{OURS_METHODS} at steps {OURS_STEPS_S} s, each stage's dynamics by "
            f"{OURS_FORMULATIONS}, projection onto the closures "
            f"after every step whose gap exceeds tol in {OURS_PROJECTION_TOLS_M} m; "
            "Plant.simulate with a Python force callback per step",
            "timing": "process CPU time (time.process_time) per simulated second: median (and "
            f"minimum) of {REPEATS} repeats, one process; the accuracy "
            f"levels' two runs re-timed alternately, {INTERLEAVED_REPEATS} repeats each",
        },
        **provenance(load_before, mujoco=__import__("mujoco").__version__),
    }


def _scheme(method: str, formulation: str | None) -> str:
    """Our scheme as the tables name it: the method, and ``reduced`` where the stages use the
    reduced formulation (a result without the key ran ``constraintDynamics``)."""
    return method if formulation in (None, "constraint_dynamics") else f"{method} {formulation}"


def doc_tables(res: dict) -> str:
    """The cost tables docs/PLANT.md quotes (tests/simulation/test_plant_method.py holds the doc
    to the committed JSON): the accuracy levels, our ladder, MuJoCo's most accurate solref per
    step."""

    def g(x: float) -> str:
        return f"{x:.2g}" if np.isfinite(x) else "unstable"

    lines = [
        "| accuracy | ours | MuJoCo | ratio (medians; minima; wall) | goal | core alone |",
        "|---|---|---|---|---|---|",
    ]
    for lv in res["accuracy_levels"]:
        met = lv["both_reach_target"] and lv["ratio"] <= lv["ratio_goal"]
        lines.append(
            f"| {lv['target_m']:g} m | {lv['ours_s_per_sim_s']:.3f} s/s "
            f"({_scheme(lv['ours_method'], lv.get('ours_formulation'))}, "
            f"{lv['ours_step_s'] * 1e3:g} ms, tol {lv['ours_projection_tol_m']:g} m) | "
            f"{lv['mujoco_s_per_sim_s']:.3f} s/s ({lv['mujoco_integrator']}, "
            f"{lv['mujoco_step_s'] * 1e3:.3g} ms, solref {lv['mujoco_solref_s'] * 1e3:.3g} ms) | "
            f"{lv['ratio']:.2f}; {lv['ratio_of_minima']:.2f}; {lv['ratio_wall']:.2f} | "
            f"≤ {lv['ratio_goal']:g}: "
            f"{'met' if met else 'not met'} | {lv['ours_core_only_s_per_sim_s']:.3f} s/s, "
            f"{lv['ratio_core_only']:.2f} |"
        )
    lines += [
        "",
        "| plant | step | CPU per simulated s | tool error vs reference | vs MuJoCo converged "
        "| closure gap |",
        "|---|---|---|---|---|---|",
    ]
    for r in res["ladder"]["pinocchio"]:
        lines.append(
            f"| ours, {_scheme(r['method'], r.get('formulation'))}, "
            f"tol {r['projection_tol_m']:g} m | {r['step_s'] * 1e3:g} ms | "
            f"{r['cpu_per_sim_s']:.3f} s | {g(r['error_vs_reference_m'])} m | — | "
            f"{g(r['closure_residual_m'])} m |"
        )
    steps = sorted({r["step_s"] for r in res["ladder"]["mujoco"]}, reverse=True)
    for name in ("RK4", "Euler", "implicitfast"):
        for step in steps:
            runs = [
                r
                for r in res["ladder"]["mujoco"]
                if r["integrator"] == name and r["step_s"] == step and r["stable"]
            ]
            if not runs:
                continue
            r = min(runs, key=lambda r: max(r["error_vs_reference_m"], r["closure_residual_m"]))
            lines.append(
                f"| MuJoCo, {name}, solref {r['solref_s'] * 1e3:.3g} ms | {step * 1e3:.3g} ms | "
                f"{r['cpu_per_sim_s']:.3f} s (nstep {r['cpu_per_sim_s_nstep']:.3f}, per "
                f"step {r['cpu_per_sim_s_per_step']:.3f}) | {g(r['error_vs_reference_m'])} m | "
                f"{g(r['error_vs_mujoco_converged_m'])} m | {g(r['closure_residual_m'])} m |"
            )
    fine = res["by_accuracy_m"]["1e-10"]
    rc = res["reference_check"]
    lines += [
        "",
        f"MuJoCo's converged run ({rc['mujoco_converged']}): "
        f"{rc['mujoco_converged_vs_ours_m']:.2g} m from our reference (the two models' "
        f"difference), {rc['mujoco_converged_vs_double_step_m']:.2g} m from the same at twice "
        "its step.",
        "",
        f"At 1e-10 m: ratio {fine['ratio_cpu_per_sim_s']:.2f} "
        f"(ours {_scheme(fine['pinocchio_method'], fine.get('pinocchio_formulation'))} "
        f"at {fine['pinocchio_step_s'] * 1e3:g} ms, MuJoCo {fine['mujoco_integrator']} at "
        f"{fine['mujoco_step_s'] * 1e3:.3g} ms"
        + ("" if fine["both_reach_target"] else "; not both reach it")
        + ").",
    ]
    return "\n".join(lines)


def _label(row: dict) -> str:
    """One ladder row's settings, as printed."""
    if "method" in row:
        return (
            f"{_scheme(row['method'], row.get('formulation'))} step {row['step_s']:.1e} s "
            f"tol {row['projection_tol_m']:.0e} m"
        )
    return f"{row['integrator']:12s} step {row['step_s']:.2e} s solref {row['solref_s']:.2e} s" + (
        "" if row["stable"] else " (unstable)"
    )


def main(argv: list[str] | None = None) -> int:
    cli = parser(__doc__, quick="shorter run")
    cli.add_argument(
        "--doc-tables",
        metavar="JSON",
        help="print docs/PLANT.md's cost tables from a results JSON and exit",
    )
    args = cli.parse_args(argv)
    if args.doc_tables:
        import json

        print(doc_tables(json.loads(Path(args.doc_tables).read_text(encoding="utf-8"))))
        return 0
    res = run(args.quick)
    for name in ("pinocchio", "mujoco"):
        print(f"{name}:")
        for r in res["ladder"][name]:
            print(
                f"  {_label(r)}: {r['cpu_per_sim_s']:7.3f} s per simulated s "
                f"(min {r['cpu_per_sim_s_min']:.3f}), error {r['error_vs_reference_m']:.2e} m, "
                f"closure {r['closure_residual_m']:.1e} m"
                + (
                    f", vs MuJoCo converged {r['error_vs_mujoco_converged_m']:.2e} m, nstep "
                    f"{r['cpu_per_sim_s_nstep']:.3f}, per step {r['cpu_per_sim_s_per_step']:.3f}"
                    if name == "mujoco"
                    else ""
                )
            )
    for lv in res["accuracy_levels"]:
        met = "met" if lv["both_reach_target"] and lv["ratio"] <= lv["ratio_goal"] else "NOT met"
        print(
            f"at {lv['target_m']:g} m: ours {lv['ours_s_per_sim_s']:.3f} s/s "
            f"({_scheme(lv['ours_method'], lv.get('ours_formulation'))}, "
            f"step {lv['ours_step_s']:g}, tol {lv['ours_projection_tol_m']:g}), mujoco "
            f"{lv['mujoco_s_per_sim_s']:.3f} s/s ({lv['mujoco_integrator']}, step "
            f"{lv['mujoco_step_s']:.3g}, solref {lv['mujoco_solref_s']:.3g}); ratio "
            f"{lv['ratio']:.2f} of medians, {lv['ratio_of_minima']:.2f} of minima "
            f"(goal <= {lv['ratio_goal']}): {met}"
        )
    rc = res["reference_check"]
    print(
        f"reference ({rc['reference']}): {rc['vs_compiled_half_step_m']:.1e} m from half its "
        f"step, {rc['vs_python_backend_half_step_m']:.1e} m from the Python backend at half "
        f"its step ({rc['python_backend_span_s']:g} s)"
    )
    p, m = res["pinocchio"], res["mujoco"]
    print(
        f"at <= {ACCURACY_TARGET_M:g} m: pinocchio {p['method']} step {p['step_s']:g} s, "
        f"mujoco step {m['step_s']:g} s; "
        f"cost ratio pinocchio/mujoco = {res['ratio_cpu_per_sim_s']:.2f} (goal <= "
        f"{0.5 if ACCURACY_TARGET_M == 1e-9 else 1.0})"
    )
    for target, r in res["by_accuracy_m"].items():
        note = "" if r["both_reach_target"] else " (not both reached: best of each ladder)"
        print(f"  accuracy {target} m: ratio {r['ratio_cpu_per_sim_s']:.2f}{note}")
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
