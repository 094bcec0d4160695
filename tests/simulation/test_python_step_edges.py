"""The Python plant's step where it fails (``make mutants`` found it unguarded,
docs/mutants/survivors.md): a non-finite state and a drift off the closures are each an
IntegrationError at the step's time, saying which. (The steps' values: test_python_steps.py,
test_plant_method.py.)"""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import ClosedChain
from itd_pin.simulation.plant import IntegrationError, Plant, PlantConfig


@pytest.fixture(scope="module")
def five_bar() -> ClosedChain:
    return ClosedChain.example("five-bar")


def test_a_non_finite_step_is_an_integration_error_at_its_time(five_bar):
    """Forces from 1e30 to 1e45 N m and inf overflow the Runge-Kutta result: where q or v
    (or both) is non-finite, the step raises IntegrationError at t = 0.25 s naming the
    non-finite state, never another error; the sweep meets a step with q finite and v not
    (the overflow reaches the velocity first)."""
    plant = Plant(five_bar, PlantConfig(backend="python", step=1e-3))
    q, v = five_bar.q_reference.copy(), np.zeros(five_bar.nv)
    seen = []
    real = plant._runge_kutta

    def recorded(*args):
        q_new, v_new = real(*args)
        seen.append((bool(np.isfinite(q_new).all()), bool(np.isfinite(v_new).all())))
        return q_new, v_new

    plant._runge_kutta = recorded
    mixed = 0
    for scale in [*10.0 ** np.arange(30, 45.5, 0.5), np.inf]:
        seen.clear()
        try:
            plant.step(q, v, 0.25, np.full(five_bar.n_actuated, scale))
        except IntegrationError as exc:
            if seen and seen[0] != (True, True):
                assert exc.time == 0.25 and "non-finite state" in str(exc), (scale, exc)
                mixed += seen[0] in ((True, False), (False, True))
                continue
            assert seen == [(True, True)], (scale, exc)  # a finite state that drifted off
        else:
            assert seen == [(True, True)], scale
    assert mixed >= 1


def test_a_drift_beyond_max_drift_is_refused_at_its_time(five_bar):
    """A step drifts about 1e-13 m off the loop closure before the projection: with
    max_drift 1e-15 m that is an IntegrationError at the step's time naming the drift."""
    plant = Plant(five_bar, PlantConfig(backend="python", step=1e-3, max_drift=1e-15))
    q, v = five_bar.q_reference.copy(), np.zeros(five_bar.nv)
    with pytest.raises(IntegrationError, match=r"drifted .* off the loop closures") as err:
        plant.step(q, v, 0.25, np.full(five_bar.n_actuated, 0.3))
    assert err.value.time == 0.25
    Plant(five_bar, PlantConfig(backend="python", step=1e-3)).step(
        q, v, 0.25, np.full(five_bar.n_actuated, 0.3)
    )
