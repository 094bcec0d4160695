"""The explicit Runge–Kutta tableaux' stability on the negative real axis
(:mod:`itd_pin.numerics.stability`): the bound from the tableau against the known values,
and that the bound is where stepping a damper ``y' = -λ y`` with the tableau's own stages
turns from decaying to growing."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.exceptions import InvalidInputError
from itd_pin.numerics.runge_kutta import INTEGRATORS, Tableau, combine, register_integrator
from itd_pin.numerics.stability import real_stability_bound, stability_polynomial

EULER = Tableau("euler", c=(0.0,), a=(), b=(1.0,), b_denominator=1.0, order=1, summary="")
HEUN = Tableau("test-heun", c=(0.0, 1.0), a=((1.0,),), b=(1.0, 1.0), b_denominator=2.0,
               order=2, summary="Heun's RK2")  # fmt: skip


@pytest.mark.parametrize(
    ("tableau", "printed"),
    [("rk4", 2.7853), ("rk3", 2.5127), (EULER, 2.0), (HEUN, 2.0)],
)
def test_the_bound_is_the_known_value_to_its_printed_digits(tableau, printed):
    """RK4 2.7853, Kutta's RK3 2.5127, Euler and Heun 2 (Hairer & Wanner II, Fig. IV.2.1),
    and at the bound |R(-x)| = 1 with |R| > 1 just past it."""
    bound = real_stability_bound(tableau)
    assert round(bound, 4) == printed
    t = INTEGRATORS[tableau] if isinstance(tableau, str) else tableau
    poly = np.polynomial.Polynomial(stability_polynomial(t))
    assert abs(poly(-bound)) == pytest.approx(1.0, abs=1e-12)
    assert abs(poly(-bound * (1 + 1e-6))) > 1.0
    assert all(abs(poly(-x)) <= 1.0 + 1e-12 for x in np.linspace(0.0, bound, 501))


def test_the_polynomial_is_the_exponentials_taylor_series_to_the_order():
    """R(z) of a scheme of order p agrees with e^z to z^p: RK4 is 1 + z + z²/2 + z³/6 + z⁴/24."""
    assert np.allclose(stability_polynomial(INTEGRATORS["rk4"]), [1, 1, 1 / 2, 1 / 6, 1 / 24],
                       rtol=1e-15, atol=0)  # fmt: skip
    assert np.allclose(stability_polynomial(INTEGRATORS["rk3"]), [1, 1, 1 / 2, 1 / 6],
                       rtol=1e-15, atol=0)  # fmt: skip


def _damper_growth(tableau: Tableau, h_lambda: float, steps: int = 200) -> float:
    """|y| after ``steps`` steps of ``y' = -y`` at step ``h_lambda`` from y = 1, the stages
    and weights formed by :func:`combine` as the plants form them."""
    y, h = np.array([1.0]), h_lambda
    for _ in range(steps):
        rates = []
        for i in range(tableau.stages):
            stage = y if i == 0 else y + h * combine(tableau.a[i - 1], rates)
            rates.append(-stage)
        y = y + (h / tableau.b_denominator) * combine(tableau.b, rates)
    return float(abs(y[0]))


@pytest.mark.parametrize("name", ["rk4", "rk3"])
def test_stepping_a_damper_decays_below_the_bound_and_grows_past_it(name):
    """The bound is the stepping's: 1 % inside it the damper decays, 1 % past it the run
    grows (what the smoothed Coulomb friction does to the plant past the bound)."""
    tableau, bound = INTEGRATORS[name], real_stability_bound(name)
    assert _damper_growth(tableau, 0.99 * bound) < 1.0
    assert _damper_growth(tableau, 1.01 * bound) > 1.0


def test_a_registered_integrator_gets_its_own_bound():
    register_integrator(HEUN)
    try:
        assert real_stability_bound("test-heun") == pytest.approx(2.0, rel=1e-12)
    finally:
        del INTEGRATORS["test-heun"]
    with pytest.raises(InvalidInputError, match="test-heun"):
        real_stability_bound("test-heun")
