"""Cost of one design evaluation (itd_pin.design.evaluate), per family, what dominates it, a
2000-evaluation search and its Dask scaling.

Usage: ``python benchmarks/bench_design.py [--json PATH] [--repeat N] [--budget N] [--quick]
[--scaling-variant lean|dask-defaults|equal-blocks|caller-peer] [--doc-bullet JSON]``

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
drawn uniformly in the box, seeded), generation by generation (:data:`SCALING_POPULATION`
designs each), split as the search splits a generation
(:func:`itd_pin.design.search.generation_blocks`), on 1 worker and on 2. One worker is a
search's best on one core: one block a generation, evaluated in the process (``map_jobs``
runs a single job there: no task, no Dask), here a plain spawned process (fresh, as the Dask
workers are; the calling process holds the cluster's scheduler and nannies: the
``caller-peer`` variant evaluates there instead). Two workers are the local cluster of
:func:`itd_pin.design.search.executor` (its settings, two single-threaded worker processes),
started once and kept. The peer and each worker evaluate the default and
:data:`SCALING_WARM_UP` other designs first. Then :data:`SCALING_REPEATS` repeats over the
designs; each generation is evaluated on 1 worker and on 2 one right after the other, the
order alternated over the repeats and the generations (:func:`_order`: repeat ``r``'s
generation ``g`` starts on 1 worker when ``r + g`` is even, so every generation is measured
in both orders), and every run's objectives must equal that generation's first. The speed-up
is judged on the **median over the pairs of this run of each pair's ratio** (the 1-worker
wall time over the 2-worker one): on a shared host the same evaluations' wall and CPU times
move within a minute, and a single pair may read far from the median. Written: every pair's
wall times and ratio, the ratios' median and range, their median by the pair's order
(``ratio_by_order``: one worker first, ``1-2``; two first, ``2-1``), each repeat's wall time
over all the designs on 1 and on 2 workers (median, minimum, all) and the ratio of their
minima (``ratio_of_minima``: the fastest repeat on 1 worker over the fastest on 2), and for
each run the calling process's CPU time (on 2 workers the client, the scheduler and the
nannies, which take theirs from the workers' two cores), the evaluating processes' CPU time
(the peer's; the workers') and the machine's idle core-seconds (``/proc/stat``: what the
generation's barrier and the dispatch leave unused).

``--scaling-variant V`` runs the scaling comparison alone (200 designs, 5 repeats; ``--quick``
16 designs twice), under ``V`` (:data:`SCALING_VARIANTS`): ``lean`` as the full run (what a
search runs), ``dask-defaults`` the cluster under Dask's default settings (no
:data:`~itd_pin.design.search.LOCAL_CLUSTER_CONFIG`), ``equal-blocks`` a generation in
:data:`EQUAL_BLOCKS` equal blocks (the split before factoring), ``caller-peer`` the 1-worker
runs in the calling process. Before the pairs it leaves the warmed cluster idle for
:data:`IDLE_PROBE_S` and writes the CPU time its processes took meanwhile (``idle_cluster``,
in % of a core). Written to ``benchmarks/results/bench_design_scaling_<V>.json`` (or
``--json``); no goal judged (exit 0).

Goals (issue 25): one evaluation <= 50 ms on one core; a 2000-evaluation run <= 2 min on
this 2-core machine; two Dask workers >= 1.7x one (on the run's median ratio). ``--quick``
(the test suite's check) runs 1 repeat per family, a 40-evaluation search and 16 designs
twice for the scaling, and judges no goal (exit 0); a full run exits 1 when a goal is
missed.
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
SCALING_REPEATS = 5
"""Repeats of the scaling comparison over its designs: each generation of each repeat one
pair of runs, on 1 worker and on 2."""
SCALING_WARM_UP = 4
"""Designs (not the measured ones) the 1-worker peer and every worker evaluate first."""
SCALING_GOAL = 1.7
SCALING_VARIANTS = {
    "lean": "what a search runs: the local cluster under LOCAL_CLUSTER_CONFIG, a generation "
    "split by generation_blocks (factoring), the 1-worker runs in a plain spawned process",
    "dask-defaults": "the local cluster under Dask's default settings (LOCAL_CLUSTER_CONFIG "
    "empty; NANNY_UNSET still applied), otherwise lean",
    "equal-blocks": "a generation on 2 workers split in 10 equal blocks (the split before "
    "factoring, 5 tasks a worker), otherwise lean",
    "caller-peer": "the 1-worker runs in the calling process (which holds the cluster's "
    "scheduler and nannies) instead of a spawned one, otherwise lean",
}
"""``--scaling-variant``: what each variant of the scaling comparison changes."""
EQUAL_BLOCKS = 10
"""The ``equal-blocks`` variant's blocks a generation on 2 workers."""
IDLE_PROBE_S = 10.0
"""[s] how long the scaling's cluster is left idle (after its warm-up) to measure the CPU
time its processes take doing nothing."""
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
def _cluster(workers: int, dask_defaults: bool = False):
    """The local Dask cluster of ``workers`` single-threaded processes a search starts
    (:func:`itd_pin.design.search.executor`: its nanny environment included), as ``(client,
    how long it took to start [s])``; closed on exit. ``dask_defaults``: made with
    :data:`~itd_pin.design.search.LOCAL_CLUSTER_CONFIG` emptied (Dask's default settings;
    the scaling's ``dask-defaults`` variant)."""
    saved = search_mod.LOCAL_CLUSTER_CONFIG
    if dask_defaults:
        search_mod.LOCAL_CLUSTER_CONFIG = {}
    try:
        t0 = time.perf_counter()
        with search_mod.executor(None, workers) as client:
            client.wait_for_workers(workers)
            yield client, time.perf_counter() - t0
    finally:
        search_mod.LOCAL_CLUSTER_CONFIG = saved


def _idle_probe(client, seconds: float = IDLE_PROBE_S) -> dict:
    """The CPU time the cluster's processes take over ``seconds`` of doing nothing, in % of
    a core: the calling process (the client, the scheduler and the nannies) and each
    worker."""
    before, cpu, t0 = client.run(time.process_time), time.process_time(), time.perf_counter()
    time.sleep(seconds)
    cpu, after = time.process_time() - cpu, client.run(time.process_time)
    wall = time.perf_counter() - t0
    workers = [100.0 * (after[k] - before[k]) / wall for k in sorted(before)]
    return {"seconds": wall, "calling_process_pct": 100.0 * cpu / wall,
            "workers_pct": workers, "total_pct": 100.0 * cpu / wall + sum(workers)}  # fmt: skip


def _warm_up(client, fam, target, X: np.ndarray) -> None:
    """Every worker of ``client`` (``None``: this process) imports the toolkit, builds the
    design load and evaluates the default and the designs ``X`` (not the measured ones)."""

    def one():
        from itd_pin import design as d

        d.evaluate(fam, fam.default(), target)
        for x in X:
            d.evaluate(fam, x, target)

    if client is None:
        one()
    else:
        client.run(one)


def _idle_core_s() -> float | None:
    """The machine's core-seconds idle so far (``/proc/stat``'s idle and iowait; ``None``
    where there is none)."""
    try:
        with open("/proc/stat", encoding="ascii") as f:
            fields = f.readline().split()[1:]
        return (int(fields[3]) + int(fields[4])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return None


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


def _one_worker_run(X: np.ndarray) -> tuple[np.ndarray, float, float]:
    """In the 1-worker peer's process: ``X`` evaluated generation by generation as a search
    on one worker does (:func:`itd_pin.design.search.generation_blocks` gives one block,
    evaluated in the process: no task, no Dask): ``(objectives, wall time, CPU time)``."""
    fam, target = design.family(SEARCH_FAMILY), criteria.Target()
    job = search_mod._BatchJob(search_mod._evaluate_designs, (fam, target))
    cpu, t0, got = time.process_time(), time.perf_counter(), []
    for g in range(0, len(X), SCALING_POPULATION):
        blocks = search_mod.generation_blocks(X[g : g + SCALING_POPULATION], 1)
        got.extend(map_jobs(job, blocks, "serial", label="bench_design.scaling"))
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu
    return np.vstack([r[0] for r in got]), wall, cpu


def _warm_peer(X: np.ndarray) -> None:
    """The 1-worker peer's warm-up: the default and the designs ``X`` evaluated."""
    fam, target = design.family(SEARCH_FAMILY), criteria.Target()
    _warm_up(None, fam, target, X)


def _blocks(X: np.ndarray, workers: int, variant: str) -> list[np.ndarray]:
    """A generation's blocks on ``workers`` workers as the search splits it
    (:func:`itd_pin.design.search.generation_blocks`), or in the ``equal-blocks`` variant
    :data:`EQUAL_BLOCKS` equal blocks on 2 workers and more."""
    if variant == "equal-blocks" and workers > 1:
        return [b for b in np.array_split(X, EQUAL_BLOCKS) if len(b)]
    return search_mod.generation_blocks(X, workers)


def _order(repeat: int, generation: int) -> tuple[int, int]:
    """Which run of a pair goes first: alternated over the repeats and the generations, so
    that every generation is measured in both orders (given 2 repeats or more) and a
    repeat's generations alternate."""
    return (1, 2) if (repeat + generation) % 2 == 0 else (2, 1)


def _scaling_run(
    peer, client, job, X: np.ndarray, workers: int, variant: str = "lean"
) -> tuple[np.ndarray, dict]:
    """``X`` evaluated generation by generation (:data:`SCALING_POPULATION` designs each) as
    a search on ``workers`` workers maps them (:func:`itd_pin.design.search.generation_blocks`):
    on 1, in the peer process ``peer`` (:func:`_one_worker_run`; its own wall and CPU time;
    ``None``: in this process, the ``caller-peer`` variant); on 2, through the cluster's
    ``client``, split as :func:`_blocks` for ``variant``. The objectives, and the run's wall
    time, the calling process's CPU time (on 2 workers the client, the scheduler and the
    nannies), the CPU time of the processes that evaluated (the workers; the peer) and the
    machine's idle core-seconds over the run."""
    spent = client.run(time.process_time) if workers > 1 else {}
    idle, cpu, t0 = _idle_core_s(), time.process_time(), time.perf_counter()
    if workers > 1:
        got = []
        for g in range(0, len(X), SCALING_POPULATION):
            blocks = _blocks(X[g : g + SCALING_POPULATION], workers, variant)
            got.extend(map_jobs(job, blocks, client, label="bench_design.scaling"))
        F, wall = np.vstack([r[0] for r in got]), time.perf_counter() - t0
    elif peer is None:
        F, wall, evaluating = _one_worker_run(X)
    else:
        F, wall, evaluating = peer.submit(_one_worker_run, X).result()
    cpu = time.process_time() - cpu
    idle = None if idle is None else _idle_core_s() - idle
    if workers > 1:
        after = client.run(time.process_time)
        evaluating = sum(after[k] - spent[k] for k in spent)
    record = {"wall_s": wall, "calling_process_cpu_s": cpu, "evaluating_cpu_s": evaluating,
              "idle_core_s": idle}  # fmt: skip
    return F, record


def _dask_scaling(
    n_designs: int, repeats: int = SCALING_REPEATS, variant: str = "lean", idle_s: float = 0.0
) -> dict:
    """The same designs evaluated on 1 worker and on 2, alternated (module docstring), under
    ``variant`` (:data:`SCALING_VARIANTS`); ``idle_s`` > 0: the cluster's idle CPU measured
    first (:func:`_idle_probe`)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    if variant not in SCALING_VARIANTS:
        raise ValueError(f"unknown scaling variant {variant!r}")
    fam, target = design.family(SEARCH_FAMILY), criteria.Target()
    lo, hi = fam.bounds()
    X = lo + (hi - lo) * np.random.default_rng(0).uniform(size=(n_designs, lo.size))
    warm = lo + (hi - lo) * np.random.default_rng(2).uniform(size=(SCALING_WARM_UP, lo.size))
    job = search_mod._BatchJob(search_mod._evaluate_designs, (fam, target))
    pairs, first, idle = [], {}, None
    spawn = multiprocessing.get_context("spawn")  # a fresh process, as the workers are
    caller = variant == "caller-peer"
    with (
        ProcessPoolExecutor(1, mp_context=spawn) as pool,
        _cluster(2, dask_defaults=variant == "dask-defaults") as (client, _),
    ):
        peer = None if caller else pool
        if caller:
            _warm_peer(warm)
        else:
            peer.submit(_warm_peer, warm).result()
        _warm_up(client, fam, target, warm)
        if idle_s > 0:
            idle = _idle_probe(client, idle_s)
        for rep in range(repeats):
            for g in range(0, n_designs, SCALING_POPULATION):
                Xg, gen = X[g : g + SCALING_POPULATION], g // SCALING_POPULATION
                order = _order(rep, gen)
                pair = {"repeat": rep, "generation": gen, "order": order}
                for workers in order:
                    F, pair[f"workers_{workers}"] = _scaling_run(
                        peer, client, job, Xg, workers, variant
                    )
                    if g not in first:
                        first[g] = F
                    elif not np.array_equal(F, first[g]):
                        raise AssertionError(
                            "the 2-worker evaluations differ from the 1-worker ones"
                        )
                pair["ratio"] = pair["workers_1"]["wall_s"] / pair["workers_2"]["wall_s"]
                pairs.append(pair)
    out = _scaling_summary(pairs, repeats, n_designs)
    tasks = len(_blocks(X[: min(SCALING_POPULATION, n_designs)], 2, variant))
    out["workers_2"]["tasks_per_generation"] = tasks
    out["variant"] = variant
    out["variant_is"] = SCALING_VARIANTS[variant]
    if idle is not None:
        out["idle_cluster"] = idle
    return out


def _scaling_summary(pairs: list[dict], repeats: int, n_designs: int) -> dict:
    """The scaling's results from its pairs of runs: the goal judged on the median of the
    pairs' ratios; each repeat's wall time over all the designs, on 1 and on 2 workers."""
    ratios = [p["ratio"] for p in pairs]

    def summary(workers: int) -> dict:
        walls = [sum(p[f"workers_{workers}"]["wall_s"] for p in pairs if p["repeat"] == r)
                 for r in range(repeats)]  # fmt: skip
        tasks = search_mod.generation_tasks(workers, min(SCALING_POPULATION, n_designs))
        return {"tasks_per_generation": tasks, "wall_s": spread(walls, all=walls)}

    ratio = float(np.median(ratios))
    by_order = {f"{a}-{b}": [p["ratio"] for p in pairs if tuple(p["order"]) == (a, b)]
                for a, b in ((1, 2), (2, 1))}  # fmt: skip
    w1, w2 = summary(1), summary(2)
    return {
        "family": SEARCH_FAMILY,
        "designs": n_designs,
        "population": SCALING_POPULATION,
        "repeats": repeats,
        "workers_1": w1,
        "workers_2": w2,
        "pairs": pairs,
        "ratios": ratios,
        "ratio": ratio,
        "ratio_min": float(min(ratios)),
        "ratio_max": float(max(ratios)),
        "ratio_by_order": {k: float(np.median(v)) if v else None for k, v in by_order.items()},
        "pairs_by_order": {k: len(v) for k, v in by_order.items()},
        "ratio_of_minima": w1["wall_s"]["min"] / w2["wall_s"]["min"],
        "ratio_of_minima_is": "the fastest repeat's wall time over all the designs on 1 "
        "worker over the fastest on 2 (each repeat's total over its generations)",
        "goal_ratio": SCALING_GOAL,
        "goal_on": "ratio: the median over the pairs of this run (each generation of each "
        "repeat on 1 worker and on 2, one right after the other, the order alternated over "
        "the repeats and the generations) of the 1-worker wall time over the 2-worker one",
        "goal_met": bool(ratio >= SCALING_GOAL),
    }


def run(
    repeat: int = 5,
    budget: int = SEARCH_BUDGET,
    scaling: int = SCALING_DESIGNS,
    random_designs: int = RANDOM_DESIGNS,
    scaling_repeats: int = SCALING_REPEATS,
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
        "dask_scaling": _dask_scaling(scaling, scaling_repeats),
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
        f"workers {sc['ratio']:.2f}× one (the median of {len(sc['ratios'])} ratios, each of "
        f"a {sc['population']}-design generation on one worker and on two in turn, "
        f"{sc['ratio_min']:.2f}–{sc['ratio_max']:.2f}×; by the order of the pair "
        f"{sc['ratio_by_order']['1-2']:.2f}× one worker first and "
        f"{sc['ratio_by_order']['2-1']:.2f}× two first; {sc['designs']} designs "
        f"{sc['repeats']} times: median {sc['workers_1']['wall_s']['median']:.1f} s against "
        f"{sc['workers_2']['wall_s']['median']:.1f} s, the fastest "
        f"{sc['workers_1']['wall_s']['min']:.1f} s against {sc['workers_2']['wall_s']['min']:.1f}"
        f" s, a ratio of the minima of {sc['ratio_of_minima']:.2f}×; goal ≥ "
        f"{sc['goal_ratio']}× on the median of this run: "
        f"{'met' if sc['goal_met'] else 'missed'})."
    )


def _row(values, fmt="{:.2f}") -> str:
    return " ".join("n/a" if v is None else fmt.format(v) for v in values)


def _print_scaling(sc: dict) -> None:
    """The scaling comparison's lines of the output."""
    w1, w2, pairs, row = sc["workers_1"], sc["workers_2"], sc["pairs"], _row
    print(
        f"dask: {sc['designs']} designs x {sc['repeats']} repeats, each generation on 1 worker "
        f"and on 2 in turn (orders {' '.join(''.join(map(str, p['order'])) for p in pairs)}); "
        f"1 worker {row(p['workers_1']['wall_s'] for p in pairs)} s, 2 workers "
        f"{row(p['workers_2']['wall_s'] for p in pairs)} s; ratios {row(sc['ratios'])}: median "
        f"{sc['ratio']:.2f}x (min {sc['ratio_min']:.2f}, max {sc['ratio_max']:.2f}); all "
        f"{sc['designs']} designs: 1 worker {row(w1['wall_s']['all'])} s (median "
        f"{w1['wall_s']['median']:.2f}, min {w1['wall_s']['min']:.2f}), 2 workers "
        f"{row(w2['wall_s']['all'])} s (median {w2['wall_s']['median']:.2f}, min "
        f"{w2['wall_s']['min']:.2f})"
    )
    two = [p["workers_2"] for p in pairs]
    print(
        f"dask, 2 workers: the calling process's CPU {row(r['calling_process_cpu_s'] for r in two)}"
        f" s; the workers' CPU {row(r['evaluating_cpu_s'] for r in two)} s (the 1-worker peer's "
        f"{row(p['workers_1']['evaluating_cpu_s'] for p in pairs)} s); idle core-seconds "
        f"{row(r['idle_core_s'] for r in two)}"
    )
    by = sc["ratio_by_order"]
    print(
        f"dask ({sc['variant']}): median ratio {sc['ratio']:.2f}x; by order 1-2 "
        f"{_row([by['1-2']])}x ({sc['pairs_by_order']['1-2']} pairs), 2-1 {_row([by['2-1']])}x "
        f"({sc['pairs_by_order']['2-1']}); ratio of the minima {sc['ratio_of_minima']:.2f}x"
    )
    if "idle_cluster" in sc:
        idle = sc["idle_cluster"]
        print(
            f"dask, idle cluster over {idle['seconds']:.1f} s: {idle['total_pct']:.1f} % of a "
            f"core (the calling process {idle['calling_process_pct']:.1f} %, the workers "
            f"{_row(idle['workers_pct'], '{:.1f}')} %)"
        )


def _variant_main(variant: str, quick: bool, path: str | None) -> int:
    """``--scaling-variant``: the scaling comparison alone under ``variant``, its idle probe
    first; its JSON written to ``path``. Exit 0 (no goal judged: the goal is the full run's,
    on the lean variant)."""
    load_before = load_average()
    if quick:
        sc = _dask_scaling(16, 2, variant, idle_s=1.0)
    else:
        sc = _dask_scaling(SCALING_DESIGNS, SCALING_REPEATS, variant, idle_s=IDLE_PROBE_S)
    out = {"benchmark": "design_dask_scaling", "variant": variant,
           "variant_is": SCALING_VARIANTS[variant], "dask_scaling": sc,
           **provenance(load_before)}  # fmt: skip
    _print_scaling(sc)
    finish(out, path)
    return 0


def main(argv=None) -> int:
    cli = parser(
        __doc__,
        quick="1 repeat, a 40-evaluation search, 16 designs twice for the scaling; no goal judged",
        json_default="benchmarks/results/bench_design.json",
    )
    cli.add_argument("--repeat", type=int, default=5)
    cli.add_argument("--budget", type=int, default=SEARCH_BUDGET, help="the search's budget")
    cli.add_argument(
        "--scaling-variant",
        choices=tuple(SCALING_VARIANTS),
        help="run only the Dask scaling comparison under this variant (lean: what a search "
        "runs) and its idle-cluster probe, written to "
        "benchmarks/results/bench_design_scaling_<VARIANT>.json unless --json is given",
    )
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
    if args.scaling_variant:
        path = args.json
        if path == cli.get_default("json"):
            path = f"benchmarks/results/bench_design_scaling_{args.scaling_variant}.json"
        return _variant_main(args.scaling_variant, args.quick, path)
    if args.quick:
        out = run(1, budget=40, scaling=16, random_designs=2, scaling_repeats=2)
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
    _print_scaling(sc)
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
