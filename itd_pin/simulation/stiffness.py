r"""How stiff the actuators' friction makes the plant, and the fixed step that resolves it.

The smoothed Coulomb friction (:class:`~itd_pin.simulation.friction.Friction`) is a stiff
damper near rest: its slope

.. math::

    \frac{\partial |F_f|}{\partial \dot q_a} = c
        + \frac{F_c + F_s e^{-(\dot q_a / v_{st})^2}}{v_s \cosh^2(\dot q_a / v_s)}
        - \frac{2 \dot q_a F_s}{v_{st}^2} e^{-(\dot q_a / v_{st})^2} \tanh(\dot q_a / v_s)

is ``c + (F_c + F_s) / v_s`` at rest, 202 N s/m for the slider's defaults. Against the
closure-reduced actuator inertia ``M_a`` (:meth:`ClosedChain.actuator_mass_matrix
<itd_pin.model.chain.ClosedChain.actuator_mass_matrix>`, root held) its fastest rate is
``λ = max |eig(M_a⁻¹ diag(slope))|`` (:func:`friction_rate`): 690 1/s on the ITD II's
0.38 kg sliders, 16 500 1/s on the Gough–Stewart's light legs. An explicit fixed-step
Runge–Kutta is stable on it only for ``h λ`` up to its bound on the negative real axis
(:func:`~itd_pin.numerics.stability.real_stability_bound`: RK4 2.785, RK3 2.513); past it
the run chatters, bounded only by the tanh, and nothing says so. :func:`check_step` is the
plant's refusal of such a step (:class:`~itd_pin.simulation.plant.Plant` calls it at
construction, or at its first step when built with ``stepping=False`` to be linearised);
the adaptive members (:mod:`~itd_pin.simulation.adaptive`) control their
local error, shortening their sub-steps on a stiff damper, and are exempt.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.numerics.stability import real_stability_bound
from itd_pin.simulation.adaptive import adaptive_scheme

if TYPE_CHECKING:
    from itd_pin.model.chain import ClosedChain
    from itd_pin.simulation.friction import Friction


def friction_slope(friction: Friction, actuator_velocity: np.ndarray | float = 0.0) -> np.ndarray:
    """(n_a,) [N s/m or N m s/rad] ``∂|F_f|/∂q̇_a`` of each actuator at ``actuator_velocity``
    [m/s or rad/s] (module docstring; at rest ``viscous + (coulomb + stribeck) /
    smoothing_velocity``, its largest value when the Stribeck term is zero)."""
    v = np.asarray(actuator_velocity, dtype=float)
    vs, vst = friction.smoothing_velocity, friction.stribeck_velocity
    decay = np.exp(-((v / vst) ** 2))
    static = friction.coulomb + friction.stribeck * decay
    return (
        friction.viscous
        + static / (vs * np.cosh(v / vs) ** 2)
        - 2.0 * v * friction.stribeck * decay / vst**2 * np.tanh(v / vs)
    )


def friction_rate(
    friction: Friction | None,
    inverse_mass: np.ndarray,
    actuator_velocity: np.ndarray | float = 0.0,
) -> float:
    """[1/s] the fastest rate ``friction`` sets on actuators of inverse inertia
    ``inverse_mass`` (n_a, n_a; ``M_a⁻¹``, or a linearised plant's force gain) at
    ``actuator_velocity``: ``max |eig(M_a⁻¹ diag(slope))|`` (:func:`friction_slope`). 0 without
    friction.

    Raises:
        InvalidInputError: ``friction``'s coefficients are not one or ``n_a`` numbers.
    """
    if friction is None:
        return 0.0
    gain = np.asarray(inverse_mass, dtype=float)
    slope = friction_slope(friction.sized(gain.shape[0]), actuator_velocity)
    return float(np.abs(np.linalg.eigvals(gain * slope[None, :])).max())


def chain_friction_rate(
    chain: ClosedChain,
    friction: Friction | None,
    q: np.ndarray | None = None,
    actuator_velocity: np.ndarray | float = 0.0,
) -> float:
    """[1/s] :func:`friction_rate` on ``chain``'s actuators at configuration ``q`` (default its
    reference assembly, ``chain.q_reference``), ``M_a`` its actuator-space inertia with the
    root held. 0 without friction (nothing is computed).

    Raises:
        InvalidInputError: ``q`` of the wrong size, or ``friction`` not sized for the chain.
    """
    if friction is None:
        return 0.0
    mass = chain.actuator_mass_matrix(chain.q_reference if q is None else q)
    return friction_rate(friction, np.linalg.inv(mass), actuator_velocity)


def stable_step(method: str, rate: float) -> float:
    """[s] the longest fixed step of integrator ``method`` stable on a damper of ``rate``
    [1/s]: its :func:`~itd_pin.numerics.stability.real_stability_bound` over ``rate``
    (``inf`` for a rate of 0 or an adaptive member)."""
    if adaptive_scheme(method) is not None or not rate > 0:
        return float("inf")
    return real_stability_bound(method) / rate


def sample_substep(sample_time: float, rate: float, method: str) -> float:
    """[s] the controller's ``sample_time`` over the fewest whole sub-steps that ``method``
    is stable for on a damper of ``rate`` [1/s] (:func:`stable_step`; the sample itself
    where it is stable): the plant step that resolves the friction and keeps one
    controller sample a whole number of plant steps."""
    bound = real_stability_bound(method) if adaptive_scheme(method) is None else float("inf")
    n = max(1, math.ceil(sample_time * rate / bound)) if rate > 0 else 1
    while sample_time / n * rate > bound:  # the rounding of the division
        n += 1
    return sample_time / n


def check_step(chain: ClosedChain, friction: Friction | None, step: float, method: str) -> float:
    """Refuse a fixed plant ``step`` [s] of ``method`` that the chain's friction makes
    unstable (``step · λ`` past the scheme's real-axis bound, ``λ`` :func:`chain_friction_rate`
    at the reference assembly and at rest, where the friction is stiffest).

    Free without friction (returns at once) and for an adaptive ``method``; with friction
    one actuator-space inertia (a ``crba`` and the closure Jacobian).

    Returns:
        λ [1/s] (0 without friction or for an adaptive method).

    Raises:
        InvalidInputError: (argument ``step``) the step is past the bound: the message names
            the step, λ, the largest stable step and the fix.
    """
    if friction is None or adaptive_scheme(method) is not None:
        return 0.0
    rate = chain_friction_rate(chain, friction)
    bound = real_stability_bound(method)
    if step * rate > bound:
        raise InvalidInputError(
            "step",
            f"a plant step of {step:.6g} s is past {method}'s stability with this friction: "
            f"its fastest rate at rest is {rate:.4g} 1/s (the friction's slope over the "
            f"actuators' inertia), step x rate = {step * rate:.3g} > {bound:.4g} (the "
            "scheme's bound on the negative real axis), and the run would chatter; the "
            f"largest stable step is {bound / rate:.4g} s: pass PlantConfig(step=...) at most "
            "that (on the command line --plant-step), e.g. the controller's sample over "
            "enough whole sub-steps",
        )
    return rate


__all__ = [
    "chain_friction_rate",
    "check_step",
    "friction_rate",
    "friction_slope",
    "sample_substep",
    "stable_step",
]
