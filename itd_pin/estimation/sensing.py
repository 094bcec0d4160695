"""The base-sensing choice of a simulation, by name (``--base-sensing`` on the command line):
every shipped member, the estimator's included.

The registry is the control layer's (:mod:`itd_pin.control.sensing.registry`: its
members ``ideal``, ``measured`` and ``tracker``, and :func:`register_base_sensing` for a
new one). The ``estimator`` member (:class:`~itd_pin.estimation.eskf.EstimatedBase`: IMU +
tracker + Kalman filter) is registered here, on import, from above the sensors it reads:
the layers run sensors (``control/sensing/``) -> estimator (``estimation/``) -> the
registry's full set (this module), never back. This module is the registry's entry point
(``itd_pin.base_sensing``, the CLI's choices): importing it gives every shipped member.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from itd_pin.control.sensing.registry import (
    base_sensing,
    base_sensing_names,
    register_base_sensing,
    unregister_base_sensing,
)

if TYPE_CHECKING:
    from itd_pin.control.sensing.imu import Imu
    from itd_pin.control.sensing.measured import BaseSensor
    from itd_pin.control.sensing.protocol import BaseSensing
    from itd_pin.control.sensing.tracker import OpticalTracker
    from itd_pin.estimation.eskf import EstimatorConfig


def _estimator(
    measured: BaseSensor | None,
    imu: Imu | None,
    tracker: OpticalTracker | None,
    config: EstimatorConfig | None,
) -> BaseSensing:
    """The ``estimator`` member: the filter on ``imu`` (default: tactical grade) and
    ``tracker`` (default: 100 Hz, 10 ms) with ``config`` (default settings)."""
    from itd_pin.control.sensing.imu import Imu
    from itd_pin.control.sensing.tracker import OpticalTracker
    from itd_pin.estimation.eskf import EstimatedBase, EstimatorConfig

    return EstimatedBase(
        imu or Imu.tactical(), tracker or OpticalTracker(), config or EstimatorConfig()
    )


if "estimator" not in base_sensing_names():  # a reload keeps the user's replacement
    register_base_sensing("estimator", _estimator)

BASE_SENSING: tuple[str, ...] = base_sensing_names()
"""The shipped base sensings, in order. ``ideal``: the true base state, no delay;
``measured``: the true state delayed, with the noise and errors of a :class:`BaseSensor
<itd_pin.control.sensing.measured.BaseSensor>` (the paper's model, the default);
``tracker``: the optical tracker alone; ``estimator``: IMU + tracker + Kalman filter."""

__all__ = [
    "BASE_SENSING",
    "base_sensing",
    "base_sensing_names",
    "register_base_sensing",
    "unregister_base_sensing",
]
