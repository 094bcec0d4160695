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
