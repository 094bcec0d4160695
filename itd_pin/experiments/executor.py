"""Run independent jobs in order: serially, on a local process pool, or on a Dask cluster.

Every job is a pure function of its arguments, so the results are identical
whichever executor ran them (tested against a ``distributed.LocalCluster``).
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Protocol

from itd_pin.exceptions import InvalidInputError

STOP_TIMEOUT_S = 0.5
"""[s] how long the stopped workers get to end on SIGTERM before they are killed."""


class DaskClient(Protocol):
    """What :func:`map_jobs` asks of a cluster: a ``dask.distributed.Client``'s ``map`` and
    ``gather``."""

    def map(self, fn: Callable, *iterables: Iterable, **kwargs: object) -> list:
        """Submit ``fn`` over the iterables; futures in order."""

    def gather(self, futures: list) -> list:
        """The futures' results, in order."""


def map_jobs(fn: Callable, jobs: list, executor: str | DaskClient = "process") -> list:
    """``[fn(job) for job in jobs]`` through ``executor``.

    Args:
        fn: a picklable top-level function of one argument.
        jobs: its arguments.
        executor: ``"serial"``, ``"process"`` (a pool on every core) or a
            ``dask.distributed.Client``.
    """
    if executor == "serial" or len(jobs) <= 1:
        return [fn(j) for j in jobs]
    if executor == "process":
        workers = min(len(jobs), os.cpu_count() or 1)
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
        try:
            results = list(pool.map(fn, jobs))
        except BaseException:  # Ctrl-C or a failed job: stop the workers now, not after their jobs
            _terminate(pool)
            raise
        pool.shutdown()
        return results
    if hasattr(executor, "map") and hasattr(executor, "gather"):  # dask.distributed.Client
        return executor.gather(executor.map(fn, jobs, pure=False))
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
