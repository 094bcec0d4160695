"""The plant's Runge–Kutta tableaux (itd_pin.numerics.runge_kutta), on their own: each shipped
scheme, its stages formed with :func:`combine` as both plants form them, integrates a linear
oscillator with the order it declares (the plants' order on the robot:
tests/simulation/test_plant_method.py)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.numerics import runge_kutta
from itd_pin.numerics.runge_kutta import INTEGRATORS, combine, integrator
from itd_pin.simulation import integrators

OMEGA = 2.0 * np.pi
"""[rad/s] the oscillator's frequency: ``x'' = -OMEGA^2 x``, one period a second."""


def _step(tableau, y: np.ndarray, h: float) -> np.ndarray:
    """One explicit step of ``tableau`` on ``y' = A y`` (A the oscillator), the stage
    sums and the weights formed by ``combine`` as the plants form them."""
    a_matrix = np.array([[0.0, 1.0], [-(OMEGA**2), 0.0]])
    rates = []
    for i in range(tableau.stages):
        stage = y if i == 0 else y + h * combine(tableau.a[i - 1], rates)
        rates.append(a_matrix @ stage)
    return y + (h / tableau.b_denominator) * combine(tableau.b, rates)


def _error(tableau, h: float, duration: float = 1.0) -> float:
    """Largest state error after ``duration`` [s] at step ``h`` [s] against the exact
    solution from ``x = 1, x' = 0``."""
    y = np.array([1.0, 0.0])
    n = round(duration / h)
    for _ in range(n):
        y = _step(tableau, y, h)
    t = n * h
    exact = np.array([np.cos(OMEGA * t), -OMEGA * np.sin(OMEGA * t)])
    return float(np.abs(y - exact).max())


@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_each_scheme_has_the_order_it_declares(name):
    """The error falls by 2^order per halving of the step (within 10 %)."""
    tableau = integrator(name)
    errors = np.array([_error(tableau, h) for h in (1e-2, 5e-3, 2.5e-3)])
    ratios = errors[:-1] / errors[1:]
    assert np.all(np.abs(ratios / 2.0**tableau.order - 1.0) <= 0.1), (errors, ratios)
    assert errors[-1] < 1e-3


def test_combine_forms_the_sum_in_order_and_skips_zeros():
    """A zero coefficient adds nothing (not even a rounding), an all-zero row is zeros."""
    x = [np.array([1e16, 0.0]), np.array([np.nan, 1.0]), np.array([1.0, 2.0])]
    np.testing.assert_array_equal(combine((1.0, 0.0, 1.0), x), np.array([1e16 + 1.0, 2.0]))
    np.testing.assert_array_equal(combine((0.0, 0.0), x[:2]), np.zeros(2))


def test_the_plants_path_keeps_every_name():
    """``itd_pin.simulation.integrators`` (the plant's path) holds the same objects."""
    assert integrators.__all__
    for name in integrators.__all__:
        assert getattr(integrators, name) is getattr(runge_kutta, name), name


HEUN = runge_kutta.Tableau(
    "heun-test",
    c=(0.0, 1.0),
    a=((1.0,),),
    b=(1.0, 1.0),
    b_denominator=2.0,
    order=2,
    summary="Heun's second order (a test's own)",
)


def test_a_registered_tableau_is_read_everywhere_the_names_are(capsys):
    """Registration reaches every list of names without a snapshot going stale:
    ``INTEGRATORS`` (a view of the registry), ``PlantConfig``'s ``METHODS``, the config's
    validation and ``simulate --integrator``'s choices and help; unregistering (``del``)
    takes it out of all of them. The CLI's default is the first registered name."""
    from itd_pin.cli import parse_args
    from itd_pin.exceptions import InvalidInputError
    from itd_pin.simulation.plant_config import METHODS, PlantConfig

    assert parse_args(["simulate"]).integrator == runge_kutta.integrator_names()[0] == "rk4"
    runge_kutta.register_integrator(HEUN)
    try:
        assert INTEGRATORS["heun-test"] is HEUN and "heun-test" in METHODS
        assert METHODS == (*runge_kutta.integrator_names(),) and METHODS[-1] == "heun-test"
        assert PlantConfig(method="heun-test").method == "heun-test"
        assert parse_args(["simulate", "--integrator", "heun-test"]).integrator == "heun-test"
        with pytest.raises(SystemExit):
            parse_args(["simulate", "--help"])
        help_text = " ".join(capsys.readouterr().out.split())
        assert "heun-test: Heun's second order (a test's own)" in help_text
        with pytest.raises(InvalidInputError, match="expected a Tableau named"):
            INTEGRATORS["heun-test"] = "not a tableau"
    finally:
        del INTEGRATORS["heun-test"]
    assert "heun-test" not in METHODS and "heun-test" not in INTEGRATORS
    with pytest.raises(InvalidInputError, match="method"):
        PlantConfig(method="heun-test")
