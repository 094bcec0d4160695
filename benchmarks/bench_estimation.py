"""Cost of the base-state estimator per controller tick (issue 16 target: <= 30 us).

Usage: ``python benchmarks/bench_estimation.py [--json PATH] [--quick]``

The filter (``itd_pin.estimation.BaseStateFilter.run``) runs over a
pre-recorded run of hand motion (tremor + drift): a tactical IMU at 1 kHz
(the controller rate) and a 100 Hz tracker at 10 ms latency (so every frame
re-propagates 10 IMU samples), and once without tracker frames (propagation
only). Each configuration is timed ``repeat`` times; the JSON gives the median
and the minimum of the cost per tick (the whole run's time over its ticks:
propagation, corrections, re-propagation and the output stage together).
Peers in the same run, for the machine's speed: a 6x6 ``np.linalg.solve``, an
``F @ P @ F.T`` at the error state's size (24 since issue 23: the scale factors and the
misalignment estimated; 15 before) and ``np.cross`` (the per-step numpy costs the issue
quotes). Timed in the process's CPU time (``time.process_time``): the shared machine's
wall time is mostly the wait for a core.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from itd_pin import motion
from itd_pin.control.sensors import Imu, OpticalTracker
from itd_pin.estimation import BaseStateFilter
from itd_pin.estimation._propagation import N_ERROR

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, median_us, parser, provenance, spread

TARGET_US = 30.0


def _per_tick(filt, samples, frames, ticks, start, repeat: int) -> dict:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        filt.run(samples, frames, ticks, start, np.random.default_rng(0))
        times.append((time.process_time() - t0) / ticks.shape[0] * 1e6)
    return spread(times, "_us", repeats_us=times)


def run(quick: bool = False) -> dict:
    duration = 1.0 if quick else 3.0
    repeat = 3 if quick else 7
    load_before = load_average()
    hand = motion.tremor(seed=0) + motion.drift(seed=1)
    imu = Imu.tactical()
    tracker = OpticalTracker(rate=100.0, latency=10e-3)
    rng = np.random.default_rng(0)
    samples = imu.measure(hand, duration, rng)
    frames = tracker.measure(hand, duration, imu.period, rng)
    ticks = np.arange(round(duration * 1e3) + 1) * 1e-3
    start = hand.state(0.0)
    filt = BaseStateFilter(imu, tracker)
    full = _per_tick(filt, samples, frames, ticks, start, repeat)
    none = type(frames)(
        frames.time[:1], frames.arrival[:1] + 2 * duration, frames.pose[:1], frames.valid[:1]
    )
    prop = _per_tick(filt, samples, none, ticks, start, repeat)
    a6 = np.eye(6) + 0.1
    b6 = np.ones(6)
    f15 = np.eye(N_ERROR) + 0.01
    p15 = np.eye(N_ERROR)
    u, v = np.ones(3), np.arange(3.0)
    peers = {
        "solve_6x6_us": median_us(lambda: np.linalg.solve(a6, b6), 2000, 5, time.process_time),
        "fpft_us": median_us(lambda: f15 @ p15 @ f15.T, 2000, 5, time.process_time),
        "fpft_size": N_ERROR,
        "cross_us": median_us(lambda: np.cross(u, v), 2000, 5, time.process_time),
    }
    return {
        "estimator_per_tick": full,
        "propagation_only_per_tick": prop,
        "peers": peers,
        "ratios": {
            "per_tick_over_solve_6x6": full["median_us"] / peers["solve_6x6_us"],
            "per_tick_over_fpft": full["median_us"] / peers["fpft_us"],
        },
        "target_us": TARGET_US,
        "meets_target_median": full["median_us"] <= TARGET_US,
        "settings": {
            "quick": quick,
            "duration_s": duration,
            "ticks": int(ticks.shape[0]),
            "imu": "tactical, 1 kHz",
            "tracker": "100 Hz, 10 ms latency, 1 % dropout",
            "frames_used": int(frames.valid.sum()),
            "repeat": repeat,
        },
        **provenance(load_before),
    }


def main(argv: list[str] | None = None) -> int:
    args = parser(__doc__, quick="shorter run, fewer repeats").parse_args(argv)
    res = run(args.quick)
    full, prop = res["estimator_per_tick"], res["propagation_only_per_tick"]
    print(
        f"estimator per tick   median {full['median_us']:7.1f} us, min {full['min_us']:7.1f} us"
        f" (target {TARGET_US:g} us)"
    )
    print(f"propagation only     median {prop['median_us']:7.1f} us, min {prop['min_us']:7.1f} us")
    for k, v in res["peers"].items():
        if k.endswith("_us"):
            print(f"peer {k:18s} {v:7.2f} us")
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
