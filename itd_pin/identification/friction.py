r"""Actuator friction as regressor columns: the plant's model, linear in its coefficients.

Per actuated axis *i* with velocity :math:`v_i` relative to the base, the force
the motor spends on friction is (the plant's
:class:`~itd_pin.simulation.plant.Friction`, sign reversed: it is what the
motor must *supply*):

.. math::
    F_{f,i} = b_i v_i + \left(c_i + s_i e^{-(v_i/v_s)^2}\right) \tanh(v_i / v_\epsilon)

viscous :math:`b_i` [N s/m], Coulomb :math:`c_i` [N], optional Stribeck excess
:math:`s_i` [N]. The shape constants — the tanh smoothing velocity
:math:`v_\epsilon` and the Stribeck velocity :math:`v_s` — are fixed, so the
force is linear in :math:`(b_i, c_i, s_i)`: each is one regressor column that
is non-zero only on axis *i*'s row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    from itd_pin.simulation.friction import Friction

KINDS_BASIC = ("viscous", "coulomb")
KINDS_STRIBECK = ("viscous", "coulomb", "stribeck")


@dataclass(frozen=True)
class FrictionModel:
    """The fixed shape of the friction columns.

    Attributes:
        smoothing_velocity: [m/s] :math:`v_\\epsilon` of the Coulomb tanh (the plant's
            ``Friction.smoothing_velocity``).
        stribeck_velocity: [m/s] :math:`v_s`, or ``None`` for no Stribeck column.
    """

    smoothing_velocity: float = 1e-3
    stribeck_velocity: float | None = None

    def __post_init__(self) -> None:
        for name in ("smoothing_velocity", "stribeck_velocity"):
            value = getattr(self, name)
            if name == "stribeck_velocity" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidInputError(name, f"expected a number [m/s], got {value!r}")
            if not (np.isfinite(value) and value > 0):
                raise InvalidInputError(name, f"must be > 0 m/s, got {value}")

    @property
    def kinds(self) -> tuple[str, ...]:
        """Coefficient kinds per axis, in column order."""
        return KINDS_BASIC if self.stribeck_velocity is None else KINDS_STRIBECK

    def names(self, n_axes: int) -> list[str]:
        """Column names, axis-major: ``viscous[0], coulomb[0], ..., viscous[1], ...``."""
        return [f"{k}[{i}]" for i in range(n_axes) for k in self.kinds]

    def columns(self, velocity: np.ndarray) -> np.ndarray:
        """Friction regressor (..., n_a, n_a * k) for actuated velocities (..., n_a) [m/s]."""
        v = np.asarray(velocity, dtype=float)
        n_a = v.shape[-1]
        k = len(self.kinds)
        shape = np.tanh(v / self.smoothing_velocity)
        per_kind = [v, shape]
        if self.stribeck_velocity is not None:
            per_kind.append(shape * np.exp(-((v / self.stribeck_velocity) ** 2)))
        out = np.zeros((*v.shape, n_a * k))
        axes = np.arange(n_a)
        for j, col in enumerate(per_kind):
            out[..., axes, axes * k + j] = col
        return out

    def coefficients(self, friction: Friction | None) -> np.ndarray | None:
        """Coefficient vector (axis-major, :meth:`names` order) of a plant ``Friction``
        (``None`` for ``None``).

        Raises:
            InvalidInputError: its smoothing velocity differs from this model's, or it has
                a Stribeck term this model has no column for.
        """
        if friction is None:
            return None
        if not np.isclose(friction.smoothing_velocity, self.smoothing_velocity, rtol=1e-12):
            raise InvalidInputError(
                "friction",
                f"smoothing velocity {friction.smoothing_velocity} m/s differs from the "
                f"regressor's {self.smoothing_velocity} m/s",
            )
        parts = [friction.viscous, friction.coulomb]
        if self.stribeck_velocity is not None:
            if not np.isclose(friction.stribeck_velocity, self.stribeck_velocity, rtol=1e-12):
                raise InvalidInputError(
                    "friction",
                    f"Stribeck velocity {friction.stribeck_velocity} m/s differs from the "
                    f"regressor's {self.stribeck_velocity} m/s",
                )
            parts.append(friction.stribeck)
        elif np.any(friction.stribeck):
            raise InvalidInputError(
                "friction", "the friction has a Stribeck term: set stribeck_velocity"
            )
        return np.column_stack(parts).ravel()

    def force(self, coefficients: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """(..., n_a) [N] friction force the motors supply at actuated velocities [m/s]."""
        return self.columns(velocity) @ np.asarray(coefficients, dtype=float)
