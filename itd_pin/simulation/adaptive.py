"""Adaptive members of the plant's integrator family: an embedded Runge–Kutta pair with
error control (scipy's :class:`~scipy.integrate.DOP853` or :class:`~scipy.integrate.RK45`
stepper), the closure projection of ``q`` and ``v`` after each accepted step.

``PlantConfig(method="dop853")`` (fixed root) makes every plant step of ``config.step``
one run of the pair over that interval: scipy chooses the sub-steps to its tolerance (the
scheme's ``rtol``, ``atol``) on the plant's own constrained acceleration
(:meth:`Plant.acceleration <itd_pin.simulation.plant.Plant.acceleration>`, Pinocchio's
``constraintDynamics``) in the plant's Munthe-Kaas form (the state is the increment
``θ`` of ``q = q₀ ⊕ θ`` and ``v``; ``θ``'s rate is ``J(θ)⁻¹ v``). After each accepted
sub-step the state is projected onto the closures (the plant's projection) and the pair
restarted from it with the step it proposed, so no sub-step leaves the closures. The
forces are held over the plant step, as for the fixed-step members; the record grid is
the plant's. For a motion that passes near a singular configuration (the zoo's
``5bar_linkage``) the pair shortens its steps where the fixed steps lose the energy.

:func:`register_adaptive` adds one with other tolerances; a hand-held root is refused
(its prescribed motion is sampled on the fixed half-step grid only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from itd_pin._registry import Registry
from itd_pin._validation import finite_real
from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    from itd_pin.simulation.plant import Plant

_SOLVERS = ("DOP853", "RK45")  # scipy.integrate's, imported when a step runs (not at parse)


@dataclass(frozen=True)
class AdaptiveScheme:
    """An embedded Runge–Kutta pair with error control, by scipy's stepper.

    Attributes:
        name: the registry's key (``PlantConfig(method=name)``).
        solver: ``"DOP853"`` (Dormand–Prince 8(5,3)) or ``"RK45"`` (Dormand–Prince 5(4)).
        rtol: relative tolerance of the local error (scipy's ``rtol``).
        atol: absolute tolerance [m, rad, m/s, rad/s] of the local error (scipy's ``atol``).
        summary: one line for help texts.

    Raises:
        InvalidInputError: (argument ``scheme``) an unknown solver, or a tolerance that is
            not a finite number > 0.
    """

    name: str
    solver: str = "DOP853"
    rtol: float = 1e-10
    atol: float = 1e-12
    summary: str = "adaptive Dormand-Prince 8(5,3), scipy's DOP853, rtol 1e-10"

    def __post_init__(self) -> None:
        if self.solver not in _SOLVERS:
            raise InvalidInputError(
                "scheme", f"{self.name!r}: solver must be one of {sorted(_SOLVERS)}"
            )
        for key in ("rtol", "atol"):
            value = getattr(self, key)
            if finite_real(value) is None or not value > 0:
                raise InvalidInputError(
                    "scheme", f"{self.name!r}: {key} must be > 0, got {value!r}"
                )


_ADAPTIVE: Registry[AdaptiveScheme] = Registry("adaptive integrator", "method")
"""The adaptive members by name (``PlantConfig(method=name)``)."""


def register_adaptive(scheme: AdaptiveScheme, replace: bool = False) -> AdaptiveScheme:
    """Make ``scheme`` a plant integrator: ``PlantConfig(method=scheme.name)``.

    Raises:
        InvalidInputError: not an :class:`AdaptiveScheme`, or its name is taken.
    """
    if not isinstance(scheme, AdaptiveScheme):
        raise InvalidInputError("scheme", f"expected an AdaptiveScheme, got {scheme!r}")
    return _ADAPTIVE.add(scheme.name, scheme, replace=replace, argument="scheme")


def adaptive_scheme(name: str) -> AdaptiveScheme | None:
    """The adaptive member ``name``, or ``None`` where ``name`` is not one (a tableau's)."""
    return _ADAPTIVE.get(name) if name in _ADAPTIVE else None


def adaptive_names() -> tuple[str, ...]:
    """The adaptive members' names, in registration order."""
    return _ADAPTIVE.names()


def adaptive_step(
    plant: Plant,
    q: np.ndarray,
    v: np.ndarray,
    t: float,
    forces: np.ndarray,
    scheme: AdaptiveScheme,
    error: type[Exception],
) -> tuple[np.ndarray, np.ndarray, float]:
    """One plant step of ``plant.config.step`` [s] from ``(q, v)`` at ``t`` with ``forces``
    held: accepted sub-steps of ``scheme``'s pair, each followed by the plant's projection.

    Args:
        plant: the :class:`~itd_pin.simulation.plant.Plant` (its acceleration, its
            Munthe-Kaas rate, its projection).
        error: the plant's
            :class:`~itd_pin.simulation.plant_config.IntegrationError` (passed in: the
            config module imports this one's registry).

    Returns:
        ``(q, v, closure_residual)`` at ``t + step``; ``plant.adaptive_substeps`` counts the
        accepted sub-steps so far.

    Raises:
        IntegrationError: a sub-step failed (scipy's message), drifted off the closures by
            more than ``config.max_drift``, or left a non-finite state.
    """
    import pinocchio as pin
    import scipy.integrate

    nv, end = plant.model.nv, float(plant.config.step)
    elapsed, residual = 0.0, 0.0
    first = getattr(plant, "_adaptive_h", None)
    q0 = q.copy()

    def rate(_t: float, y: np.ndarray) -> np.ndarray:
        theta, vel = y[:nv], y[nv:]
        q_stage = pin.integrate(plant.model, q0, theta)
        acc = plant.acceleration(q_stage, vel, forces)
        return np.concatenate([plant._theta_rate(q0, theta, vel), acc])

    while elapsed < end:
        remaining = end - elapsed
        if remaining <= 1e-12 * end:
            break
        solver = getattr(scipy.integrate, scheme.solver)(
            rate, 0.0, np.concatenate([np.zeros(nv), v]), remaining, rtol=scheme.rtol,
            atol=scheme.atol, first_step=None if first is None else min(first, remaining),
        )  # fmt: skip
        message = solver.step()
        if solver.status == "failed" or not np.all(np.isfinite(solver.y)):
            raise error(f"adaptive step failed: {message}", t + elapsed)
        q_new = pin.integrate(plant.model, q0, solver.y[:nv])
        q0, v, residual = plant._project(q_new, solver.y[nv:], t + elapsed)
        elapsed += solver.t
        first = solver.h_abs  # the step the pair proposes next
        plant.adaptive_substeps = getattr(plant, "adaptive_substeps", 0) + 1
    plant._adaptive_h = first
    return q0, v, residual
