"""itd_pin.design.search: NSGA-II on problems whose Pareto front is known (a front made by
its constraint alone; Binh and Korn's BNH), seeded and bit-reproducible, the same designs
whether a Dask cluster (127.0.0.1) or the calling process evaluated them."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from itd_pin.design.search import check_bounds, default_population, optimise
from itd_pin.exceptions import InvalidInputError

LOWER, UPPER = np.array([0.0, 0.0]), np.array([5.0, 3.0])


def bnh(payload, X):
    """BNH (Binh & Korn 1997): f1 = 4 x1² + 4 x2², f2 = (x1 − 5)² + (x2 − 5)²; constraints
    (x1 − 5)² + x2² <= 25 and (x1 − 8)² + (x2 + 3)² >= 7.7, as violations >= 0."""
    x1, x2 = X[:, 0], X[:, 1]
    F = np.column_stack([4 * x1**2 + 4 * x2**2, (x1 - 5) ** 2 + (x2 - 5) ** 2])
    g1 = (x1 - 5) ** 2 + x2**2 - 25.0
    g2 = 7.7 - (x1 - 8) ** 2 - (x2 + 3) ** 2
    G = np.maximum(np.column_stack([g1, g2]), 0.0)
    return F, G, [payload] * len(X)


def arc(payload, X):
    """Minimise (x1, x2) on [0, 1]² subject to x1² + x2² >= 1: the constraint alone makes
    the front (the quarter circle; without it the optimum is the one point (0, 0))."""
    G = np.maximum(1.0 - X[:, 0] ** 2 - X[:, 1] ** 2, 0.0)[:, None]
    return X.copy(), G, [payload] * len(X)


def test_finds_the_known_front_with_every_constraint_met():
    """2000 evaluations reach the quarter circle: every front point feasible and on the arc
    to 3 % of its radius (measured at this seed: 1.9 %; without the constraint the front
    would be the origin, 100 % off), spanning it to within 0.2 rad of each end (measured
    0.15 and 0.04 rad) with no gap wider than 0.2 rad (measured 0.06): a stochastic search's
    bounds, stated from the measured run."""
    opt = optimise(arc, "tag", [0.0, 0.0], [1.0, 1.0], 2, 1, 2000, seed=3, population=40)
    assert 2000 - 40 < opt.X.shape[0] <= 2000
    front = opt.F[opt.pareto]
    assert np.all(opt.G[opt.pareto] == 0.0)
    radius = np.hypot(front[:, 0], front[:, 1])
    assert np.all(np.abs(radius - 1.0) < 0.03), radius.max() - 1.0
    angle = np.sort(np.arctan2(front[:, 1], front[:, 0]))
    assert angle[0] < 0.2 and angle[-1] > np.pi / 2 - 0.2
    assert np.diff(angle).max() < 0.2
    assert opt.extras == ["tag"] * opt.X.shape[0]


def test_seeded_and_reproducible():
    a = optimise(bnh, None, LOWER, UPPER, 2, 2, 300, seed=7, population=20)
    b = optimise(bnh, None, LOWER, UPPER, 2, 2, 300, seed=7, population=20)
    c = optimise(bnh, None, LOWER, UPPER, 2, 2, 300, seed=8, population=20)
    assert np.array_equal(a.X, b.X) and np.array_equal(a.pareto, b.pareto)
    assert not np.array_equal(a.X, c.X)
    assert a.generations == 15


@pytest.mark.slow
def test_a_dask_cluster_gives_the_same_designs_as_the_calling_process():
    """Two Dask workers on 127.0.0.1, each 20-design generation split in 8 tasks (factoring:
    5, 5, 3, 3, 1, 1, 1, 1): bit-identical to
    the in-process run (the algorithm draws every random number in the caller)."""
    import cloudpickle

    from itd_pin.design.search import executor

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers need not import tests
    try:
        serial = optimise(bnh, None, LOWER, UPPER, 2, 2, 200, seed=5, population=20)
        with executor(None, workers=2) as client:
            assert len(client.scheduler_info()["workers"]) == 2
            for addr in client.scheduler_info()["workers"]:
                assert addr.startswith("tcp://127.0.0.1:")
            dask = optimise(bnh, None, LOWER, UPPER, 2, 2, 200, seed=5, executor=client,
                            population=20, workers=2)  # fmt: skip
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert np.array_equal(serial.X, dask.X) and np.array_equal(serial.F, dask.F)


@pytest.mark.slow
def test_the_local_clusters_workers_run_without_the_nannys_malloc_trim(monkeypatch):
    """executor(None) starts its workers without Dask's MALLOC_TRIM_THRESHOLD_ (NANNY_UNSET:
    with it glibc maps every large array afresh, a design evaluation 10 % slower), the rest
    of the nanny's environment as Dask sets it (one BLAS thread)."""
    import os

    from itd_pin.design.search import NANNY_UNSET, executor

    # not inherited from this process (an earlier cluster leaves them; Dask's nanny prefers
    # the caller's OMP_NUM_THREADS to its own 1, so a runner exporting one is not the test)
    for k in (*NANNY_UNSET, "OMP_NUM_THREADS"):
        monkeypatch.delenv(k, raising=False)
    with executor(None, workers=1) as client:
        env = client.run(lambda: {k: os.environ.get(k) for k in (*NANNY_UNSET, "OMP_NUM_THREADS")})
    (worker,) = env.values()
    assert worker == {**dict.fromkeys(NANNY_UNSET), "OMP_NUM_THREADS": "1"}
    assert all(k not in os.environ for k in NANNY_UNSET)  # nor left in this process


def test_infeasible_everywhere_returns_the_least_violated():
    def never(payload, X):
        return X.copy(), np.full((len(X), 1), 1.0) + X[:, :1], [None] * len(X)

    opt = optimise(never, None, LOWER, UPPER, 2, 1, 40, seed=0, population=10)
    assert opt.pareto.size >= 1 and not opt.feasible.any()
    assert np.all(opt.G[opt.pareto, 0] == opt.G[:, 0].min())


def test_progress_is_told_each_generation():
    seen = []
    optimise(bnh, None, LOWER, UPPER, 2, 2, 100, seed=0, population=20,
             progress=lambda done, budget: seen.append((done, budget)))  # fmt: skip
    assert seen == [(20 * k, 100) for k in range(1, 6)]


@pytest.mark.parametrize(
    "lower, upper, words",
    [
        ([0.0, 1.0], [1.0, 1.0], "empty at index 1"),
        ([2.0, 0.0], [1.0, 1.0], "inverted at index 0"),
        ([0.0], [1.0, 1.0], "must match"),
    ],
)
def test_bad_bounds_are_refused(lower, upper, words):
    with pytest.raises(InvalidInputError, match=words):
        check_bounds(lower, upper)


@pytest.mark.parametrize("budget", [0, -3, 2.5, True])
def test_bad_budget_is_refused(budget):
    with pytest.raises(InvalidInputError) as err:
        optimise(bnh, None, LOWER, UPPER, 2, 2, budget, seed=0)
    assert err.value.argument == "budget"


def test_default_population():
    assert [default_population(b) for b in (1, 5, 50, 200, 2000, 10**6)] == [1, 5, 8, 20, 100, 100]


@pytest.fixture(scope="module")
def small_search():
    from itd_pin.design import family
    from itd_pin.design.search import search

    return search(family("gough-stewart"), None, budget=16, seed=2, scheduler="serial",
                  population=8)  # fmt: skip


def test_a_family_search_ranks_its_designs_by_their_evaluations(small_search):
    """The search over a family: each design evaluated once, inside the box; the Pareto
    indices the non-dominated feasible ones of those evaluations; the baseline the
    shipped robot's evaluation."""
    from itd_pin.design import evaluate, family

    res = small_search
    fam = family("gough-stewart")
    lo, hi = fam.bounds()
    assert len(res.evaluations) == 16 and res.generations == 2
    X = res.X
    assert np.all(X >= lo) and np.all(X <= hi)
    F = np.array([e.objectives() for e in res.evaluations])
    G = np.array([e.violations() for e in res.evaluations])
    feasible = np.flatnonzero(np.all(G == 0, axis=1))
    assert set(res.pareto) <= set(feasible) or feasible.size == 0
    for i in feasible:  # a feasible design off the front is dominated by one on it
        if i not in res.pareto:
            assert any(np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for j in res.pareto)
    again = evaluate(fam, X[5])
    assert np.array_equal(again.objectives(), F[5])
    assert np.array_equal(res.baseline.x, fam.default())


@pytest.mark.slow
def test_a_family_search_on_a_local_cluster_is_the_serial_one(small_search):
    from itd_pin.design import family
    from itd_pin.design.search import search

    res = search(family("gough-stewart"), None, budget=16, seed=2, population=8, workers=2)
    assert res.settings["workers"] == 2
    assert np.array_equal(res.X, small_search.X)
    assert list(res.pareto) == list(small_search.pareto)


class _RecordingClient:
    """A Dask client's map/gather in-process, recording each map's blocks (the search's
    tasks), with ``workers`` workers in its scheduler info."""

    def __init__(self, workers: int) -> None:
        self.workers, self.maps = workers, []

    def scheduler_info(self) -> dict:
        return {"workers": {f"tcp://127.0.0.1:{k}": {} for k in range(self.workers)}}

    def map(self, fn, jobs, pure=False):
        self.maps.append([len(job) for job in jobs])
        return [fn(job) for job in jobs]

    def gather(self, futures):
        return futures


def test_a_generation_is_split_in_blocks_of_decreasing_size_in_order():
    """In-process one block (no task); on workers, factoring: rounds of one block a worker,
    each ceil(R / 2 workers) of the R designs left, the rows in order and each once."""
    from itd_pin.design.search import generation_blocks, generation_tasks

    X = np.arange(100.0)[:, None] * [1.0, -1.0]
    (one,) = generation_blocks(X, 1)
    assert one is X
    two = generation_blocks(X, 2)
    assert [len(b) for b in two] == [25, 25, 13, 13, 6, 6, 3, 3, 2, 2, 1, 1]
    assert np.array_equal(np.vstack(two), X)
    three = generation_blocks(X[:30], 3)
    assert [len(b) for b in three] == [5, 5, 5, 3, 3, 3, 1, 1, 1, 1, 1, 1]
    assert np.array_equal(np.vstack(three), X[:30])
    assert [len(b) for b in generation_blocks(X[:3], 4)] == [1, 1, 1]
    assert generation_blocks(X[:0], 2) == [] and generation_blocks(X[:0], 1) == []
    assert [generation_tasks(w, 100) for w in (1, 2)] == [1, 12]
    assert [generation_tasks(2, 20)] == [8]
    assert [len(b) for b in generation_blocks(X, np.int64(2))] == [
        len(b) for b in generation_blocks(X, 2)
    ]


@pytest.mark.parametrize("workers", [None, "2", 0, -1, 2.7, 2.0, True])
def test_bad_workers_raise_naming_the_argument(workers):
    """generation_blocks, optimise, search and executor take workers as an integer >= 1:
    anything else is one InvalidInputError naming ``workers`` (not a bare TypeError, not
    silently one block, a truncated count or, for executor's 0, one worker per core), raised
    before any cluster starts."""
    from itd_pin.design import family
    from itd_pin.design.search import executor, generation_blocks, search

    X = np.zeros((10, 2))
    with pytest.raises(InvalidInputError, match=r"workers.*expected an integer >= 1"):
        generation_blocks(X, workers)
    with pytest.raises(InvalidInputError, match=r"workers.*expected an integer >= 1"):
        optimise(bnh, None, LOWER, UPPER, 2, 2, 40, seed=0, population=10, workers=workers)
    if workers is not None:  # None: search's default, one worker per core
        with pytest.raises(InvalidInputError, match=r"workers.*expected an integer >= 1"):
            search(family("delta"), None, budget=8, seed=0, scheduler="serial", workers=workers)
        for scheduler in (None, "serial"):
            with pytest.raises(InvalidInputError, match=r"workers.*expected an integer >= 1"):
                with executor(scheduler, workers):
                    pytest.fail("the executor started")


def test_a_generation_is_mapped_as_its_blocks_and_gives_the_same_designs(small_search):
    """On 2 workers each generation of 8 designs is mapped as generation_blocks(X, 2), in
    order (2, 2, then 1, 1 twice): the same designs as in-process."""
    from itd_pin.design import family
    from itd_pin.design.search import search

    client = _RecordingClient(2)
    res = search(family("gough-stewart"), None, budget=16, seed=2, scheduler=client,
                 population=8)  # fmt: skip
    assert client.maps == [[2, 2, 1, 1, 1, 1], [2, 2, 1, 1, 1, 1]]
    assert np.array_equal(res.X, small_search.X)
    assert res.settings["workers"] == 2


@pytest.mark.slow
def test_the_local_cluster_runs_under_its_lean_dask_settings():
    """executor(None) makes its scheduler, nannies and workers under LOCAL_CLUSTER_CONFIG
    (no profiler in the workers, 500 ms ticks, a memory check a second) and leaves the
    calling process's Dask settings as they were."""
    import dask
    import distributed  # noqa: F401 - its defaults into dask.config

    from itd_pin.design.search import LOCAL_CLUSTER_CONFIG, executor

    before = {k: dask.config.get(k) for k in LOCAL_CLUSTER_CONFIG}
    assert before["distributed.worker.profile.enabled"] is True  # Dask's default: the test

    def seen(dask_worker):
        return {
            "profile": "profile" in dask_worker.periodic_callbacks,
            "tick_s": dask_worker._tick_interval,
            "memory_s": dask_worker.memory_manager.memory_monitor_interval,
        }

    with executor(None, workers=2) as client:
        workers = client.run(seen)
        scheduler_tick = client.cluster.scheduler._tick_interval
        nannies = [
            n.memory_manager.memory_monitor_interval for n in client.cluster.workers.values()
        ]
    assert list(workers.values()) == [{"profile": False, "tick_s": 0.5, "memory_s": 1.0}] * 2
    assert scheduler_tick == 0.5 and nannies == [1.0, 1.0]
    assert {k: dask.config.get(k) for k in LOCAL_CLUSTER_CONFIG} == before


def _bench_design():
    """benchmarks/bench_design.py as a module."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location(
        "bench_design", root / "benchmarks/bench_design.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return bench


def test_the_dask_scaling_is_judged_on_the_median_of_its_pairs_ratios():
    """bench_design's scaling goal reads the median of the pairs' ratios (not the ratio of
    the totals nor the mean: one slow run must not decide it); each repeat's totals add its
    generations' wall times; beside it the median by the pair's order and the ratio of the
    fastest repeats' totals."""
    bench = _bench_design()
    walls = [(4.0, 2.0), (3.0, 2.5), (3.6, 2.0), (3.3, 1.5), (6.0, 2.0), (3.0, 2.0)]
    pairs = [
        {"repeat": k // 2, "generation": k % 2, "ratio": one / two,
         "order": bench._order(k // 2, k % 2),
         "workers_1": {"wall_s": one}, "workers_2": {"wall_s": two}}
        for k, (one, two) in enumerate(walls)
    ]  # fmt: skip
    res = bench._scaling_summary(pairs, 3, 200)
    assert res["ratios"] == pytest.approx([2.0, 1.2, 1.8, 2.2, 3.0, 1.5])
    assert res["ratio"] == pytest.approx(1.9)
    assert (res["ratio_min"], res["ratio_max"]) == pytest.approx((1.2, 3.0))
    assert res["goal_met"] is True
    assert res["workers_1"]["wall_s"]["all"] == pytest.approx([7.0, 6.9, 9.0])
    assert res["workers_2"]["wall_s"]["all"] == pytest.approx([4.5, 3.5, 4.0])
    assert res["workers_2"]["tasks_per_generation"] == 12
    # orders 12 21 21 12 12 21: 1-2 holds 2.0, 2.2, 3.0; 2-1 holds 1.2, 1.8, 1.5
    assert res["ratio_by_order"] == pytest.approx({"1-2": 2.2, "2-1": 1.5})
    assert res["pairs_by_order"] == {"1-2": 3, "2-1": 3}
    assert res["ratio_of_minima"] == pytest.approx(6.9 / 3.5)
    low = [dict(p, ratio=r) for p, r in zip(pairs, [1.9, 1.2, 1.6, 1.65, 3.0, 1.5], strict=True)]
    assert bench._scaling_summary(low, 3, 200)["goal_met"] is False  # median 1.625, mean 1.81


def test_every_scaling_generation_is_measured_in_both_orders():
    """The pair's order alternates over the repeats and the generations: over the committed
    protocol (5 repeats of 2 generations) each generation runs 1-2 and 2-1, and the orders
    are not confounded with the generations (the order of pairs before: 1-2 2-1 1-2 ...,
    with two generations a repeat, always ran generation 0 first on one worker)."""
    bench = _bench_design()
    n_gen = bench.SCALING_DESIGNS // bench.SCALING_POPULATION
    for gen in range(n_gen):
        orders = [bench._order(rep, gen) for rep in range(bench.SCALING_REPEATS)]
        assert set(orders) == {(1, 2), (2, 1)}, gen
        assert abs(orders.count((1, 2)) - orders.count((2, 1))) <= 1
    for rep in range(bench.SCALING_REPEATS):  # within a repeat the generations alternate
        assert bench._order(rep, 0) != bench._order(rep, 1)


def test_the_scaling_variants_split_and_run_as_named(monkeypatch):
    """equal-blocks maps a 2-worker generation in EQUAL_BLOCKS equal blocks, every other
    variant as the search does (factoring; in-process on one worker); --scaling-variant
    runs the comparison alone and writes its own JSON unless --json is given."""
    bench = _bench_design()
    X = np.arange(100.0)[:, None]
    assert [len(b) for b in bench._blocks(X, 2, "equal-blocks")] == [10] * 10
    assert len(bench._blocks(X, 1, "equal-blocks")) == 1
    for variant in ("lean", "dask-defaults", "caller-peer"):
        assert [len(b) for b in bench._blocks(X, 2, variant)] == [25, 25, 13, 13, 6, 6, 3, 3,
                                                                  2, 2, 1, 1]  # fmt: skip
    assert set(bench.SCALING_VARIANTS) == {"lean", "dask-defaults", "equal-blocks", "caller-peer"}
    calls = []
    monkeypatch.setattr(bench, "_variant_main", lambda *a: calls.append(a) or 0)
    monkeypatch.setattr(bench, "run", lambda *a, **k: pytest.fail("the full run ran"))
    assert bench.main(["--scaling-variant", "equal-blocks"]) == 0
    assert bench.main(["--scaling-variant", "lean", "--quick", "--json", "x.json"]) == 0
    written = "benchmarks/results/bench_design_scaling_equal-blocks.json"
    assert calls == [("equal-blocks", False, written), ("lean", True, "x.json")]
    with pytest.raises(ValueError, match="unknown scaling variant"):
        bench._dask_scaling(4, 1, "no-such-variant")


@pytest.mark.slow
def test_the_dask_defaults_variant_runs_its_cluster_under_dasks_settings():
    """The dask-defaults variant's cluster has the workers' profiler on and 20 ms ticks
    (Dask's defaults), the lean one neither; LOCAL_CLUSTER_CONFIG is restored after."""
    from itd_pin.design import search as search_mod

    bench = _bench_design()
    kept = search_mod.LOCAL_CLUSTER_CONFIG

    def seen():
        import dask

        return (dask.config.get("distributed.worker.profile.enabled"),
                dask.config.get("distributed.admin.tick.interval"))  # fmt: skip

    with bench._cluster(1, dask_defaults=True) as (client, _):
        assert list(client.run(seen).values()) == [(True, "20ms")]
    assert search_mod.LOCAL_CLUSTER_CONFIG is kept
    with bench._cluster(1) as (client, _):
        assert list(client.run(seen).values()) == [(False, "500ms")]
        probe = bench._idle_probe(client, 0.5)
    assert probe["seconds"] >= 0.5 and len(probe["workers_pct"]) == 1
    assert probe["total_pct"] == pytest.approx(probe["calling_process_pct"]
                                               + sum(probe["workers_pct"]))  # fmt: skip


def test_design_md_quotes_the_committed_speed_figures():
    """docs/DESIGN.md's speed bullet is what ``bench_design.py --doc-bullet`` prints from the
    committed ``benchmarks/results/bench_design.json`` (line breaks aside): re-running the
    benchmark means regenerating the bullet."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    bench = _bench_design()
    res = json.loads((root / "benchmarks/results/bench_design.json").read_text(encoding="utf-8"))
    doc = " ".join((root / "docs/DESIGN.md").read_text(encoding="utf-8").split())
    assert " ".join(bench.speed_bullet(res).split()) in doc
