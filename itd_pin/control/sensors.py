"""The sensors of a simulation: its sensor set (:class:`Sensors`), and every sensor by
the name it had when this was one module.

The members live one per module in :mod:`itd_pin.control.sensing`: the base-sensing
protocol (:class:`BaseSensing`; by name: the registry,
:func:`~itd_pin.control.sensing.registry.base_sensing`), the base's measured motion
(:class:`BaseSensor`), the IMU (:class:`Imu`), the optical tracker
(:class:`OpticalTracker`, :class:`TrackerBase`) and the actuators' encoders
(:class:`ActuatorSensor`, whose old name ``SliderSensor`` is kept, deprecated).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from itd_pin.control.sensing.actuators import ActuatorSensor
from itd_pin.control.sensing.grades import IMU_GRADES
from itd_pin.control.sensing.imu import BIAS_CORRELATION_TIME, GRAVITY_WORLD, Imu, ImuSamples
from itd_pin.control.sensing.measured import PAPER_ACCEL_NOISE, PAPER_GYRO_NOISE, BaseSensor
from itd_pin.control.sensing.protocol import BaseSensing, is_base_sensing
from itd_pin.control.sensing.tracker import OpticalTracker, TrackerBase, TrackerSamples
from itd_pin.exceptions import InvalidInputError


def _deprecated(old: str, new: str) -> None:
    warnings.warn(f"{old} is deprecated; use {new}", DeprecationWarning, stacklevel=3)


@dataclass(frozen=True, eq=False, init=False)
class Sensors:
    """The sensor set of a simulation.

    ``base`` is the base sensing (:class:`BaseSensing`: ``measure(motion, times, rng) ->
    BodyState``, ``settings() -> dict``, ``noise() -> dict``, ``delay`` [s]) —
    :class:`BaseSensor` (``ideal`` with no delay, ``measured``), :class:`TrackerBase`
    (``tracker``) or :class:`itd_pin.estimation.EstimatedBase` (``estimator``);
    ``actuators`` the actuators' encoders (:class:`ActuatorSensor`).

    Args:
        base: the base sensing (default: :class:`BaseSensor`, one 1 ms sample of delay).
        actuators: the actuators' encoders (default: ideal).
        sliders: deprecated name of ``actuators``.

    Raises:
        InvalidInputError: ``base`` is no base sensing, ``actuators`` no
            :class:`ActuatorSensor`, or both ``actuators`` and ``sliders`` are given.
    """

    base: BaseSensing
    actuators: ActuatorSensor

    def __init__(
        self,
        base: BaseSensing | None = None,
        actuators: ActuatorSensor | None = None,
        *,
        sliders: ActuatorSensor | None = None,
    ) -> None:
        if sliders is not None:
            _deprecated("Sensors(sliders=...)", "Sensors(actuators=...)")
            if actuators is not None:
                raise InvalidInputError(
                    "sliders", "give actuators= only (sliders= is its old name)"
                )
            actuators = sliders
        base = BaseSensor() if base is None else base
        actuators = ActuatorSensor() if actuators is None else actuators
        if not is_base_sensing(base) or not isinstance(actuators, ActuatorSensor):
            raise InvalidInputError(
                "sensors",
                "expected a base sensing (BaseSensing: measure, settings, noise, delay) and an "
                "ActuatorSensor",
            )
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "actuators", actuators)

    @property
    def sliders(self) -> ActuatorSensor:
        """Deprecated name of ``actuators``."""
        _deprecated("Sensors.sliders", "Sensors.actuators")
        return self.actuators


def __getattr__(name: str):
    if name == "SliderSensor":  # the old name (PEP 562: warns where it is used)
        _deprecated("SliderSensor", "ActuatorSensor")
        return ActuatorSensor
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BIAS_CORRELATION_TIME",
    "GRAVITY_WORLD",
    "IMU_GRADES",
    "PAPER_ACCEL_NOISE",
    "PAPER_GYRO_NOISE",
    "ActuatorSensor",
    "BaseSensing",
    "BaseSensor",
    "Imu",
    "ImuSamples",
    "OpticalTracker",
    "Sensors",
    "TrackerBase",
    "TrackerSamples",
    "is_base_sensing",
]
