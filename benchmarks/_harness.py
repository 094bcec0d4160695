"""The benchmarks' harness: timing statistics, the provenance block and the command line.

Every ``bench_*.py`` script (and ``verify_frequency.py``) writes its results JSON the same
way: its own measurements, then :func:`provenance` (the load average before and after the
run, the machine, the versions, the UTC dates of its start and end), timings as
:func:`stats_us` / :func:`spread` give them (median, minimum and the number of repeats), the
command line from :func:`parser` and the ending from :func:`finish`. The scripts import it
from their own folder, which each puts first on ``sys.path`` (so that loading one by its file
path works too).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import timeit
from collections.abc import Callable, Sequence

import numpy as np

from itd_pin._io import write_json_atomic
from itd_pin._provenance import versions


def median_us(
    fn: Callable[[], object],
    number: int,
    repeat: int,
    timer: Callable[[], float] = timeit.default_timer,
) -> float:
    """Median over ``repeat`` runs of the time per call [µs] of ``number`` calls of ``fn``
    (``timer`` as in :func:`stats_us`)."""
    runs = timeit.repeat(fn, number=number, repeat=repeat, timer=timer)
    return float(np.median(runs) / number * 1e6)


def stats_us(
    fn: Callable[[], object],
    number: int,
    repeat: int,
    timer: Callable[[], float] = timeit.default_timer,
) -> dict:
    """Median and minimum time per call [µs] over ``repeat`` runs of ``number`` calls
    (``timer``: the wall clock, or e.g. ``time.process_time`` for the process's CPU time)."""
    runs = np.array(timeit.repeat(fn, number=number, repeat=repeat, timer=timer)) / number * 1e6
    return {"median_us": float(np.median(runs)), "min_us": float(runs.min()), "repeats": repeat}


def spread(values: Sequence[float], unit: str = "", **extra: object) -> dict:
    """Median and minimum of repeated measurements, and how many: ``{"median<unit>",
    "min<unit>", "repeats"}`` (``unit="_us"`` gives ``median_us``, the empty unit
    ``median``), then ``extra``."""
    return {
        f"median{unit}": float(np.median(values)),
        f"min{unit}": float(np.min(values)),
        "repeats": len(values),
        **extra,
    }


def machine() -> dict:
    """The machine the benchmark ran on."""
    return {
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }


def utc_now() -> str:
    """ISO time stamp (UTC, seconds)."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


_STARTED: list[str] = []
"""The UTC date the running benchmark started: set by :func:`parser` (every script's command
line, made before it measures) or :func:`mark_start`; the harness's import time until then."""


def mark_start() -> str:
    """Record now as the running benchmark's start (``date_start`` in :func:`provenance`)."""
    _STARTED[:] = [utc_now()]
    return _STARTED[0]


def load_average() -> dict:
    """The machine's load average (1, 5, 15 min) when called: timings on a shared machine
    compare only with ratios taken in the same run, and this says how busy it was."""
    try:
        one, five, fifteen = os.getloadavg()
    except OSError:  # pragma: no cover - not available
        return {}
    return {"1min": one, "5min": five, "15min": fifteen}


def format_load(load: dict) -> str:
    """One line for the ``{"before", "after"}`` load averages a benchmark recorded."""
    nan = float("nan")
    return (
        f"load average (1 min) before {load['before'].get('1min', nan):.2f}, "
        f"after {load['after'].get('1min', nan):.2f}"
    )


def provenance(load_before: dict, **more_versions: str) -> dict:
    """What produced a results JSON, written last in every one: the load average before
    (``load_before``, from :func:`load_average` at the start) and after the run, the machine,
    the versions (:func:`itd_pin._provenance.versions` and ``more_versions``), the date the
    benchmark started (``date_start``: :func:`parser`'s or :func:`mark_start`'s call) and the
    date now, as it ends (``date``)."""
    return {
        "load_average": {"before": load_before, "after": load_average()},
        "machine": machine(),
        "versions": {**versions(), **more_versions},
        "date_start": _STARTED[0],
        "date": utc_now(),
    }


def parser(
    doc: str, quick: str | None = None, json_default: str | None = None
) -> argparse.ArgumentParser:
    """The command line every benchmark shares: ``--json PATH`` (written only when given,
    unless ``json_default``) and, where the script has one, ``--quick`` (its help ``quick``).
    ``doc``: the script's docstring; its first line is the description. Called as the
    script starts: it marks the benchmark's start (:func:`mark_start`)."""
    mark_start()
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    if json_default is None:
        p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    else:
        p.add_argument("--json", metavar="PATH", default=json_default, help="the results JSON")
    if quick is not None:
        p.add_argument("--quick", action="store_true", help=quick)
    return p


mark_start()  # until a script's parser() marks its own start


def finish(results: dict, path: str | None) -> None:
    """The end of every benchmark's output: the load average line (when the results hold
    one) and the results JSON written atomically to ``path`` (when given), with its name."""
    if "load_average" in results:
        print(format_load(results["load_average"]))
    if path:
        print(f"wrote {write_json_atomic(path, results)}")
