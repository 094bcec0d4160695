"""Cost of one design evaluation (itd_pin.design.evaluate), per family, and what dominates it.

Usage: ``python benchmarks/bench_design.py [--json PATH] [--repeat N]``

Times :func:`itd_pin.design.evaluate` of each family's default design against the default
:class:`~itd_pin.design.target.Target` (every criterion: the robot built from its URDF, 17
workspace samples with IK, conditioning and clearances, the loop's frequency response at the
band's and the load's tones, the batched inverse dynamics over the 2 s design load at 250 Hz,
the side load), one core (BLAS threads pinned to one before numpy loads), after one warm-up
evaluation, in wall-clock and in the process's CPU time (the goal is judged on the CPU time:
on a shared machine the wall clock also counts the waits). Then each stage of the evaluation
alone (wall clock, median of the same repeats) and a cProfile of one ITD II evaluation: the
functions with the largest cumulative and own time, which say what dominates. Goal
(issue 25): one evaluation <= 50 ms on one core.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import cProfile  # noqa: E402
import pstats  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from itd_pin import design  # noqa: E402
from itd_pin.design import criteria  # noqa: E402
from itd_pin.design._side_load import side_load  # noqa: E402
from itd_pin.design._workspace import sample_workspace  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread  # noqa: E402

GOAL_S = 0.050
PROFILE_TOP = 12


def _timed(fn, repeat: int, clock=time.perf_counter) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = clock()
        fn()
        out.append(clock() - t0)
    return out


def _stages(fam, target, repeat: int) -> dict:
    """Each stage of one evaluation alone [s]: the member built, the workspace samples, the
    loop's criteria, the load's peaks, the side load."""
    x = fam.default()
    member = fam.member(x)
    return {
        "build_member": spread(_timed(lambda: fam.member(x), repeat)),
        "workspace_samples": spread(_timed(lambda: sample_workspace(member, target), repeat)),
        "loop_frequency_response": spread(
            _timed(lambda: criteria._loop_criteria(member, target), repeat)
        ),
        "load_inverse_dynamics": spread(
            _timed(lambda: criteria._load_criteria(member, target), repeat)
        ),
        "side_load": spread(_timed(lambda: side_load(member), repeat)),
    }


def _profile(fam, target) -> dict:
    """The functions with the largest cumulative and the largest own time in one evaluation
    (cProfile)."""
    prof = cProfile.Profile()
    prof.enable()
    design.evaluate(fam, fam.default(), target)
    prof.disable()
    stats = pstats.Stats(prof)
    rows = []
    for (path, line, name), (_, calls, tottime, cumtime, _) in stats.stats.items():
        rows.append(
            {
                "function": f"{Path(path).name}:{line}({name})",
                "calls": calls,
                "tottime_s": tottime,
                "cumtime_s": cumtime,
            }
        )
    rows = [r for r in rows if "bench_design" not in r["function"]]
    return {
        "by_cumulative": sorted(rows, key=lambda r: -r["cumtime_s"])[:PROFILE_TOP],
        "by_own_time": sorted(rows, key=lambda r: -r["tottime_s"])[:PROFILE_TOP],
    }


def run(repeat: int = 5) -> dict:
    load_before = load_average()
    target = criteria.Target()
    families = {}
    for name in design.FAMILIES:
        fam = design.family(name)
        design.evaluate(fam, fam.default(), target)  # warm-up
        one = lambda fam=fam: design.evaluate(fam, fam.default(), target)  # noqa: E731
        runs = _timed(one, repeat)
        cpu = _timed(one, repeat, time.process_time)
        families[name] = {
            "evaluation_s": spread(runs, all=runs),
            "evaluation_cpu_s": spread(cpu, all=cpu),
            "stages_s": _stages(fam, target, repeat),
        }
    medians = [f["evaluation_cpu_s"]["median"] for f in families.values()]
    return {
        "benchmark": "design_evaluation",
        "threads": 1,
        "case": "evaluate(family, family.default(), Target()): every criterion, ideal sensing",
        "repeats": repeat,
        "families": families,
        "profile_itd_hexapod": _profile(design.family("itd-hexapod"), target),
        "goal_s": GOAL_S,
        "goal_on": "evaluation_cpu_s (the process's CPU time: the machine is shared)",
        "goal_met": bool(max(medians) <= GOAL_S),
        **provenance(load_before),
    }


def main(argv=None) -> int:
    cli = parser(__doc__, json_default="benchmarks/results/bench_design.json")
    cli.add_argument("--repeat", type=int, default=5)
    args = cli.parse_args(argv)
    out = run(args.repeat)
    for name, fam in out["families"].items():
        stages = ", ".join(f"{k} {v['median']:.3f}" for k, v in fam["stages_s"].items())
        wall, cpu = fam["evaluation_s"]["median"], fam["evaluation_cpu_s"]["median"]
        print(f"{name}: evaluation median {wall:.3f} s wall, {cpu:.3f} s CPU ({stages})")
    top = out["profile_itd_hexapod"]["by_own_time"][:5]
    print("dominant (itd-hexapod, own time):", "; ".join(
        f"{r['function']} {r['tottime_s']:.3f} s" for r in top))  # fmt: skip
    print(f"goal <= {GOAL_S * 1e3:.0f} ms: {'met' if out['goal_met'] else 'MISSED'}")
    finish(out, args.json)
    return 0 if out["goal_met"] else 1


if __name__ == "__main__":
    sys.exit(main())
