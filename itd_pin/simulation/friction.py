"""Actuator friction of the plant: :class:`Friction` (viscous, smoothed Coulomb, Stribeck).

Its defaults are a prismatic slider's (N s/m, N, m/s); :meth:`Friction.revolute` is their
counterpart for a revolute actuator (N m s/rad, N m, rad/s)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.exceptions import InvalidInputError


@dataclass(frozen=True, eq=False)
class Friction:
    """Actuator friction: viscous plus smoothed Coulomb, optionally Stribeck.

    ``F_friction = -(viscous v + (coulomb + stribeck exp(-(v / stribeck_velocity)²))
    tanh(v / smoothing_velocity))`` on each actuator, ``v`` its actuated joint's velocity
    (relative to the joint's parent body; :mod:`itd_pin.identification.friction` has the
    same model as regressor columns).

    Each coefficient is one number for every actuator or one per actuator (``(n_a,)``);
    the plant checks the size against its chain (:meth:`sized`).

    The defaults (2 N s/m, 0.2 N, 1 mm/s) are a prismatic slider's; on a revolute actuator
    the same numbers would read as 2 N m s/rad and 0.2 N m, far more than a small motor's:
    use :meth:`revolute` there.

    Attributes:
        viscous: [N s/m] (revolute: [N m s/rad]), scalar or (n_a,).
        coulomb: [N] ([N m]), scalar or (n_a,).
        smoothing_velocity: [m/s] ([rad/s]) velocity scale of the tanh (> 0).
        stribeck: [N] ([N m]) static friction in excess of Coulomb (default 0: none).
        stribeck_velocity: [m/s] ([rad/s]) velocity scale of the Stribeck decay (> 0).
    """

    viscous: np.ndarray = 2.0
    coulomb: np.ndarray = 0.2
    smoothing_velocity: float = 1e-3
    stribeck: np.ndarray = 0.0
    stribeck_velocity: float = 1e-2

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb", "stribeck"):
            value = getattr(self, name)
            try:
                arr = np.array(value, dtype=float)
            except (TypeError, ValueError):
                raise InvalidInputError(name, f"expected numbers, got {value!r}") from None
            if arr.ndim > 1 or not np.all(np.isfinite(arr)):
                raise InvalidInputError(
                    name, f"expected a finite number or one per actuator, got {value!r}"
                )
            if np.any(arr < 0):
                raise InvalidInputError(name, f"friction coefficients must be >= 0, got {arr}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not self.smoothing_velocity > 0:
            raise InvalidInputError(
                "smoothing_velocity", f"must be > 0 m/s, got {self.smoothing_velocity}"
            )
        if not self.stribeck_velocity > 0:
            raise InvalidInputError(
                "stribeck_velocity", f"must be > 0 m/s, got {self.stribeck_velocity}"
            )

    @classmethod
    def revolute(cls, lever_arm_m: float = 0.1) -> Friction:
        """The defaults' counterpart on a revolute actuator: the slider's friction force felt
        at ``lever_arm_m`` from the axis (0.1 m: the Delta example's arm), i.e.
        ``viscous · r²`` [N m s/rad], ``coulomb · r`` [N m] and the velocity scales over ``r``
        [rad/s]; at 0.1 m, 0.02 N m s/rad + 0.02 N m Coulomb smoothed over 0.01 rad/s.

        Raises:
            InvalidInputError: ``lever_arm_m`` not a finite number > 0.
        """
        r = lever_arm_m
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0 < r < np.inf:
            raise InvalidInputError("lever_arm_m", f"must be a finite number > 0 m, got {r!r}")
        return cls(
            viscous=cls.viscous * r * r,
            coulomb=cls.coulomb * r,
            smoothing_velocity=cls.smoothing_velocity / r,
            stribeck=cls.stribeck * r,
            stribeck_velocity=cls.stribeck_velocity / r,
        )

    def sized(self, n: int) -> Friction:
        """The same friction with every coefficient as an (n,) array (one per actuator).

        Raises:
            InvalidInputError: a coefficient has another number of entries.
        """
        out = {}
        for name in ("viscous", "coulomb", "stribeck"):
            arr = getattr(self, name)
            if arr.ndim == 1 and arr.size != n:
                raise InvalidInputError(
                    name, f"{arr.size} coefficients for a chain with {n} actuators"
                )
            out[name] = np.broadcast_to(arr, (n,)).copy()
        return Friction(
            smoothing_velocity=self.smoothing_velocity,
            stribeck_velocity=self.stribeck_velocity,
            **out,
        )

    def force(self, actuator_velocity: np.ndarray) -> np.ndarray:
        """Friction force on each actuator [N or N m] for its velocity [m/s or rad/s]."""
        static = self.coulomb
        if self.stribeck.any():
            static = static + self.stribeck * np.exp(
                -((actuator_velocity / self.stribeck_velocity) ** 2)
            )
        return -(
            self.viscous * actuator_velocity
            + static * np.tanh(actuator_velocity / self.smoothing_velocity)
        )
