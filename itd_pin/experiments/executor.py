"""Run independent jobs in order: serially, on a local process pool, or on a Dask cluster.

Every job is a pure function of its arguments, so the results are identical
whichever executor ran them (tested against a ``distributed.LocalCluster``).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

from itd_pin.exceptions import InvalidInputError


def map_jobs(fn, jobs: list, executor="process") -> list:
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
        with ProcessPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(fn, jobs))
    if hasattr(executor, "map") and hasattr(executor, "gather"):  # dask.distributed.Client
        return executor.gather(executor.map(fn, jobs, pure=False))
    raise InvalidInputError("executor", "expected 'serial', 'process' or a dask.distributed.Client")
