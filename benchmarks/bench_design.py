"""Cost of one design evaluation (itd_pin.design.evaluate), per family, what dominates it, a
2000-evaluation search and its Dask scaling.

Usage: ``python benchmarks/bench_design.py [--json PATH] [--repeat N] [--budget N] [--quick]``

Times :func:`itd_pin.design.evaluate` of each family's default design against the default
:class:`~itd_pin.design.target.Target` (every criterion: the robot built from its URDF, 17
workspace samples with IK, conditioning and clearances, the loop's frequency response at the
band's and the load's tones, the batched inverse dynamics over the 2 s design load at 250 Hz,
the side load), one core (BLAS threads pinned to one before numpy loads), after one warm-up
evaluation, in wall-clock and in the process's CPU time (the goal is judged on the CPU time:
on a shared machine the wall clock also counts the waits). Each timed call evaluates a design
not built before: the ITD II's built models, which :mod:`itd_pin.robots.itd2._built` keeps
for robots of equal parameters, are forgotten before it (a search's new designs find none;
kept, the default's repeats skip the URDF, the model and the home configuration). Beside it
the median CPU time of :data:`RANDOM_DESIGNS` designs drawn in the box (what a search's
evaluations cost). Then each stage of the evaluation alone (wall clock, median of the same
repeats) and a cProfile of one ITD II evaluation: the functions with the largest cumulative
and own time, which say what dominates.

Then the search (:func:`itd_pin.design.search`, NSGA-II, seed 0) of the ``itd-hexapod`` box
against ``Target()`` with a budget of 2000 evaluations on a local Dask cluster of 2 worker
processes (one thread each), in wall-clock time from the call (the cluster started before it:
its start is reported beside; the workers' first imports fall inside the run). And the Dask
scaling: the same designs (the run's first generations' size: :data:`SCALING_DESIGNS` points
drawn uniformly in the box, seeded) evaluated in blocks the way the search maps a generation
(:func:`itd_pin.design.search.generation_blocks` of a population of 100), on a local
cluster of 1 worker (one task a generation: ``map_jobs`` runs it in the calling process, as
the search does), then of 2, each warmed up first (imports, the design load, one
evaluation on every worker): the ratio of the two wall times.

Goals (issue 25): one evaluation <= 50 ms on one core; a 2000-evaluation run <= 2 min on
this 2-core machine; two Dask workers >= 1.7x one. ``--quick`` (the test suite's check)
runs 1 repeat per family, a 40-evaluation search and 16 designs for the scaling, and judges
no goal (exit 0); a full run exits 1 when a goal is missed.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import cProfile  # noqa: E402
import pstats  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from itd_pin import design  # noqa: E402
from itd_pin.design import criteria  # noqa: E402
from itd_pin.design import search as search_mod  # noqa: E402
from itd_pin.design._side_load import side_load  # noqa: E402
from itd_pin.design._workspace import sample_workspace  # noqa: E402
from itd_pin.experiments.executor import map_jobs  # noqa: E402
from itd_pin.robots.itd2 import _built  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread  # noqa: E402

GOAL_S = 0.050
PROFILE_TOP = 12
SEARCH_FAMILY = "itd-hexapod"
SEARCH_BUDGET = 2000
SEARCH_WORKERS = 2
SEARCH_GOAL_S = 120.0
SCALING_DESIGNS = 200
SCALING_POPULATION = 100
SCALING_GOAL = 1.7
RANDOM_DESIGNS = 20
"""Designs drawn in each family's box whose evaluations are timed beside the default's."""


def _timed(fn, repeat: int, clock=time.perf_counter) -> list[float]:
    """``repeat`` times of ``fn()``, each of a design not built before: the ITD II's built
    models kept across robots of equal parameters (:mod:`itd_pin.robots.itd2._built`) are
    forgotten before each call, as a search's every new design finds none."""
    out = []
    for _ in range(repeat):
        _built.clear()
        t0 = clock()
        fn()
        out.append(clock() - t0)
    return out


def _random_designs(fam, target, n: int) -> dict:
    """CPU time [s] of :func:`design.evaluate` of ``n`` designs drawn uniformly in the box
    (seeded), each evaluated once: what a search's evaluations cost, beside the default's. A
    design refused before its criteria (its robot cannot be built: ``Evaluation.error``,
    a fraction of a millisecond) is left out of the sample and counted in ``refused``."""
    lo, hi = fam.bounds()
    X = lo + (hi - lo) * np.random.default_rng(1).uniform(size=(n, lo.size))
    out, refused = [], 0
    for x in X:
        t0 = time.process_time()
        ev = design.evaluate(fam, x, target)
        cpu = time.process_time() - t0
        if ev.error is not None:
            refused += 1
        else:
            out.append(cpu)
    if not out:  # every design refused: nothing timed
        return {"median": float("nan"), "min": float("nan"), "repeats": 0, "refused": refused}
    return spread(out, refused=refused)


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
    _built.clear()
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


@contextmanager
def _cluster(workers: int):
    """The local Dask cluster of ``workers`` single-threaded processes a search starts
    (:func:`itd_pin.design.search.executor`: its nanny environment included), as ``(client,
    how long it took to start [s])``; closed on exit."""
    t0 = time.perf_counter()
    with search_mod.executor(None, workers) as client:
        client.wait_for_workers(workers)
        yield client, time.perf_counter() - t0


def _warm_up(client, fam, target) -> None:
    """Every worker imports the toolkit, builds the design load and evaluates the default."""

    def one():
        from itd_pin import design as d

        d.evaluate(fam, fam.default(), target)

    client.run(one)


def _search_run(budget: int, workers: int) -> dict:
    """The wall time of ``design.search`` of :data:`SEARCH_FAMILY` on a fresh local cluster."""
    fam, target = design.family(SEARCH_FAMILY), criteria.Target()
    with _cluster(workers) as (client, start_s):
        t0 = time.perf_counter()
        result = search_mod.search(fam, target, budget=budget, seed=0, scheduler=client)
        wall = time.perf_counter() - t0
    evaluated = len(result.evaluations)
    return {
        "family": SEARCH_FAMILY,
        "budget": budget,
        "seed": 0,
        "population": result.settings["population"],
        "generations": result.generations,
        "evaluated": evaluated,
        "feasible": int(sum(e.constraints_met for e in result.evaluations)),
        "pareto": len(result.pareto),
        "workers": workers,
        "tasks_per_generation": search_mod.generation_tasks(workers, result.settings["population"]),
        "cluster_start_s": start_s,
        "wall_s": wall,
        "evaluations_per_s": evaluated / wall,
        "goal_s": SEARCH_GOAL_S,
        "goal_met": bool(wall <= SEARCH_GOAL_S),
    }


def _dask_scaling(n_designs: int) -> dict:
    """The same designs evaluated on 1 worker and on 2 (module docstring)."""
    fam, target = design.family(SEARCH_FAMILY), criteria.Target()
    lo, hi = fam.bounds()
    X = lo + (hi - lo) * np.random.default_rng(0).uniform(size=(n_designs, lo.size))
    job = search_mod._BatchJob(search_mod._evaluate_designs, (fam, target))
    out = {"family": SEARCH_FAMILY, "designs": n_designs, "population": SCALING_POPULATION}
    results = {}
    for workers in (1, 2):
        with _cluster(workers) as (client, _):
            _warm_up(client, fam, target)
            tasks = search_mod.generation_tasks(workers, min(SCALING_POPULATION, n_designs))
            t0 = time.perf_counter()
            got = []
            for g in range(0, n_designs, SCALING_POPULATION):  # generation by generation
                blocks = search_mod.generation_blocks(X[g : g + SCALING_POPULATION], workers)
                got.extend(map_jobs(job, blocks, client, label="bench_design.scaling"))
            results[workers] = time.perf_counter() - t0
            F = np.vstack([r[0] for r in got])
        out[f"workers_{workers}"] = {"tasks_per_generation": tasks, "wall_s": results[workers]}
        if workers == 1:
            F1 = F
        elif not np.array_equal(F, F1):
            raise AssertionError("the 2-worker evaluations differ from the 1-worker ones")
    ratio = results[1] / results[2]
    return {**out, "ratio": ratio, "goal_ratio": SCALING_GOAL,
            "goal_met": bool(ratio >= SCALING_GOAL)}  # fmt: skip


def run(
    repeat: int = 5,
    budget: int = SEARCH_BUDGET,
    scaling: int = SCALING_DESIGNS,
    random_designs: int = RANDOM_DESIGNS,
) -> dict:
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
            "random_designs_cpu_s": _random_designs(fam, target, random_designs),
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
        "search_run": _search_run(budget, SEARCH_WORKERS),
        "dask_scaling": _dask_scaling(scaling),
        **provenance(load_before),
    }


_FAMILY_NAMES = {"itd-hexapod": "the ITD II family", "gough-stewart": "the Gough–Stewart",
                 "delta": "the Delta"}  # fmt: skip


def speed_bullet(res: dict) -> str:
    """docs/DESIGN.md's speed bullet from a results JSON (``--doc-bullet``; the test holds the
    document to the committed JSON): the goals, each figure, the largest stages."""
    fams = res["families"]
    ms = {k: f["evaluation_cpu_s"]["median"] * 1e3 for k, f in fams.items()}
    rnd = {k: f["random_designs_cpu_s"]["median"] * 1e3 for k, f in fams.items()}
    missed = [_FAMILY_NAMES.get(k, k) for k, v in ms.items() if v > res["goal_s"] * 1e3]
    missed = ", ".join(missed)[::-1].replace(" ,", " dna ", 1)[::-1]
    run_, sc = res["search_run"], res["dask_scaling"]
    met = [res["goal_met"], run_["goal_met"], sc["goal_met"]]
    lead = ("All three speed goals are met" if all(met)
            else f"{('One', 'Two', 'All')[2 - sum(met)]} of the three speed goals "
            f"{'is' if sum(met) == 2 else 'are'} missed")  # fmt: skip
    load = res["load_average"]
    lo = min(load["before"]["1min"], load["after"]["1min"])
    hi = max(load["before"]["1min"], load["after"]["1min"])
    per = ", ".join(
        f"{v:.0f} ms on {_FAMILY_NAMES.get(k, k)} ({rnd[k]:.0f} ms over random designs)"
        for k, v in ms.items()
    )
    per = per[::-1].replace(" ,", " dna ", 1)[::-1]  # "a, b and c"
    kinds = ("load_inverse_dynamics", "loop_frequency_response", "build_member")
    stages = {k: [f["stages_s"][k]["median"] * 1e3 for f in fams.values()] for k in kinds}
    words = {"load_inverse_dynamics": "the load's inverse dynamics",
             "loop_frequency_response": "the loop's linearisation and frequency response",
             "build_member": "the member built"}  # fmt: skip
    largest = "; ".join(f"{words[k]} {min(v):.0f}–{max(v):.0f} ms" for k, v in stages.items())
    goal = (f"goal ≤ {res['goal_s'] * 1e3:.0f} ms: "
            + ("met" if res["goal_met"] else f"missed on {missed}"))  # fmt: skip
    return (
        f"* {lead} (`OPENBLAS_NUM_THREADS=1 python benchmarks/bench_design.py --json "
        f"benchmarks/results/bench_design.json`, the committed JSON: {res['date'][:10]} "
        f"{res['date'][11:16]} UTC, load {lo:.1f}–{hi:.1f}): one evaluation takes, in CPU "
        f"time, {per} "
        f"({goal}; the largest stages: {largest}); a {run_['budget']}-evaluation search of the "
        f"{run_['family']} family in {run_['wall_s']:.1f} s on {run_['workers']} workers (goal "
        f"≤ {run_['goal_s']:.0f} s: {'met' if run_['goal_met'] else 'missed'}); two Dask "
        f"workers {sc['ratio']:.2f}× one ({sc['designs']} designs, "
        f"{sc['workers_1']['wall_s']:.1f} s against {sc['workers_2']['wall_s']:.1f} s; goal ≥ "
        f"{sc['goal_ratio']}×: {'met' if sc['goal_met'] else 'missed'})."
    )


def main(argv=None) -> int:
    cli = parser(
        __doc__,
        quick="1 repeat, a 40-evaluation search, 16 designs for the scaling; no goal judged",
        json_default="benchmarks/results/bench_design.json",
    )
    cli.add_argument("--repeat", type=int, default=5)
    cli.add_argument("--budget", type=int, default=SEARCH_BUDGET, help="the search's budget")
    cli.add_argument(
        "--doc-bullet",
        metavar="JSON",
        help="print docs/DESIGN.md's speed bullet from a results JSON and exit (no run)",
    )
    args = cli.parse_args(argv)
    if args.doc_bullet:
        import json

        print(speed_bullet(json.loads(Path(args.doc_bullet).read_text(encoding="utf-8"))))
        return 0
    if args.quick:
        out = run(1, budget=40, scaling=16, random_designs=2)
    else:
        out = run(args.repeat, args.budget)
    for name, fam in out["families"].items():
        stages = ", ".join(f"{k} {v['median']:.3f}" for k, v in fam["stages_s"].items())
        wall, cpu = fam["evaluation_s"]["median"], fam["evaluation_cpu_s"]["median"]
        rnd = fam["random_designs_cpu_s"]
        print(
            f"{name}: evaluation median {wall:.3f} s wall, {cpu:.3f} s CPU; random designs "
            f"{rnd['median']:.3f} s CPU ({rnd['refused']} refused, not timed) ({stages})"
        )
    top = out["profile_itd_hexapod"]["by_own_time"][:5]
    print("dominant (itd-hexapod, own time):", "; ".join(
        f"{r['function']} {r['tottime_s']:.3f} s" for r in top))  # fmt: skip
    run_, sc = out["search_run"], out["dask_scaling"]
    print(
        f"search: {run_['evaluated']} evaluations of {run_['family']} in {run_['wall_s']:.1f} s "
        f"on {run_['workers']} workers ({run_['evaluations_per_s']:.1f}/s; cluster start "
        f"{run_['cluster_start_s']:.1f} s)"
    )
    print(
        f"dask: {sc['designs']} designs in {sc['workers_1']['wall_s']:.2f} s on 1 worker, "
        f"{sc['workers_2']['wall_s']:.2f} s on 2: {sc['ratio']:.2f}x"
    )
    goals = {
        f"one evaluation <= {GOAL_S * 1e3:.0f} ms": out["goal_met"],
        f"{SEARCH_BUDGET} evaluations <= {SEARCH_GOAL_S:.0f} s": run_["goal_met"],
        f"2 workers >= {SCALING_GOAL}x 1": sc["goal_met"],
    }
    for what, met in goals.items():
        print(
            f"goal {what}: {'not judged (--quick)' if args.quick else 'met' if met else 'MISSED'}"
        )
    finish(out, args.json)
    return 0 if args.quick or all(goals.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
