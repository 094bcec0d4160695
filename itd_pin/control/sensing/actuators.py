"""The actuators' local encoders: the actuated joints' position and velocity in the
chain's own units (metres for a prismatic joint, radians for a revolute one), with
optional white noise and quantisation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin._validation import finite_real
from itd_pin.exceptions import InvalidInputError


@dataclass(frozen=True, eq=False)
class ActuatorSensor:
    """The actuators' local encoders: each actuated joint's position and velocity, in the
    chain's own units (``u`` below: m for a prismatic joint, rad for a revolute one).

    Attributes:
        position_noise: [u] σ of white noise.
        velocity_noise: [u/s] σ of white noise.
        position_resolution: [u] quantisation step (0: none).
        velocity_resolution: [u/s] quantisation step (0: none).
    """

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    position_resolution: float = 0.0
    velocity_resolution: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "position_noise",
            "velocity_noise",
            "position_resolution",
            "velocity_resolution",
        ):
            value = getattr(self, name)
            if finite_real(value) is None or value < 0:
                raise InvalidInputError(name, f"must be a finite number >= 0, got {value}")

    @property
    def ideal(self) -> bool:
        """No noise and no quantisation: :meth:`measure` returns the true values."""
        return not (
            self.position_noise
            or self.velocity_noise
            or self.position_resolution
            or self.velocity_resolution
        )

    def measure(
        self, q: np.ndarray, qd: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(q [u], qd [u/s])`` of the actuated joints (true ``q``, ``qd``; every
        draw from ``rng``)."""
        q = np.array(q, dtype=float)
        qd = np.array(qd, dtype=float)
        if self.position_noise:
            q = q + self.position_noise * rng.standard_normal(q.shape)
        if self.velocity_noise:
            qd = qd + self.velocity_noise * rng.standard_normal(qd.shape)
        if self.position_resolution:
            q = np.round(q / self.position_resolution) * self.position_resolution
        if self.velocity_resolution:
            qd = np.round(qd / self.velocity_resolution) * self.velocity_resolution
        return q, qd
