"""Inverse-dynamics timing: closed form (batched) and Pinocchio closed-loop RNEA per call.

Usage: ``python benchmarks/bench_dynamics.py [--json PATH] [--quick]``

Medians and minima of repeated runs; the UR5 RNEA from example-robot-data is
timed in the same run as a scale reference (absolute times on shared machines
are noisy; the load average is recorded). Also reports how far the distributed
strut model is from the lumped one. The closed form runs in the compiled kernel
(``src/itd2/closed_form.cpp``); batches of at least ``PARALLEL_THRESHOLD`` use every
core, and the 1e5 batch is also timed on one thread.
Targets (issue 12, 2-core machine): closed form <= 0.35 us/sample in a batch of
1e5 with both cores, <= 10 us per single call, the 1000-sample batch as fast per
sample as the 1e5 one on one thread (the small-batch path is the batched
kernel: no per-batch overhead left); Pinocchio closed-loop ID
(``actuator_forces(..., "pinocchio_lumped")``, tool and base motion in) <= 40 us.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from itd_pin import BodyState, Robot, load_closed_loop_model
from itd_pin.model.examples import example_robot_urdf
from itd_pin.robots.itd2 import _fast

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, stats_us

TARGETS = {
    "closed_form_batch_1e5_us_per_sample": 0.35,
    "closed_form_single_call_us": 10.0,
    "closed_form_batch_1000_over_1e5_one_thread": 1.1,
    "pinocchio_single_call_us": 40.0,
}


def states(robot: Robot, n: int, seed: int = 0) -> tuple[BodyState, BodyState]:
    """n random states: tool in the workspace, moving and rotating base."""
    rng = np.random.default_rng(seed)
    poses = robot.workspace_poses(n_interior=n, seed=seed)[64:]
    tool = BodyState(poses, rng.normal(size=(n, 6)) * 0.05, rng.normal(size=(n, 6)))
    base = BodyState(
        np.broadcast_to(np.eye(4), (n, 4, 4)).copy(),
        rng.normal(size=(n, 6)) * [0.1, 0.1, 0.1, 1, 1, 1],
        rng.normal(size=(n, 6)) * [5, 5, 5, 20, 20, 20],
    )
    return tool, base


def run(quick: bool = False) -> dict:
    robot = Robot.itd2()
    repeat = 3 if quick else 7
    load_before = load_average()
    sizes = (1, 1000, 100_000)
    batch = {}
    for n in sizes:
        tool, base = states(robot, n)
        number = max(1, (2_000 if quick else 20_000) // n)
        stats = stats_us(lambda t=tool, b=base: robot.actuator_forces(t, b), number, repeat)
        batch[str(n)] = {k: (x / n if k != "repeats" else x) for k, x in stats.items()}
    tool, base = states(robot, 100_000)
    _fast.set_threads(1)
    try:
        stats = stats_us(lambda: robot.actuator_forces(tool, base), 1, repeat)
    finally:
        _fast.set_threads(None)
    one_thread = {k: (x / 100_000 if k != "repeats" else x) for k, x in stats.items()}
    tool1, base1 = states(robot, 1)
    t0, b0 = tool1[0], base1[0]
    single = stats_us(lambda: robot.actuator_forces(t0, b0), 200 if quick else 2000, repeat)
    pin_us = {}
    for strut_model in ("lumped", "distributed"):
        name = f"pinocchio_{strut_model}"
        robot.actuator_forces(t0, b0, name)  # build the model outside the timing
        pin_us[name] = stats_us(
            lambda m=name: robot.actuator_forces(t0, b0, m), 50 if quick else 500, repeat
        )
    ur5 = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None).model
    ur5_data = ur5.createData()
    q, v, a = pin.randomConfiguration(ur5), np.ones(ur5.nv), np.ones(ur5.nv)
    rnea = stats_us(lambda: pin.rnea(ur5, ur5_data, q, v, a), 2000 if quick else 20000, repeat)
    rnea_us = rnea["median_us"]

    # model fidelity: distributed minus lumped force over the sample
    tool, base = states(robot, 20 if quick else 200, seed=1)
    lumped = robot.actuator_forces(tool, base, "pinocchio_lumped").total
    distributed = robot.actuator_forces(tool, base, "pinocchio_distributed").total
    closed = robot.actuator_forces(tool, base, "closed_form").total
    measured = {
        "closed_form_batch_1e5_us_per_sample": batch["100000"]["median_us"],
        "closed_form_single_call_us": single["median_us"],
        "closed_form_batch_1000_over_1e5_one_thread": batch["1000"]["median_us"]
        / one_thread["median_us"],
        "pinocchio_single_call_us": pin_us["pinocchio_lumped"]["median_us"],
    }
    return {
        "closed_form": {
            "single_call_us": single["median_us"],
            "single_call": single,
            "batch_us_per_sample": {n: r["median_us"] for n, r in batch.items()},
            "batch_per_sample": batch,
            "batch_1e5_one_thread_per_sample": one_thread,
            "threads": _fast.threads(),
            "parallel_threshold": _fast.PARALLEL_THRESHOLD,
        },
        "pinocchio_lumped": {
            "single_call_us": pin_us["pinocchio_lumped"]["median_us"],
            "single_call": pin_us["pinocchio_lumped"],
        },
        "pinocchio_distributed": {
            "single_call_us": pin_us["pinocchio_distributed"]["median_us"],
            "single_call": pin_us["pinocchio_distributed"],
        },
        "reference": {"ur5_rnea_us": rnea_us, "ur5_rnea": rnea},
        "ratios_to_ur5_rnea": {
            "closed_form_single": single["median_us"] / rnea_us,
            "pinocchio_lumped": pin_us["pinocchio_lumped"]["median_us"] / rnea_us,
        },
        "targets": {
            k: {"target": TARGETS[k], "measured": measured[k], "met": measured[k] <= TARGETS[k]}
            for k in TARGETS
        },
        "fidelity": {
            "n_states": int(lumped.shape[0]),
            "closed_form_vs_pinocchio_lumped_max_abs_N": float(np.abs(closed - lumped).max()),
            "distributed_minus_lumped_rms_N": float(np.sqrt(np.mean((distributed - lumped) ** 2))),
            "distributed_minus_lumped_max_abs_N": float(np.abs(distributed - lumped).max()),
            "lumped_force_rms_N": float(np.sqrt(np.mean(lumped**2))),
        },
        "settings": {"quick": quick, "repeat": repeat, "statistic": "median and minimum"},
        **provenance(load_before),
    }


def main(argv: list[str] | None = None) -> int:
    args = parser(__doc__, quick="fewer repeats").parse_args(argv)
    res = run(args.quick)
    cf = res["closed_form"]
    print(f"closed form single call        {cf['single_call_us']:9.1f} us")
    for n, us in cf["batch_us_per_sample"].items():
        print(f"closed form batch N={n:<7}     {us:9.3f} us/sample")
    print(
        "closed form batch N=100000, 1 thread "
        f"{cf['batch_1e5_one_thread_per_sample']['median_us']:.3f} us/sample "
        f"({cf['threads']} threads above {cf['parallel_threshold']} samples)"
    )
    for name in ("pinocchio_lumped", "pinocchio_distributed"):
        print(f"{name:<30} {res[name]['single_call_us']:9.1f} us per call")
    print(f"UR5 RNEA (reference)           {res['reference']['ur5_rnea_us']:9.2f} us")
    for k, t in res["targets"].items():
        status = "met" if t["met"] else "NOT met"
        print(f"target {k}: {t['measured']:.3f} vs {t['target']} -> {status}")
    f = res["fidelity"]
    print(
        f"distributed - lumped: rms {f['distributed_minus_lumped_rms_N']:.3e} N, "
        f"max {f['distributed_minus_lumped_max_abs_N']:.3e} N "
        f"(lumped force rms {f['lumped_force_rms_N']:.3e} N, {f['n_states']} states)"
    )
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
