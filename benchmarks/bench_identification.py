"""Identification timing: a 20 s, 1 kHz recording identified on one core.

Usage: ``python benchmarks/bench_identification.py [--json PATH] [--quick]``

The recording: the designer's excitation (1 Hz, 5 harmonics) on the ITD II with
masses +20 % and friction, encoder and force noise (``itd_pin.experiments.identification``).
Timed: :func:`itd_pin.identification.identify.identify` end to end — filtering,
differentiation, decimation to 100 Hz, forward states from the slider positions,
the closed-chain regressor, the essential-parameter WLS and the physically
consistent fit — with the structural base parameters computed beforehand (once
per robot). BLAS threads are pinned to one (``OMP_NUM_THREADS=1`` before numpy
loads) and the process to one CPU where the OS allows. The peer, timed in the same
run on the same decimated samples: Pinocchio's closed-loop inverse dynamics
(``Robot.closed_loop_forces``, RNEA + closure solve) — what evaluating the model
once costs without the regressor. Target (issue 17): <= 10 s.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys
import time
from pathlib import Path

import numpy as np

from itd_pin import Robot

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread

TARGET_S = 10.0


def run(quick: bool = False) -> dict:
    from itd_pin.experiments import identification as ex
    from itd_pin.identification.identify import identify, structural_base_parameters
    from itd_pin.identification.regressor import ClosedChainRegressor
    from itd_pin.robots.itd2.excitation import design_excitation
    from itd_pin.state import BodyState

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    duration = 4.0 if quick else 20.0
    repeat = 2 if quick else 5
    load_before = load_average()
    robot = Robot.itd2()
    reg = ClosedChainRegressor.for_robot(robot)
    q_home = robot.configuration(robot.params.tool_home_in_base)
    base = structural_base_parameters(reg, q_home)
    exc = design_excitation(robot, reg, base, maxiter=0, **ex.DESIGN)
    true, friction = ex.heavier(robot.params, 1.2), ex.plant_friction()
    rec, _ = ex.record(robot, true, friction, exc.motion, duration, seed=0)
    times = []
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = identify(rec, reg, q_home, base=base)
        times.append(time.perf_counter() - t0)
    # peer: Pinocchio closed-loop ID at the same (decimated) sample times along the excitation
    t_dec = rec.time[:: max(1, round(0.01 / np.median(np.diff(rec.time))))]
    tools = [exc.motion.state(float(t)) for t in t_dec]
    rest = BodyState.at_rest(np.eye(4))
    peer = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for s in tools:
            robot.closed_loop_forces(s, rest, check_limits=False)
        peer.append(time.perf_counter() - t0)
    med = float(np.median(times))
    return {
        "benchmark": "identification",
        "recording": {
            "duration_s": duration,
            "rate_hz": 1.0 / float(np.median(np.diff(rec.time))),
            "samples": int(rec.time.size),
        },
        "identify_s": spread(times),
        "peer_closed_loop_id_same_samples_s": spread(peer, samples=len(tools)),
        "ratio_identify_to_peer": med / float(np.median(peer)),
        "n_samples_used": result.n_samples,
        "condition_number": result.condition_number,
        "target_s": TARGET_S,
        "meets_target": bool(med <= TARGET_S) if not quick else None,
        "quick": quick,
        "one_core": {
            "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
            "affinity": sorted(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else None,
        },
        **provenance(load_before),
    }


def main(argv=None) -> int:
    cli = parser(
        __doc__,
        quick="4 s recording, 2 repeats",
        json_default="benchmarks/results/identification.json",
    )
    args = cli.parse_args(argv)
    res = run(args.quick)
    print(
        f"identify {res['recording']['duration_s']:g} s at {res['recording']['rate_hz']:.0f} Hz: "
        f"median {res['identify_s']['median']:.2f} s (min {res['identify_s']['min']:.2f} s, "
        f"target {TARGET_S:g} s); peer (closed-loop ID, same samples) "
        f"{res['peer_closed_loop_id_same_samples_s']['median']:.2f} s"
    )
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
