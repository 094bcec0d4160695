"""Multi-objective search over a family's box: NSGA-II (pymoo 0.6.2), constraints as
constraints, each generation's population one batched evaluation mapped through Dask.

Why pymoo's NSGA-II (docs/DESIGN.md): the population is evaluated as one batch per
generation (one Dask map), the constraints enter as inequality constraints ranked by
constraint domination (a feasible design beats an infeasible one; two infeasible ones by
their total violation; no penalty weights to tune), its random draws come from one seeded
generator (``algorithm.random_state``), and its output is the non-dominated front.

Reproducibility: the algorithm runs in the calling process and draws every random number
there; the workers only evaluate designs (a pure function of the design), so a seeded search
gives the same designs, bit for bit, whichever executor evaluated them (a local cluster, a
remote scheduler or in-process; tested).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError, ItdError

if TYPE_CHECKING:
    from itd_pin.design.criteria import Evaluation
    from itd_pin.design.families import Family
    from itd_pin.design.target import Target
    from itd_pin.experiments.executor import DaskClient

Bounds = Sequence[float] | np.ndarray

DASK_TIMEOUT_S = 10.0
"""[s] how long a client waits for the scheduler at ``scheduler=ADDRESS`` to answer."""
MAX_POPULATION = 100
"""The largest population :func:`default_population` gives (pymoo's own default)."""
NANNY_UNSET: tuple[str, ...] = ("MALLOC_TRIM_THRESHOLD_",)
"""The variables of Dask's ``distributed.nanny.pre-spawn-environ`` that a local cluster of
:func:`executor` does not set in its workers. Dask sets ``MALLOC_TRIM_THRESHOLD_=65536`` (to
hand a data worker's freed memory back to the system); with it set, glibc no longer raises
its mmap threshold to the blocks freed, so every array of 128 KiB or more (the design load's
500-sample arrays) is mapped afresh and its pages faulted in again: a process evaluating 40
ITD II designs ran 117 k page faults against 62 k without it, and 58.8-61.1 against
53.0-54.3 ms CPU a design (alternated processes, load 2.1-2.7). A design evaluation holds a
few megabytes: glibc's default loses nothing. The workers of a scheduler at an address
(``--dask-scheduler``) keep what their own nanny sets, and a variable already in the
calling process's environment is inherited (Dask's nanny writes its pre-spawn variables
there: a cluster made earlier in the process with Dask's defaults leaves it)."""
LOCAL_CLUSTER_CONFIG: dict[str, object] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}
"""The Dask settings a local cluster of :func:`executor` runs under (its scheduler, nannies,
workers and client; a scheduler at an address keeps its own), as Dask's own test clusters
run (``distributed.utils_test.config_for_cluster_tests``): no statistical profiler in the
workers (a sample of the running task's stack every 10 ms, for a dashboard a local cluster
does not open), the event loops' tick every 500 ms (Dask's 20 ms; it only times how long a
loop was blocked), the nannies' and workers' memory check every second (100 ms; the memory
limit is still enforced, a second late at most) and the system monitor every 2 s (500 ms).
Why: that periodic work runs on the cores the workers evaluate on; what it costs an idle
cluster and a search's generations is measured in docs/DESIGN.md (``benchmarks/bench_design.py
--scaling-variant dask-defaults`` against ``lean``). Dask's work stealing is left on."""


def generation_blocks(X: np.ndarray, workers: int) -> list[np.ndarray]:
    """A generation's designs ``X`` split into the blocks mapped as tasks on ``workers``
    workers, in order (contiguous rows; the results are the same whatever the split): one
    block in-process (``workers == 1``: no task, no cluster overhead); else blocks of
    decreasing size by factoring (Hummel, Schonberg and Flynn, CACM 1992): rounds of
    ``workers`` blocks, each ``ceil(R / (2 workers))`` of the ``R`` designs left, so that the
    first tasks are large (few tasks, little overhead) and the last are of one or two designs
    (a generation ends when its slowest task does; the small last tasks shorten the time the
    other workers wait for it, which equal blocks leave at a block's length). 100 designs on
    2 workers: 25, 25, 13, 13, 6, 6, 3, 3, 2, 2, 1, 1. What it changes against equal blocks
    is measured in docs/DESIGN.md (``benchmarks/bench_design.py --scaling-variant
    equal-blocks`` against ``lean``).

    Raises:
        InvalidInputError: ``workers`` not an integer >= 1.
    """
    workers = _check_workers(workers)
    X = np.asarray(X)
    n = X.shape[0]
    if workers == 1 or n <= 1:
        return [X] if n else []
    blocks, start = [], 0
    while start < n:
        size = -(-(n - start) // (2 * workers))  # ceil
        for _ in range(workers):
            if start < n:
                blocks.append(X[start : start + size])
                start += size
    return blocks


def _check_workers(workers) -> int:
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InvalidInputError("workers", f"expected an integer >= 1, got {workers!r}")
    return int(workers)


def generation_tasks(workers: int, population: int) -> int:
    """How many tasks a generation of ``population`` designs is on ``workers`` workers
    (:func:`generation_blocks`; 1: in-process)."""
    return len(generation_blocks(np.empty((int(population), 0)), workers))


def default_population(budget: int) -> int:
    """The population for ``budget`` evaluations: a tenth of it (about ten generations), at
    least 8 (or the whole budget when smaller), at most :data:`MAX_POPULATION`."""
    return int(min(budget, max(8, min(MAX_POPULATION, budget // 10))))


@dataclass(frozen=True, eq=False)
class Optimum:
    """What :func:`optimise` found: every evaluated point in evaluation order.

    Attributes:
        X: (m, n) the points evaluated.
        F: (m, n_obj) their objectives (minimised).
        G: (m, n_con) their constraint violations (>= 0; 0: met).
        extras: what the evaluation returned beside F and G, one entry per point.
        pareto: indices into ``X`` of the non-dominated feasible points (or, when no point
            is feasible, of those with the least total violation).
        generations: how many generations ran (the first, random one included).
        seed: the seed.
    """

    X: np.ndarray
    F: np.ndarray
    G: np.ndarray
    extras: list
    pareto: np.ndarray
    generations: int
    seed: int

    @property
    def feasible(self) -> np.ndarray:
        """(m,) whether each point meets every constraint."""
        return np.all(self.G <= 0.0, axis=1)


def _check_budget(budget) -> int:
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)):
        raise InvalidInputError("budget", f"expected a whole number of evaluations, got {budget!r}")
    if budget < 1:
        raise InvalidInputError("budget", f"must be at least 1 evaluation, got {budget}")
    return int(budget)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError("seed", f"expected an integer >= 0, got {seed!r}")
    return int(seed)


def check_bounds(lower: Bounds, upper: Bounds) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` as float arrays of one length with ``lower < upper`` everywhere.

    Raises:
        InvalidInputError: different lengths, non-finite, or empty/inverted (naming the index
            and both values).
    """
    lo, hi = np.asarray(lower, dtype=float).ravel(), np.asarray(upper, dtype=float).ravel()
    if lo.shape != hi.shape or lo.size == 0:
        raise InvalidInputError("bounds", f"lower {lo.shape} and upper {hi.shape} must match")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InvalidInputError("bounds", "must be finite")
    bad = np.flatnonzero(~(lo < hi))
    if bad.size:
        k = int(bad[0])
        what = "empty" if lo[k] == hi[k] else "inverted"
        raise InvalidInputError(
            "bounds", f"{what} at index {k}: lower {lo[k]:g} is not below upper {hi[k]:g}"
        )
    return lo, hi


def _pareto(F: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated feasible rows (none feasible: the least violated)."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    cv = np.maximum(G, 0.0).sum(axis=1) if G.shape[1] else np.zeros(F.shape[0])
    ok = np.flatnonzero(cv <= 0.0)
    if ok.size == 0:
        return np.flatnonzero(cv == cv.min())
    front = NonDominatedSorting().do(F[ok], only_non_dominated_front=True)
    return np.sort(ok[np.asarray(front, dtype=int)])


def optimise(
    evaluate_batch: Callable,
    payload: object,
    lower: Bounds,
    upper: Bounds,
    n_obj: int,
    n_constr: int,
    budget: int,
    seed: int,
    executor: str | DaskClient = "serial",
    population: int | None = None,
    progress: Callable[[int, int], object] | None = None,
    workers: int = 1,
) -> Optimum:
    """NSGA-II over the box ``[lower, upper]`` with at most ``budget`` evaluations.

    Args:
        evaluate_batch: a picklable top-level function ``(payload, X) -> (F, G, extras)``
            of an (m, n) block of points: (m, n_obj) objectives to minimise, (m, n_constr)
            violations (>= 0, 0 = met), a list of m extras (anything picklable).
        payload: its first argument (the family and the target).
        lower: (n,) the box's lower bounds.
        upper: (n,) its upper bounds.
        n_obj: number of objectives (>= 1).
        n_constr: number of constraints (>= 0).
        budget: evaluations allowed (>= 1): the first population plus whole generations
            of offspring while they fit.
        seed: the algorithm's seed (>= 0).
        executor: ``"serial"``, ``"process"`` or a ``dask.distributed.Client``
            (:func:`~itd_pin.experiments.executor.map_jobs`).
        population: NSGA-II's population (default :func:`default_population`).
        progress: called with ``(evaluated, budget)`` after each generation.
        workers: the workers evaluating each generation: its designs are mapped as
            :func:`generation_blocks` ``(X, workers)``, one task a block (1: one block,
            which ``map_jobs`` evaluates in the calling process).

    Raises:
        InvalidInputError: bad bounds, budget, seed or workers; an evaluation of the wrong
            shape.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem
    from pymoo.problems.static import StaticProblem
    from pymoo.termination import get_termination

    from itd_pin.experiments.executor import map_jobs

    lo, hi = check_bounds(lower, upper)
    budget, seed = _check_budget(budget), _check_seed(seed)
    workers = _check_workers(workers)
    pop_size = default_population(budget) if population is None else int(population)
    if pop_size < 2 and budget >= 2:
        raise InvalidInputError("population", f"must be at least 2, got {population!r}")
    pop_size = max(1, min(pop_size, budget))
    problem = Problem(n_var=lo.size, n_obj=n_obj, n_ieq_constr=n_constr, xl=lo, xu=hi)
    algorithm = NSGA2(pop_size=pop_size, n_offsprings=pop_size)
    algorithm.setup(problem, seed=seed, termination=get_termination("n_evals", 10**12))
    Xs, Fs, Gs, extras = [], [], [], []
    done, generations = 0, 0
    while True:
        pop = algorithm.ask()
        X = pop.get("X")
        if done + len(X) > budget:
            break
        blocks = generation_blocks(X, workers)
        label = f"search.{getattr(evaluate_batch, '__name__', 'batch')}"
        results = map_jobs(_BatchJob(evaluate_batch, payload), blocks, executor, label=label)
        F = np.vstack([np.asarray(r[0], dtype=float).reshape(len(b), n_obj)
                       for r, b in zip(results, blocks, strict=True)])  # fmt: skip
        G = np.vstack([np.asarray(r[1], dtype=float).reshape(len(b), n_constr)
                       for r, b in zip(results, blocks, strict=True)])  # fmt: skip
        Evaluator().eval(StaticProblem(problem, F=F, G=G), pop)
        algorithm.tell(infills=pop)
        Xs.append(X)
        Fs.append(F)
        Gs.append(G)
        for r in results:
            extras.extend(r[2])
        done += len(X)
        generations += 1
        if progress is not None:
            progress(done, budget)
        if done >= budget:
            break
    X, F, G = np.vstack(Xs), np.vstack(Fs), np.vstack(Gs)
    return Optimum(X, F, G, extras, _pareto(F, G), generations, seed)


@dataclass(frozen=True)
class _BatchJob:
    """``evaluate_batch(payload, X)`` as a picklable one-argument callable (``map_jobs``)."""

    evaluate_batch: Callable
    payload: object

    def __call__(self, X: np.ndarray):
        return self.evaluate_batch(self.payload, X)


# ------------------------------------------------------------------ executors


@contextmanager
def executor(
    scheduler: str | DaskClient | None = None, workers: int | None = None
) -> Iterator[str | DaskClient]:
    """The executor of a search: ``None`` a local Dask cluster on 127.0.0.1 (``workers``
    processes, one thread each; default one per core; Dask's nanny environment without
    :data:`NANNY_UNSET`; under :data:`LOCAL_CLUSTER_CONFIG`), closed on exit; an address string a
    client of that scheduler; ``"serial"`` in-process; a ``dask.distributed.Client`` as given
    (not closed).

    Raises:
        InvalidInputError: Dask missing, no scheduler answering at the address, or
            ``workers`` not ``None`` nor an integer >= 1.
    """
    if workers is not None:  # checked whatever the scheduler: a bad count is a mistake
        workers = _check_workers(workers)
    if scheduler == "serial":
        yield "serial"
        return
    if scheduler is not None and not isinstance(scheduler, str):
        if not (hasattr(scheduler, "map") and hasattr(scheduler, "gather")):
            raise InvalidInputError(
                "scheduler", "expected None, 'serial', an address or a dask Client"
            )
        yield scheduler
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - dask is a dependency of the dev extra
        raise InvalidInputError("scheduler", "needs Dask: pip install 'itd-pin[dask]'") from None
    if scheduler is None:
        import dask

        n = (os.cpu_count() or 1) if workers is None else workers
        # the nanny reads its pre-spawn environment as it is made (NANNY_UNSET: None unsets)
        unset = {f"distributed.nanny.pre-spawn-environ.{k}": None for k in NANNY_UNSET}
        with dask.config.set({**unset, **LOCAL_CLUSTER_CONFIG}):  # read as each is made
            cluster = LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None, silence_logs=40,
            )  # fmt: skip
            client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
            cluster.close()
        return
    try:
        client = Client(scheduler, timeout=DASK_TIMEOUT_S)
    except Exception as exc:
        raise InvalidInputError(
            "scheduler", f"no Dask scheduler answered at {scheduler} within {DASK_TIMEOUT_S:g} s "
            f"({type(exc).__name__})",
        ) from None  # fmt: skip
    try:
        yield client
    finally:
        client.close()


def _workers(ex) -> int:
    """How many workers ``ex`` has (1 for ``"serial"``)."""
    if isinstance(ex, str):
        return 1 if ex == "serial" else os.cpu_count() or 1
    try:
        return max(1, len(ex.scheduler_info().get("workers", {})))
    except Exception:  # a client without the call: one task per generation is still right
        return 1


# ------------------------------------------------------------------ the design search


def _evaluate_designs(payload: tuple, X: np.ndarray):
    """A block of designs through ``evaluate_many`` (the unit a worker runs)."""
    from itd_pin.design.criteria import evaluate_many

    family, target = payload
    evals = evaluate_many(family, X, target)
    F = np.array([e.objectives() for e in evals])
    G = np.array([e.violations() for e in evals])
    return F, G, evals


@dataclass(frozen=True, eq=False)
class SearchResult:
    """A design search's outcome.

    Attributes:
        family: the family searched.
        target: the target.
        budget: the evaluations allowed.
        seed: the seed.
        evaluations: every design evaluated (:class:`~itd_pin.design.criteria.Evaluation`),
            in evaluation order.
        pareto: indices into :attr:`evaluations` of the Pareto front (feasible,
            non-dominated; none feasible: the least violated).
        generations: generations run.
        constraint_names: the constraints' names, in the violations' order.
        baseline: the family's default design (the shipped robot) evaluated against the
            same target.
        settings: population, executor, workers (JSON-serialisable).
    """

    family: object
    target: object
    budget: int
    seed: int
    evaluations: list
    pareto: np.ndarray
    generations: int
    constraint_names: tuple
    baseline: object = None
    settings: dict = field(default_factory=dict)

    @property
    def X(self) -> np.ndarray:
        """(m, n) the designs evaluated."""
        return np.array([e.x for e in self.evaluations])

    @property
    def any_feasible(self) -> bool:
        """Whether some design met every constraint."""
        return any(e.constraints_met for e in self.evaluations)

    def closest(self) -> tuple[Evaluation, list[tuple[str, float]]]:
        """The design with the least total violation and its violated constraints
        ``[(name, violation)]``, largest first (what an unmeetable target is told)."""
        best = min(self.evaluations, key=lambda e: float(e.violations().sum()))
        missed = sorted(((k, v) for k, v in best.constraints.items() if v > 0),
                        key=lambda kv: -kv[1])  # fmt: skip
        return best, missed

    def least_violated(self) -> tuple[str, float]:
        """``(name, violation)``: over every constraint some design violates, the one
        whose smallest violation over the run is the smallest that is still positive
        (the constraint closest to being met), and that violation."""
        names = self.constraint_names
        V = np.array([e.violations() for e in self.evaluations])
        mins = V.min(axis=0)
        positive = [(names[k], float(mins[k])) for k in range(len(names)) if mins[k] > 0]
        if not positive:  # every constraint met by some design, never all together
            _, missed = self.closest()
            return min(missed, key=lambda kv: kv[1])
        return min(positive, key=lambda kv: kv[1])


class UnmeetableTargetError(ItdError):
    """No design evaluated met every constraint of the target.

    Attributes:
        result: the :class:`SearchResult` (every design evaluated).
        constraint: the least-violated constraint (:meth:`SearchResult.least_violated`).
        violation: by how much it is missed, in its criterion's unit.
    """

    def __init__(self, result: SearchResult) -> None:
        self.result = result
        self.constraint, self.violation = result.least_violated()
        _, missed = result.closest()
        closest = ", ".join(f"{k} by {v:.4g}" for k, v in missed)
        super().__init__(
            f"no design of {result.family.name} meets the target in "
            f"{len(result.evaluations)} evaluations: the least-violated constraint is "
            f"{self.constraint}, missed by {self.violation:.4g} at best (the closest design "
            f"misses {closest}); relax the target or widen the bounds"
        )


def search(
    family: Family,
    target: Target | None = None,
    budget: int = 2000,
    seed: int = 0,
    scheduler: str | DaskClient | None = None,
    progress: Callable[[int, int], object] | None = None,
    *,
    population: int | None = None,
    workers: int | None = None,
) -> SearchResult:
    """Search ``family``'s box for the designs that best meet ``target``.

    Args:
        family: a :class:`~itd_pin.design.families.Family` (``design.family(name)``).
        target: a :class:`~itd_pin.design.criteria.Target` (default ``Target()``).
        budget: design evaluations allowed (>= 1).
        seed: the search's seed (>= 0): the same seed, the same designs.
        scheduler: ``None`` a local Dask cluster (127.0.0.1), an address (``tcp://…``) for a
            running scheduler, ``"serial"`` in-process, or a ``dask.distributed.Client``.
        progress: called with ``(evaluated, budget)`` after each generation.
        population: NSGA-II's population (default :func:`default_population`).
        workers: the local cluster's worker processes (default: one per core; an integer
            >= 1).

    Raises:
        InvalidInputError: no Family or Target, a bad budget, seed, workers or scheduler.
    """
    from itd_pin.design.criteria import Target, evaluate
    from itd_pin.design.families import Family

    if not isinstance(family, Family):
        raise InvalidInputError("family", f"expected a design Family, got {family!r}")
    target = Target() if target is None else target
    if not isinstance(target, Target):
        raise InvalidInputError("target", f"expected a design Target, got {type(target).__name__}")
    budget, seed = _check_budget(budget), _check_seed(seed)
    if workers is not None:
        workers = _check_workers(workers)
    lower, upper = family.bounds()
    baseline = evaluate(family, family.default(), target)  # the shipped robot: the yardstick
    names = tuple(baseline.constraints)
    with executor(scheduler, workers) as ex:
        n_workers = _workers(ex)
        opt = optimise(
            _evaluate_designs, (family, target), lower, upper, len(baseline.objectives()),
            len(names), budget, seed, ex, population, progress,
            workers=n_workers,
        )  # fmt: skip
    settings = {
        "population": default_population(budget) if population is None else int(population),
        "workers": n_workers,
        "evaluated": int(opt.X.shape[0]),
        "algorithm": "NSGA-II (pymoo 0.6.2)",
    }
    return SearchResult(
        family, target, budget, seed, opt.extras, opt.pareto, opt.generations, names,
        baseline, settings,
    )  # fmt: skip


__all__ = [
    "DASK_TIMEOUT_S",
    "LOCAL_CLUSTER_CONFIG",
    "MAX_POPULATION",
    "NANNY_UNSET",
    "Optimum",
    "SearchResult",
    "UnmeetableTargetError",
    "check_bounds",
    "default_population",
    "executor",
    "generation_blocks",
    "generation_tasks",
    "optimise",
    "search",
]
