"""Inverse-dynamics timing: closed form (batched) and Pinocchio closed-loop RNEA per call.

Usage: ``python benchmarks/bench_dynamics.py [--json PATH] [--quick]``

Medians of repeated runs; the UR5 RNEA from example-robot-data is timed in the
same run as a scale reference (absolute times on shared machines are noisy).
Also reports how far the distributed strut model is from the lumped one.
Targets (issue 3, 2-core machine): closed form <= 0.5 us/sample in a batch of
1e5 and <= 20 us per single call; Pinocchio closed-loop ID <= 40 us per call.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pinocchio as pin

from itd_pin import BodyState, Robot, load_closed_loop_model
from itd_pin._bench import machine, median_us, utc_now
from itd_pin._io import write_json_atomic
from itd_pin.model.examples import example_robot_urdf
from itd_pin.summary import versions

TARGETS = {
    "closed_form_batch_1e5_us_per_sample": 0.5,
    "closed_form_single_call_us": 20.0,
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
    sizes = (1, 1000, 100_000)
    batch = {}
    for n in sizes:
        tool, base = states(robot, n)
        number = max(1, (2_000 if quick else 20_000) // n)
        batch[str(n)] = (
            median_us(lambda t=tool, b=base: robot.actuator_forces(t, b), number, repeat) / n
        )
    tool1, base1 = states(robot, 1)
    t0, b0 = tool1[0], base1[0]
    single = median_us(lambda: robot.actuator_forces(t0, b0), 200 if quick else 2000, repeat)
    pin_us = {}
    for strut_model in ("lumped", "distributed"):
        name = f"pinocchio_{strut_model}"
        robot.actuator_forces(t0, b0, name)  # build the model outside the timing
        pin_us[name] = median_us(
            lambda m=name: robot.actuator_forces(t0, b0, m), 50 if quick else 500, repeat
        )
    ur5 = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None).model
    ur5_data = ur5.createData()
    q, v, a = pin.randomConfiguration(ur5), np.ones(ur5.nv), np.ones(ur5.nv)
    rnea_us = median_us(lambda: pin.rnea(ur5, ur5_data, q, v, a), 2000 if quick else 20000, repeat)

    # model fidelity: distributed minus lumped force over the sample
    tool, base = states(robot, 20 if quick else 200, seed=1)
    lumped = robot.actuator_forces(tool, base, "pinocchio_lumped").total
    distributed = robot.actuator_forces(tool, base, "pinocchio_distributed").total
    closed = robot.actuator_forces(tool, base, "closed_form").total
    measured = {
        "closed_form_batch_1e5_us_per_sample": batch["100000"],
        "closed_form_single_call_us": single,
        "pinocchio_single_call_us": pin_us["pinocchio_lumped"],
    }
    return {
        "closed_form": {"single_call_us": single, "batch_us_per_sample": batch},
        "pinocchio_lumped": {"single_call_us": pin_us["pinocchio_lumped"]},
        "pinocchio_distributed": {"single_call_us": pin_us["pinocchio_distributed"]},
        "reference": {"ur5_rnea_us": rnea_us},
        "ratios_to_ur5_rnea": {
            "closed_form_single": single / rnea_us,
            "pinocchio_lumped": pin_us["pinocchio_lumped"] / rnea_us,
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
        "settings": {"quick": quick, "repeat": repeat, "statistic": "median"},
        "machine": machine(),
        "versions": versions(),
        "date": utc_now(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="write the results as JSON")
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args(argv)
    res = run(args.quick)
    cf = res["closed_form"]
    print(f"closed form single call        {cf['single_call_us']:9.1f} us")
    for n, us in cf["batch_us_per_sample"].items():
        print(f"closed form batch N={n:<7}     {us:9.3f} us/sample")
    for name in ("pinocchio_lumped", "pinocchio_distributed"):
        print(f"{name:<30} {res[name]['single_call_us']:9.1f} us per call")
    print(f"UR5 RNEA (reference)           {res['reference']['ur5_rnea_us']:9.2f} us")
    for k, t in res["targets"].items():
        status = "met" if t["met"] else "NOT met"
        print(f"target {k}: {t['measured']:.2f} vs {t['target']} -> {status}")
    f = res["fidelity"]
    print(
        f"distributed - lumped: rms {f['distributed_minus_lumped_rms_N']:.3e} N, "
        f"max {f['distributed_minus_lumped_max_abs_N']:.3e} N "
        f"(lumped force rms {f['lumped_force_rms_N']:.3e} N, {f['n_states']} states)"
    )
    if args.json:
        print(f"wrote {write_json_atomic(args.json, res)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
