"""Timing of the kinematics: closed form (batched) vs the Pinocchio closure solve.

Usage: ``python benchmarks/bench_kinematics.py [--json PATH] [--quick]``

Prints a table and writes JSON with the versions and the machine. Absolute
times on shared 2-core machines are noisy: read the ratios, which are timed in
the same run (Pinocchio's RNEA on example-robot-data's UR5 is the scale
reference).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from itd_pin import BodyState, Robot, load_closed_loop_model
from itd_pin.model.examples import example_robot_urdf

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, median_us, parser, provenance


def _random_states(robot: Robot, n: int, seed: int = 0) -> tuple[BodyState, BodyState]:
    rng = np.random.default_rng(seed)
    poses = robot.workspace_poses(n_interior=max(n - 64, 0), seed=seed)[-n:]
    tool = BodyState(poses, rng.normal(size=(n, 6)) * 0.1, rng.normal(size=(n, 6)))
    base = BodyState(
        np.broadcast_to(np.eye(4), (n, 4, 4)).copy(),
        rng.normal(size=(n, 6)) * 0.1,
        rng.normal(size=(n, 6)),
    )
    return tool, base


def run(quick: bool = False) -> dict:
    robot = Robot.itd2()
    load_before = load_average()
    repeat = 3 if quick else 7
    sizes = [1, 1000, 10_000] if quick else [1, 1000, 100_000]
    closed_form = {}
    for n in sizes:
        tool, base = _random_states(robot, n)
        number = max(1, 20_000 // n) if not quick else max(1, 2000 // n)
        per_call = median_us(lambda t=tool, b=base: robot.slider_kinematics(t, b), number, repeat)
        closed_form[str(n)] = per_call / n
    tool1, base1 = _random_states(robot, 1)
    t0, b0 = tool1[0], base1[0]
    single = median_us(lambda: robot.slider_kinematics(t0, b0), 200 if quick else 2000, repeat)
    state_us = median_us(lambda: robot.state(t0, b0), 20 if quick else 200, repeat)
    forces_us = median_us(lambda: robot.closed_loop_forces(t0, b0), 20 if quick else 200, repeat)

    ur5 = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None).model
    ur5_data = ur5.createData()
    q, v, a = pin.randomConfiguration(ur5), np.ones(ur5.nv), np.ones(ur5.nv)
    rnea_us = median_us(lambda: pin.rnea(ur5, ur5_data, q, v, a), 2000 if quick else 20000, repeat)
    return {
        "closed_form": {
            "single_call_us": single,
            "batch_us_per_sample": closed_form,
        },
        "pinocchio_state_completion": {"single_call_us": state_us},
        "pinocchio_closed_loop_forces": {"single_call_us": forces_us},
        "reference": {"ur5_rnea_us": rnea_us},
        "ratios": {
            "closed_form_single_over_ur5_rnea": single / rnea_us,
            "state_completion_over_closed_form_single": state_us / single,
        },
        "settings": {"quick": quick, "repeat": repeat, "statistic": "median"},
        **provenance(load_before),
    }


def main(argv: list[str] | None = None) -> int:
    args = parser(__doc__, quick="fewer repeats, smaller batches").parse_args(argv)
    res = run(args.quick)
    cf = res["closed_form"]
    print("closed form, eqs. (1)-(17):")
    print(f"  single call              {cf['single_call_us']:10.1f} us")
    for n, us in cf["batch_us_per_sample"].items():
        print(f"  batch N={n:<8}         {us:10.3f} us/sample")
    print(
        f"Pinocchio state completion {res['pinocchio_state_completion']['single_call_us']:10.1f} us"
    )
    clid = res["pinocchio_closed_loop_forces"]["single_call_us"]
    print(f"Pinocchio closed-loop ID   {clid:10.1f} us")
    print(f"UR5 RNEA (scale reference) {res['reference']['ur5_rnea_us']:10.2f} us")
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
