"""Robust assembly (issue 27): where Gauss-Newton stalls, Levenberg-Marquardt with restarts
closes the loops; where nothing does, the error names the best residual and the open loop."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ClosedChain
from itd_pin.exceptions import AssemblyError, ConvergenceError
from itd_pin.model import closures
from itd_pin.model.extended_urdf import load_extended_urdf
from itd_pin.model.robust_assembly import levenberg_marquardt

ZOO = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"


def _start(model: pin.Model) -> np.ndarray:
    """A start of cassie_like where Gauss-Newton stalls: the third of a seeded series of
    draws, 1.5 rad per joint (residual 0.56 after 200 iterations)."""
    rng = np.random.default_rng(1)
    kick = [rng.normal(0.0, 1.5, model.nv) for _ in range(3)][2]
    return pin.integrate(model, pin.neutral(model), kick)


def test_a_start_where_gauss_newton_stalls_is_assembled():
    clm, _ = load_extended_urdf(ZOO / "cassie_like")
    data = clm.model.createData()
    start = _start(clm.model)
    with pytest.raises(ConvergenceError):  # the precondition: Gauss-Newton alone fails
        closures.project_with_residual(clm, data, start, np.zeros(0, int), 1e-12, 200)
    chain = ClosedChain.load(ZOO / "cassie_like", q_guess=start)
    assert np.abs(chain.closure_residual(chain.q_reference)).max() <= 1e-12
    # the damped solve from the start itself closes it too, and is no farther than it
    q, res = levenberg_marquardt(clm, data, start, np.arange(clm.model.nv))
    assert np.abs(res).max() <= 1e-9
    distance = np.linalg.norm(pin.difference(clm.model, start, chain.q_reference))
    assert distance <= np.linalg.norm(pin.difference(clm.model, start, q)) + 1e-9


@pytest.mark.slow
def test_no_assembly_names_the_best_residual_and_the_open_loop():
    """kangaroo_like: every start stalls with loop closedloop7 open by 0.08 m."""
    with warnings.catch_warnings(), pytest.raises(AssemblyError) as err:
        ClosedChain.load(ZOO / "kangaroo_like")
    message = str(err.value)
    assert "loop 'closedloop7_B-closedloop7_A' stays open by 7.9" in message
    assert "perturbed starts" in message and str(ZOO / "kangaroo_like") in message
    assert err.value.residual == pytest.approx(0.0797, abs=5e-4)
