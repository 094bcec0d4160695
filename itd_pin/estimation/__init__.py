"""Base-state estimation: the housing's pose, twist and acceleration from an IMU and a tracker.

See :mod:`itd_pin.estimation.eskf` (the filter and the ``estimator`` sensing),
:mod:`itd_pin.estimation.trace` (its record), :mod:`itd_pin.estimation.sensing` (every
base sensing by name, the estimator's registered there) and ``docs/ESTIMATION.md``.

The names below are imported on first use (PEP 562): reading the base sensings' names
(:data:`~itd_pin.estimation.sensing.BASE_SENSING`, a CLI's ``--help``) loads no
Pinocchio.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "BASE_SENSING": "itd_pin.estimation.sensing",
    "BaseStateFilter": "itd_pin.estimation.eskf",
    "EstimatedBase": "itd_pin.estimation.eskf",
    "EstimatorConfig": "itd_pin.estimation.eskf",
    "EstimatorTrace": "itd_pin.estimation.trace",
    "base_sensing": "itd_pin.estimation.sensing",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'itd_pin.estimation' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "BASE_SENSING",
    "BaseStateFilter",
    "EstimatedBase",
    "EstimatorConfig",
    "EstimatorTrace",
    "base_sensing",
]
