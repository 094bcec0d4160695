"""The base-sensing choice of a simulation, by name (``--base-sensing`` on the command line)."""

from __future__ import annotations

from itd_pin.control.sensors import BaseSensing, BaseSensor, Imu, OpticalTracker, TrackerBase
from itd_pin.estimation.eskf import EstimatedBase, EstimatorConfig
from itd_pin.exceptions import InvalidInputError

_MEMBERS = {
    "ideal": lambda measured, imu, tracker, config: BaseSensor(delay=0.0),
    "measured": lambda measured, imu, tracker, config: measured or BaseSensor(),
    "tracker": lambda measured, imu, tracker, config: TrackerBase(tracker or OpticalTracker()),
    "estimator": lambda measured, imu, tracker, config: EstimatedBase(
        imu or Imu.tactical(), tracker or OpticalTracker(), config or EstimatorConfig()
    ),
}
"""The base sensings by name: each builds its member from :func:`base_sensing`'s parts."""

BASE_SENSING: tuple[str, ...] = tuple(_MEMBERS)
"""``ideal``: the true base state, no delay; ``measured``: the true state delayed, with
the noise and errors of a :class:`BaseSensor` (the paper's model, the default);
``tracker``: the optical tracker alone; ``estimator``: IMU + tracker + Kalman filter."""


def base_sensing(
    kind: str = "measured",
    measured: BaseSensor | None = None,
    imu: Imu | None = None,
    tracker: OpticalTracker | None = None,
    config: EstimatorConfig | None = None,
) -> BaseSensing:
    """The base sensing named ``kind`` (one of :data:`BASE_SENSING`).

    Args:
        kind: the choice.
        measured: the :class:`BaseSensor` of ``measured`` (default: one 1 ms sample of delay).
        imu: the IMU of ``estimator`` (default: tactical grade).
        tracker: the tracker of ``tracker`` and ``estimator`` (default: 100 Hz, 10 ms).
        config: the filter settings of ``estimator``.

    Raises:
        InvalidInputError: unknown ``kind``.
    """
    member = _MEMBERS.get(kind) if isinstance(kind, str) else None
    if member is None:
        raise InvalidInputError("base_sensing", f"expected one of {BASE_SENSING}, got {kind!r}")
    return member(measured, imu, tracker, config)
