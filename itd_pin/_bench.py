"""Helpers shared by the benchmark scripts (timing statistics, machine description)."""

from __future__ import annotations

import datetime
import os
import platform
import timeit

import numpy as np


def median_us(fn, number: int, repeat: int) -> float:
    """Median over ``repeat`` runs of the time per call [µs] of ``number`` calls of ``fn``."""
    return float(np.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6)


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


def stats_us(fn, number: int, repeat: int) -> dict:
    """Median and minimum time per call [µs] over ``repeat`` runs of ``number`` calls."""
    runs = np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6
    return {"median_us": float(np.median(runs)), "min_us": float(runs.min()), "repeats": repeat}
