"""Cost of the linearised frequency response, against one nonlinear simulated point.

Usage: ``python benchmarks/bench_frequency.py [--json PATH] [--repeat N]``

Times :func:`itd_pin.analysis.frequency_responses` for 200 frequencies, all six
base axes and two controllers (PD, PD + closed-form feed-forward) at the home
pose, one core (BLAS threads pinned to one before numpy loads), after one warm-up
call (Numba compilation, model loading). The peer in the same run: one point of
the same curve by ``simulate()`` (one axis, one frequency, 0.3 s settling plus
whole periods, 1 ms plant step). Goal (issue 15): the curve in <= 2 s.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from itd_pin import Robot  # noqa: E402
from itd_pin.analysis import frequency_responses  # noqa: E402
from itd_pin.analysis.verification import SMALL_AMPLITUDE, simulated_transfer  # noqa: E402
from itd_pin.control.controller import ControllerConfig  # noqa: E402
from itd_pin.simulation.plant import PlantConfig  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread  # noqa: E402

GOAL_S = 2.0


def run(repeat: int = 7) -> dict:
    robot = Robot.itd2()
    load_before = load_average()
    home = robot.params.tool_home_in_base
    freqs = np.geomspace(0.1, 50.0, 200)
    cfgs = [ControllerConfig(feedforward="none"), ControllerConfig(feedforward="closed_form")]
    frequency_responses(robot, home, cfgs, freqs)  # warm-up
    curve = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        frequency_responses(robot, home, cfgs, freqs)
        curve.append(time.perf_counter() - t0)
    plant = PlantConfig(step=1e-3)
    sim = []
    for _ in range(max(3, repeat // 2)):
        t0 = time.perf_counter()
        simulated_transfer(robot, "x", SMALL_AMPLITUDE["x"], 12.0, cfgs[1], 1e-3, plant)
        sim.append(time.perf_counter() - t0)
    med = float(np.median(curve))
    return {
        "benchmark": "frequency_response",
        "threads": 1,
        "case": "200 frequencies (0.1-50 Hz) x 6 axes x 2 controllers, home pose, delay 1 ms",
        "repeats": repeat,
        "curve_s": spread(curve, all=curve),
        "peer_one_simulated_point_s": spread(
            sim, case="simulate(): x, 12 Hz, 0.1 mm, PD+FF, 0.3 s + 3 periods, 1 ms plant step"
        ),
        "curve_over_one_point": med / float(np.median(sim)),
        "goal_s": GOAL_S,
        "goal_met": med <= GOAL_S,
        **provenance(load_before),
    }


def main(argv=None) -> int:
    cli = parser(__doc__, json_default="benchmarks/results/bench_frequency.json")
    cli.add_argument("--repeat", type=int, default=7)
    args = cli.parse_args(argv)
    out = run(args.repeat)
    c, p = out["curve_s"], out["peer_one_simulated_point_s"]
    print(
        f"curve (200 f x 6 axes x 2 controllers): median {c['median']:.3f} s, min {c['min']:.3f} s"
        f" (goal <= {GOAL_S} s: {'met' if out['goal_met'] else 'MISSED'}); one simulated point: "
        f"median {p['median']:.3f} s; ratio {out['curve_over_one_point']:.2f}"
    )
    finish(out, args.json)
    return 0 if out["goal_met"] else 1


if __name__ == "__main__":
    sys.exit(main())
