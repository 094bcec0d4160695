r"""Linear stability of the plant's explicit Runge–Kutta tableaux on the negative real axis.

On the test equation :math:`\dot y = \lambda y` one step of a Runge–Kutta scheme
(Butcher tableau ``A``, ``b``) multiplies ``y`` by its stability function

.. math::

    R(z) = 1 + z\, b^T (I - z A)^{-1} \mathbb{1}, \qquad z = h \lambda

(Hairer & Wanner, *Solving ODEs II*, eq. IV.2.10); for an explicit scheme ``A`` is strictly
lower triangular, so ``R`` is the polynomial :math:`1 + \sum_{k \ge 1} (b^T A^{k-1}
\mathbb{1})\, z^k` of degree at most ``s``. A damper of rate ``λ`` (a real, negative
eigenvalue ``-λ`` of the dynamics: the smoothed Coulomb friction near rest,
:mod:`itd_pin.simulation.stiffness`) decays under the scheme only while
:math:`|R(-h\lambda)| \le 1`: past that the run oscillates step to step and grows (it chatters,
bounded only by the non-linearity, and silently). :func:`real_stability_bound` is the end of
that interval, from the tableau itself, so a registered tableau has its own: classical RK4
2.7853, Kutta's RK3 2.5127, Euler 2.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from itd_pin.numerics.runge_kutta import Tableau, integrator

_ROOT_TOL = 1e-9
"""Relative imaginary part below which a root of ``R(-x) = ±1`` is taken as real."""


def stability_polynomial(tableau: Tableau) -> np.ndarray:
    r"""The coefficients ``(r_0, r_1, ..., r_s)`` of ``tableau``'s stability function
    :math:`R(z) = \sum_k r_k z^k` (``r_0 = 1``, ``r_k = b^T A^{k-1} \mathbb{1}`` with the weights
    over their denominator: the expansion of :math:`1 + z b^T (I - zA)^{-1} \mathbb{1}`, exact
    for an explicit scheme, whose ``A`` is nilpotent)."""
    s = tableau.stages
    a = np.zeros((s, s))
    for i, row in enumerate(tableau.a, start=1):
        a[i, : len(row)] = row
    b = np.asarray(tableau.b, dtype=float) / tableau.b_denominator
    coef = [1.0]
    power = np.ones(s)  # A^{k-1} 1
    for _ in range(s):
        coef.append(float(b @ power))
        power = a @ power
    return np.array(coef)


def _real_stability_bound(coef: tuple[float, ...]) -> float:
    poly = np.polynomial.Polynomial(coef)
    on_axis = poly(np.polynomial.Polynomial([0.0, -1.0]))  # R(-x)
    ends = [0.0]
    for shifted in (on_axis - 1.0, on_axis + 1.0):
        if shifted.degree() < 1:
            continue
        for root in shifted.roots():
            if abs(root.imag) <= _ROOT_TOL * max(1.0, abs(root.real)) and root.real > 0:
                ends.append(float(root.real))
    ends = sorted(set(ends))
    # |R(-x)| - 1 changes sign only at these ends: the first gap where it is > 0 ends the interval
    for lo, hi in zip(ends, [*ends[1:], ends[-1] + 1.0], strict=True):
        if abs(on_axis(0.5 * (lo + hi))) > 1.0:
            return lo
    return float("inf")  # pragma: no cover (R(-x) of a consistent scheme grows without bound)


def real_stability_bound(tableau: Tableau | str) -> float:
    """The largest ``x`` with ``|R(-y)| <= 1`` for every ``y`` in ``[0, x]``: the longest step
    ``h`` an explicit ``tableau`` (or a registered integrator's name) is stable for on a damper
    of rate ``λ`` [1/s] is ``x / λ``. Computed from the tableau's coefficients (the real
    positive roots of ``R(-x) = ±1``), cached by its coefficients.

    Raises:
        InvalidInputError: a name that is no registered integrator.
    """
    if isinstance(tableau, str):
        tableau = integrator(tableau)
    return _cached_bound(tuple(stability_polynomial(tableau).tolist()))


@lru_cache(maxsize=64)
def _cached_bound(coef: tuple[float, ...]) -> float:
    return _real_stability_bound(coef)


__all__ = ["real_stability_bound", "stability_polynomial"]
