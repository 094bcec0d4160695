"""Run independent jobs in order: serially, on a local process pool, or on a Dask cluster.

Every job is a pure function of its arguments, so the results are identical
whichever executor ran them (tested against a ``distributed.LocalCluster``).

Inside :func:`show_progress` (the CLI's studies), each sweep reports every finished case
with its elapsed time and an estimate of the time left (:class:`Progress`): a tqdm bar on
a terminal, else one plain line per case (at most one a second) on stdout, for a log.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Protocol, TextIO

from itd_pin.exceptions import InvalidInputError

STOP_TIMEOUT_S = 0.5
"""[s] how long the stopped workers get to end on SIGTERM before they are killed."""


LINE_EVERY_S = 1.0
"""[s] the least time between two plain progress lines (the last case always has one)."""

_SHOW = contextvars.ContextVar("itd_pin_progress", default=False)


@contextlib.contextmanager
def show_progress(enabled: bool = True) -> Iterator[None]:
    """Within the block, every sweep (:func:`map_jobs`, :func:`progress_over`) reports its
    cases (:class:`Progress`); outside it, none does (a library call prints nothing)."""
    token = _SHOW.set(enabled)
    try:
        yield
    finally:
        _SHOW.reset(token)


def _duration(seconds: float) -> str:
    """``seconds`` as ``"42 s"``, ``"3 min 05 s"`` or ``"1 h 02 min"``."""
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """One sweep's progress: ``done`` of ``total`` cases, the time since the start and the
    estimate of the time left (the mean time per finished case times the cases left).

    On a terminal (stderr a tty) a tqdm bar on stderr (its own ETA); else a plain line per
    finished case on ``stream`` (default stdout, with the study's other log lines: stderr
    keeps the CLI's one error line), at most one each :data:`LINE_EVERY_S` (and the
    last): ``"fidelity: case 3/40, 12 s elapsed, about 2 min 28 s left"``.
    """

    def __init__(
        self,
        total: int,
        label: str,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
        terminal: bool | None = None,
    ) -> None:
        self.total, self.label, self.done = int(total), label, 0
        self.stream = sys.stdout if stream is None else stream
        self.clock = clock
        self.start = self.last = clock()
        self.bar = None
        if sys.stderr.isatty() if terminal is None else terminal:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, desc=label, unit="case", leave=False)

    def line(self) -> str:
        """The plain progress line of now."""
        elapsed = self.clock() - self.start
        text = f"{self.label}: case {self.done}/{self.total}, {_duration(elapsed)} elapsed"
        if self.done < self.total:
            left = elapsed / self.done * (self.total - self.done) if self.done else None
            text += ", time left unknown" if left is None else f", about {_duration(left)} left"
        return text

    def step(self) -> None:
        """One more case finished."""
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
            return
        now = self.clock()
        if self.done == self.total or now - self.last >= LINE_EVERY_S:
            self.last = now
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar (a plain log needs nothing)."""
        if self.bar is not None:
            self.bar.close()


def _progress(total: int, label: str) -> Progress | None:
    return Progress(total, label) if _SHOW.get() and total > 0 else None


def progress_over(items: Iterable, label: str, total: int | None = None) -> Iterator:
    """``items`` one by one, each counted as a case of the sweep ``label`` (inside
    :func:`show_progress`; else ``items`` as they are)."""
    items = list(items) if total is None else items
    bar = _progress(len(items) if total is None else total, label)
    if bar is None:
        yield from items
        return
    try:
        for item in items:
            yield item
            bar.step()
    finally:
        bar.close()


class DaskClient(Protocol):
    """What :func:`map_jobs` asks of a cluster: a ``dask.distributed.Client``'s ``map`` and
    ``gather``."""

    def map(self, fn: Callable, *iterables: Iterable, **kwargs: object) -> list:
        """Submit ``fn`` over the iterables; futures in order."""

    def gather(self, futures: list) -> list:
        """The futures' results, in order."""


def map_jobs(
    fn: Callable, jobs: list, executor: str | DaskClient = "process", label: str | None = None
) -> list:
    """``[fn(job) for job in jobs]`` through ``executor``, in the jobs' order.

    Args:
        fn: a picklable top-level function of one argument.
        jobs: its arguments.
        executor: ``"serial"``, ``"process"`` (a pool on every core) or a
            ``dask.distributed.Client``.
        label: the sweep's name in its progress (default ``fn``'s module and name;
            shown inside :func:`show_progress` only).
    """
    bar = _progress(len(jobs), label or f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__name__}")
    try:
        return _map(fn, jobs, executor, bar)
    finally:
        if bar is not None:
            bar.close()


def _map(fn: Callable, jobs: list, executor, bar: Progress | None) -> list:
    if executor == "serial" or len(jobs) <= 1:
        out = []
        for job in jobs:
            out.append(fn(job))
            if bar is not None:
                bar.step()
        return out
    if executor == "process":
        workers = min(len(jobs), os.cpu_count() or 1)
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
        try:
            futures = [pool.submit(fn, job) for job in jobs]
            if bar is not None:
                for _ in as_completed(futures):
                    bar.step()
            results = [f.result() for f in futures]
        except BaseException:  # Ctrl-C or a failed job: stop the workers now, not after their jobs
            _terminate(pool)
            raise
        pool.shutdown()
        return results
    if hasattr(executor, "map") and hasattr(executor, "gather"):  # dask.distributed.Client
        futures = executor.map(fn, jobs, pure=False)
        if bar is not None:
            from distributed import as_completed as finished

            for _ in finished(futures):
                bar.step()
        return executor.gather(futures)
    raise InvalidInputError("executor", "expected 'serial', 'process' or a dask.distributed.Client")


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent (which stops them): no traceback from each worker;
    and SIGTERM ends a worker at once (the default action), not through a Python handler
    inherited from the parent (the CLI's), which waits for the compiled call in progress
    to return: Ctrl-C stopped ``reproduce`` up to 8.4 s late."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Cancel the queued jobs and end the running workers."""
    processes = list(getattr(pool, "_processes", {}).values())  # no public handle on them
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    deadline = time.monotonic() + STOP_TIMEOUT_S
    for proc in processes:
        proc.join(timeout=max(0.0, deadline - time.monotonic()))
    for proc in processes:  # a worker that outlived SIGTERM (it set its own handler)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=5)
