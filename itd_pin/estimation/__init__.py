"""Base-state estimation: the housing's pose, twist and acceleration from an IMU and a tracker.

See :mod:`itd_pin.estimation.eskf` (the filter and the ``estimator`` sensing),
:mod:`itd_pin.estimation.trace` (its record) and ``docs/ESTIMATION.md``.
"""

from itd_pin.estimation.eskf import (
    BaseStateFilter,
    EstimatedBase,
    EstimatorConfig,
    EstimatorTrace,
)
from itd_pin.estimation.sensing import BASE_SENSING, base_sensing

__all__ = [
    "BASE_SENSING",
    "BaseStateFilter",
    "EstimatedBase",
    "EstimatorConfig",
    "EstimatorTrace",
    "base_sensing",
]
