"""The base sensings by name: the ``--base-sensing`` choices, one registry.

A base sensing (:class:`~itd_pin.control.sensing.protocol.BaseSensing`) is what the
closed loop plans the base's states from; the loop never asks which member it holds.
Each member is registered under a name with a factory ``factory(measured, imu, tracker,
config) -> BaseSensing`` that builds it from :func:`base_sensing`'s parts (each ``None``
where the caller gave none: the member's default). :func:`register_base_sensing` adds one,
:func:`base_sensing_names` lists them and :func:`base_sensing` is the one validation of a
name.

This module registers the members of the control layer (``ideal``, ``measured``,
``tracker``: :data:`BASE_SENSING`). The ``estimator`` member (IMU + tracker + Kalman
filter) sits above it, in :mod:`itd_pin.estimation.sensing`, which registers it on import
and is the entry point that holds every shipped member (``itd_pin.base_sensing``, the
CLI's choices): the filter reads the sensors of this package, so this package names
nothing of the estimator (tests/test_layering.py: no folder circle).

The module imports no member at its top (each factory imports its own), so the names are
read cheaply (a CLI's ``--help`` loads no Pinocchio).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from itd_pin._registry import Registry
from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    from itd_pin.control.sensing.imu import Imu
    from itd_pin.control.sensing.measured import BaseSensor
    from itd_pin.control.sensing.protocol import BaseSensing
    from itd_pin.control.sensing.tracker import OpticalTracker

Factory = Callable[["BaseSensor | None", "Imu | None", "OpticalTracker | None", Any], "BaseSensing"]
"""``factory(measured, imu, tracker, config) -> BaseSensing``: a member built from
:func:`base_sensing`'s parts (``None``: not given; ``config`` is a member's own settings,
e.g. the estimator's :class:`~itd_pin.estimation.eskf.EstimatorConfig`, passed through)."""


def _ideal(measured, imu, tracker, config) -> BaseSensing:
    from itd_pin.control.sensing.measured import BaseSensor

    return BaseSensor(delay=0.0)


def _measured(measured, imu, tracker, config) -> BaseSensing:
    from itd_pin.control.sensing.measured import BaseSensor

    return measured or BaseSensor()


def _tracker(measured, imu, tracker, config) -> BaseSensing:
    from itd_pin.control.sensing.tracker import OpticalTracker, TrackerBase

    return TrackerBase(tracker or OpticalTracker())


_MEMBERS: Registry[Factory] = Registry("base sensing", "base_sensing")
for _name, _factory in (
    ("ideal", _ideal),
    ("measured", _measured),
    ("tracker", _tracker),
):
    _MEMBERS.add(_name, _factory)

BASE_SENSING: tuple[str, ...] = _MEMBERS.names()
"""The control layer's base sensings. ``ideal``: the true base state, no delay;
``measured``: the true state delayed, with the noise and errors of a :class:`BaseSensor
<itd_pin.control.sensing.measured.BaseSensor>` (the paper's model, the default);
``tracker``: the optical tracker alone. Every shipped one, ``estimator`` (IMU + tracker +
Kalman filter) included: :data:`itd_pin.estimation.sensing.BASE_SENSING`."""


def register_base_sensing(name: str, factory: Factory, replace: bool = False) -> None:
    """Make ``name`` a base sensing (a ``--base-sensing`` choice) built by ``factory``.

    Args:
        name: the member's name (a non-empty str).
        factory: ``factory(measured, imu, tracker, config) -> BaseSensing``.
        replace: allow replacing a name registered before.

    Raises:
        InvalidInputError: an empty name, a factory that is not callable, or a name
            registered before (without ``replace``).
    """
    if not callable(factory):
        raise InvalidInputError("factory", f"expected a callable, got {type(factory).__name__}")
    _MEMBERS.add(name, factory, replace)


def unregister_base_sensing(name: str) -> None:
    """Remove the base sensing ``name``.

    Raises:
        InvalidInputError: ``name`` is not registered.
    """
    _MEMBERS.remove(name)


def base_sensing_names() -> tuple[str, ...]:
    """The registered base sensings' names, in registration order."""
    return _MEMBERS.names()


def base_sensing(
    kind: str = "measured",
    measured: BaseSensor | None = None,
    imu: Imu | None = None,
    tracker: OpticalTracker | None = None,
    config: Any = None,
) -> BaseSensing:
    """The base sensing named ``kind`` (one of :func:`base_sensing_names`; ``estimator`` once
    :mod:`itd_pin.estimation` is imported, as its entry point
    :func:`itd_pin.estimation.sensing.base_sensing` does).

    Args:
        kind: the choice.
        measured: the :class:`BaseSensor <itd_pin.control.sensing.measured.BaseSensor>` of
            ``measured`` (default: one 1 ms sample of delay).
        imu: the IMU of ``estimator`` (default: tactical grade).
        tracker: the tracker of ``tracker`` and ``estimator`` (default: 100 Hz, 10 ms).
        config: a member's own settings, passed to its factory (``estimator``: an
            :class:`~itd_pin.estimation.eskf.EstimatorConfig`).

    Raises:
        InvalidInputError: unknown ``kind``, or a registered factory that built no base
            sensing.
    """
    from itd_pin.control.sensing.protocol import is_base_sensing

    factory = _MEMBERS.get(kind)
    member = factory(measured, imu, tracker, config)
    if not is_base_sensing(member):
        raise InvalidInputError(
            "base_sensing",
            f"{kind!r} built a {type(member).__name__}, not a base sensing (BaseSensing: "
            "measure, settings, noise, delay)",
        )
    return member


__all__ = [
    "BASE_SENSING",
    "Factory",
    "base_sensing",
    "base_sensing_names",
    "register_base_sensing",
    "unregister_base_sensing",
]
