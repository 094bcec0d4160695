"""Plant cost and accuracy: our Pinocchio plant against MuJoCo on the MJCF export, same run.

Usage: ``python benchmarks/bench_plant.py [--json PATH] [--quick]``

Both plants get the same initial state and the same actuator-force history
(static holding forces plus sines, held over 1 ms samples as the controller
does) on a fixed, tilted base. The reference is
our own compiled plant at a fine step (RK4, 25 us; its distance to half that
step and to the Python backend at half that step is reported). For each plant
a ladder of steps is timed (MuJoCo: RK4, solref swept over 1, 2 and 4 steps);
the comparison picks, per accuracy level, the cheapest run whose tool-position
and closure errors are within it, so that the cost ratio compares equal
accuracy. Goals (issue 12): our wall time per simulated second <= 0.5x
MuJoCo's at 1e-9 m and <= 1.0x at 1e-8 m. The forces change every 1 ms (the
controller's hold), so neither plant can take a larger step than 1 ms here.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from itd_pin import BodyState, Robot, motion
from itd_pin._bench import format_load, load_average, machine, utc_now
from itd_pin._io import write_json_atomic
from itd_pin.exceptions import ItdError
from itd_pin.simulation.mujoco_plant import MujocoPlant
from itd_pin.simulation.plant import Plant, PlantConfig
from itd_pin.summary import versions

ACCURACY_TARGET_M = 1e-9
FORCE_SAMPLE_S = 1e-3
ACCURACY_LEVELS_M = (1e-8, 1e-9)
SOLREF_FACTORS = (1.0, 2.0, 4.0)
"""MuJoCo's loop-closure time constant as multiples of its step (its accuracy knob)."""
REPEATS = 5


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

    def ours(step, repeats=1, backend="compiled", span=duration):
        plant = Plant(robot, PlantConfig(step=step, backend=backend))
        q0, v0 = plant.initial_state(tool0, base.state(0.0))
        every = max(1, round(0.01 / step))
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = plant.simulate(base, lambda t, q, v: forces(t), span, q0, v0, record_every=every)
            walls.append(time.perf_counter() - t0)
        return res.tool_in_world[:, :3, 3], res.time, walls, res.max_closure_residual(), (q0, v0)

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

    def error(pos, times):
        # compare at the reference's recorded instants (both record every 10 ms)
        common = np.intersect1d(np.round(times, 9), np.round(ref_t, 9))
        a = pos[np.isin(np.round(times, 9), common)]
        b = ref_pos[np.isin(np.round(ref_t, 9), common)]
        return float(np.abs(a - b).max())

    rows = {"pinocchio": [], "mujoco": []}
    for step in (1e-3, 5e-4, 2e-4, 1e-4):
        pos, times, walls, closure, _ = ours(step, REPEATS)
        rows["pinocchio"].append(
            {
                "step_s": step,
                "wall_per_sim_s": float(np.median(walls)) / duration,
                "wall_per_sim_s_min": float(np.min(walls)) / duration,
                "closure_residual_m": closure,
                "error_vs_reference_m": error(pos, times),
            }
        )
    for step in (1e-3, 5e-4, 2e-4, 1e-4, 5e-5):
        for factor in SOLREF_FACTORS:
            mj = MujocoPlant(
                robot.chain(), root_in_world=base_pose, timestep=step, solref=(factor * step, 1.0)
            )
            walls = []
            try:  # MuJoCo's plant raises when its state blows up (unstable settings)
                for _ in range(REPEATS):
                    mj.set_state(q0, v0)
                    t0 = time.perf_counter()
                    out = mj.simulate(forces, duration, record_every=max(1, round(0.01 / step)))
                    walls.append(time.perf_counter() - t0)
                stable = True
            except ItdError:
                stable, walls = False, walls or [float("inf")]
            rows["mujoco"].append(
                {
                    "step_s": step,
                    "solref_s": factor * step,
                    "wall_per_sim_s": float(np.median(walls)) / duration,
                    "wall_per_sim_s_min": float(np.min(walls)) / duration,
                    "closure_residual_m": float(out.closure_residual.max())
                    if stable
                    else float("inf"),
                    "error_vs_reference_m": error(out.tool_in_world[:, :3, 3], out.time)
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
            return min(ok, key=lambda r: r["wall_per_sim_s"])
        return min(candidates, key=lambda r: r["error_vs_reference_m"])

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
            "pinocchio_step_s": p["step_s"],
            "mujoco_step_s": m["step_s"],
            "mujoco_solref_s": m["solref_s"],
            "ratio_wall_per_sim_s": p["wall_per_sim_s"] / m["wall_per_sim_s"],
            "both_reach_target": reached,
        }
        if target in ACCURACY_LEVELS_M:
            levels.append(
                {
                    "target_m": target,
                    "ours_s_per_sim_s": p["wall_per_sim_s"],
                    "ours_s_per_sim_s_min": p["wall_per_sim_s_min"],
                    "ours_step_s": p["step_s"],
                    "mujoco_s_per_sim_s": m["wall_per_sim_s"],
                    "mujoco_s_per_sim_s_min": m["wall_per_sim_s_min"],
                    "mujoco_step_s": m["step_s"],
                    "mujoco_solref_s": m["solref_s"],
                    "ratio": p["wall_per_sim_s"] / m["wall_per_sim_s"],
                    "ratio_of_minima": p["wall_per_sim_s_min"] / m["wall_per_sim_s_min"],
                    "ratio_goal": 0.5 if target == 1e-9 else 1.0,
                    "both_reach_target": reached,
                }
            )
    return {
        "pinocchio": best["pinocchio"],
        "mujoco": best["mujoco"],
        "ratio_wall_per_sim_s": best["pinocchio"]["wall_per_sim_s"]
        / best["mujoco"]["wall_per_sim_s"],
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
            "mujoco": "RK4, connect solref=(k*timestep, 1) for k in "
            f"{SOLREF_FACTORS} (the cheapest run within each accuracy level is chosen), "
            "solimp=(0.9999, 0.9999, 0.001, 0.5, 2), Newton solver, tolerance 1e-14, "
            "contacts off; forces via motor ctrl from Python",
            "pinocchio": "compiled core (itd_pin._core): RK4 + projection onto the closures "
            "every step (tol 1e-12 m)",
            "timing": f"median (and minimum) of {REPEATS} repeats, one process",
        },
        "load_average": {"before": load_before, "after": load_average()},
        "machine": machine(),
        "versions": {**versions(), "mujoco": __import__("mujoco").__version__},
        "date": utc_now(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="write the results as JSON")
    parser.add_argument("--quick", action="store_true", help="shorter run")
    args = parser.parse_args(argv)
    res = run(args.quick)
    for name in ("pinocchio", "mujoco"):
        print(f"{name}:")
        for r in res["ladder"][name]:
            solref = f" solref {r['solref_s']:.1e} s" if "solref_s" in r else ""
            print(
                f"  step {r['step_s']:.1e} s{solref}: {r['wall_per_sim_s']:7.3f} s per simulated s "
                f"(min {r['wall_per_sim_s_min']:.3f}), error {r['error_vs_reference_m']:.2e} m, "
                f"closure {r['closure_residual_m']:.1e} m"
            )
    for lv in res["accuracy_levels"]:
        met = "met" if lv["both_reach_target"] and lv["ratio"] <= lv["ratio_goal"] else "NOT met"
        print(
            f"at {lv['target_m']:g} m: ours {lv['ours_s_per_sim_s']:.3f} s/s (step "
            f"{lv['ours_step_s']:g}), mujoco {lv['mujoco_s_per_sim_s']:.3f} s/s (step "
            f"{lv['mujoco_step_s']:g}, solref {lv['mujoco_solref_s']:g}); ratio "
            f"{lv['ratio']:.2f} of medians, {lv['ratio_of_minima']:.2f} of minima "
            f"(goal <= {lv['ratio_goal']}): {met}"
        )
    rc = res["reference_check"]
    print(
        f"reference ({rc['reference']}): {rc['vs_compiled_half_step_m']:.1e} m from half its "
        f"step, {rc['vs_python_backend_half_step_m']:.1e} m from the Python backend at half "
        f"its step ({rc['python_backend_span_s']:g} s)"
    )
    print(format_load(res["load_average"]))
    p, m = res["pinocchio"], res["mujoco"]
    print(
        f"at <= {ACCURACY_TARGET_M:g} m: pinocchio step {p['step_s']:g} s, "
        f"mujoco step {m['step_s']:g} s; "
        f"cost ratio pinocchio/mujoco = {res['ratio_wall_per_sim_s']:.2f} (goal <= 1.0)"
    )
    for target, r in res["by_accuracy_m"].items():
        note = "" if r["both_reach_target"] else " (not both reached: best of each ladder)"
        print(f"  accuracy {target} m: ratio {r['ratio_wall_per_sim_s']:.2f}{note}")
    if args.json:
        print(f"wrote {write_json_atomic(args.json, res)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
