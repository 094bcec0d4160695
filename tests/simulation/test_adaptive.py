"""The adaptive member of the plant's integrators (:mod:`itd_pin.simulation.adaptive`):
scipy's embedded Dormand–Prince pair with error control, projected onto the closures after
each accepted sub-step, against the fixed-step RK4 on a well-conditioned chain."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import itd_pin.simulation.integrators  # noqa: F401  (registers dop853)
from itd_pin import ClosedChain, InvalidInputError
from itd_pin.simulation.adaptive import AdaptiveScheme, adaptive_names
from itd_pin.simulation.plant import Plant, PlantConfig

FIVE_BAR = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"
DURATION = 0.05
"""[s] the five-bar (5bar_linkage_iso6d, fixed root) falls from its reference assembly."""


def _fall(method: str, step: float):
    chain = ClosedChain.load(FIVE_BAR / "5bar_linkage_iso6d")
    plant = Plant(chain, PlantConfig(step=step, method=method, projection_tol=1e-14))
    run = plant.simulate(
        None, np.zeros(2), DURATION, chain.q_reference, np.zeros(chain.nv),
        record_every=round(1e-3 / step),
    )  # fmt: skip
    assert run.ok and run.time[-1] == pytest.approx(DURATION)
    return plant, run


@pytest.fixture(scope="module")
def reference():
    """RK4 at 25 us: its error (fourth order) is below 1e-12 here."""
    return _fall("rk4", 2.5e-5)[1]


def test_dop853_is_a_plant_integrator():
    assert "dop853" in adaptive_names()
    assert PlantConfig(method="dop853").method == "dop853"


def test_agrees_with_fixed_step_rk4_to_its_tolerance(reference):
    """The pair (rtol 1e-10) at a 1 ms plant step: every recorded state where RK4's is, to
    its tolerance (global error <= 100 rtol of the state's scale: 50 plant steps of local
    errors <= rtol; measured 1.8e-14), the closures held to 1e-9 m. (The tolerance's own
    effect is measured where it bites, on the zoo's 5bar_linkage: tests/model/test_zoo.py.)"""
    plant, run = _fall("dop853", 1e-3)
    ours, theirs = np.c_[run.q, run.v], np.c_[reference.q, reference.v]
    scale = np.abs(theirs).max()
    assert np.abs(ours - theirs).max() <= 100 * 1e-10 * scale
    assert np.max(run.closure_residual) <= 1e-9
    assert plant.adaptive_substeps >= round(DURATION / 1e-3)


def test_a_hand_held_root_is_refused(robot):
    with pytest.raises(InvalidInputError, match="fixed root"):
        Plant(robot, PlantConfig(method="dop853"))


def test_bad_schemes_are_refused():
    with pytest.raises(InvalidInputError, match="solver"):
        AdaptiveScheme("x", solver="LSODA")
    with pytest.raises(InvalidInputError, match="rtol"):
        AdaptiveScheme("x", rtol=0.0)
    with pytest.raises(InvalidInputError, match="method"):
        PlantConfig(method="dop854")
