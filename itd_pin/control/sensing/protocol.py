"""The base-sensing protocol: what the closed loop asks of the base states it plans from."""

from __future__ import annotations

import numpy as np

from itd_pin._validation import finite_real
from itd_pin.motion.base import Motion
from itd_pin.state import BodyState


class BaseSensing:
    """What the closed loop asks of a base sensing: the base class of the ``--base-sensing``
    choices (:class:`~itd_pin.control.sensing.measured.BaseSensor`: ``ideal``,
    ``measured``; :class:`~itd_pin.control.sensing.tracker.TrackerBase`: ``tracker``;
    :class:`itd_pin.estimation.EstimatedBase`: ``estimator``;
    :func:`~itd_pin.control.sensing.registry.base_sensing` builds one by name, and
    :func:`~itd_pin.control.sensing.registry.register_base_sensing` names a new one). A
    new sensing subclasses it (or provides the same four members): the loop never asks
    which one it holds.

    Attributes:
        delay: [s] pure delay of the measured states, a whole number of plant steps
            (checked by the simulation); 0 for a sensing that models its own latency.
    """

    delay: float = 0.0

    def measure(self, motion: Motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
        """The base states (batched, world) the controller plans from, at ``times`` [s]
        of the true ``motion``, every random draw from ``rng``."""
        raise NotImplementedError

    def settings(self) -> dict:
        """JSON-serialisable description (a run's ``settings["base_sensing"]``)."""
        raise NotImplementedError

    def sample_times(self, motion: Motion, times: np.ndarray) -> np.ndarray | None:
        """The instants [s] at which :meth:`measure` evaluates the true ``motion`` in one
        batch for the controller ``times`` (so that the loop evaluates the hand's motion
        once per run, there among its other instants); ``None``: it samples on its own."""
        return None

    def noise(self) -> dict:
        """The white noise added to the true state's inertial signals, for a run's
        settings: ``accel_noise_m_s2`` [m/s^2], ``gyro_noise_rad_s`` [rad/s] (``None``:
        not modelled so; the tracker and the IMU have their own noise models)."""
        return {"accel_noise_m_s2": None, "gyro_noise_rad_s": None}


def is_base_sensing(obj: object) -> bool:
    """Whether ``obj`` provides what the loop asks of a base sensing: ``measure``,
    ``settings`` and ``noise`` callables and a finite ``delay`` [s]."""
    return (
        all(callable(getattr(obj, name, None)) for name in ("measure", "settings", "noise"))
        and finite_real(getattr(obj, "delay", None)) is not None
    )
