"""closures.py where ``make mutants`` found it unguarded (docs/mutants/survivors.md): every
refusal names the argument at fault, a tree without loops has empty (not failing) closures,
the projection's Gauss-Newton steps are counted by ``max_iter`` and backtrack from far off.

(The closures' values are checked against Pinocchio and finite differences in
tests/model/test_chain.py; the residual's own edges in tests/model/test_closures.py.)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ClosedChain, ConvergenceError, InvalidInputError
from itd_pin.model import closures
from itd_pin.model.loader import ClosedLoopModel


@pytest.fixture(scope="module")
def delta() -> ClosedChain:
    return ClosedChain.example("delta")


def _calls(chain: ClosedChain):
    """(argument, call) with that argument one entry too long, the others valid."""
    clm, data, nq, nv = chain.clm, chain.model.createData(), chain.nq, chain.nv
    q, z = chain.q_reference, np.zeros(nv)
    long_q, long_v = np.zeros(nq + 1), np.zeros(nv + 1)
    return [
        ("q", lambda: closures.closure_jacobian(clm, data, long_q)),
        ("q", lambda: closures.closure_drift(clm, data, long_q, z)),
        ("v", lambda: closures.closure_drift(clm, data, q, long_v)),
        ("q", lambda: closures.project_configuration(clm, data, long_q)),
        ("v", lambda: closures.complete_velocity(clm, data, q, long_v, chain.known_v)),
        ("a", lambda: closures.complete_acceleration(clm, data, q, z, long_v, chain.known_v)),
    ]


def test_every_refusal_names_its_argument(delta):
    """A vector of the wrong length is an InvalidInputError naming it as the API does."""
    for argument, call in _calls(delta):
        with pytest.raises(InvalidInputError, match=r"expected shape \(") as err:
            call()
        assert err.value.argument == argument


def test_a_tree_without_loops_has_empty_closures(delta):
    """The Delta's tree with its loops taken away: no rows anywhere, and the projection
    returns the configuration as it is."""
    tree = ClosedLoopModel(delta.clm.model, [], delta.clm.xml)
    data, nv = delta.model.createData(), delta.nv
    q = pin.integrate(delta.model, delta.q_reference, np.full(nv, 0.1))  # off the closures
    assert closures.closure_jacobian(tree, data, q).shape == (0, nv)
    drift = closures.closure_drift(tree, data, q, np.ones(nv))
    assert drift.shape == (0,) and drift.dtype == float
    q_proj, res = closures.project_with_residual(tree, data, q, None, 1e-13, 50)
    assert np.array_equal(q_proj, q) and res.shape == (0,)


def test_max_iter_counts_gauss_newton_steps(delta, monkeypatch):
    """From 1e-2 rad off, the projection takes k Gauss-Newton steps (one closure Jacobian
    each); allowed exactly k it returns the same configuration, allowed k - 1 it raises
    ConvergenceError reporting k - 1 iterations and a residual above the tolerance."""
    clm, data = delta.clm, delta.model.createData()
    q = pin.integrate(
        delta.model, delta.q_reference, 1e-2 * np.random.default_rng(3).normal(size=delta.nv)
    )
    jacobians = []
    real = closures.closure_jacobian
    monkeypatch.setattr(closures, "closure_jacobian", lambda *a: jacobians.append(1) or real(*a))
    q_free, _ = closures.project_with_residual(clm, data, q, None, 1e-13, 50)
    k = len(jacobians)
    assert 2 <= k < 50  # Gauss-Newton's quadratic convergence: a few steps
    q_k, res = closures.project_with_residual(clm, data, q, None, 1e-13, k)
    assert np.array_equal(q_k, q_free) and np.abs(res).max() <= 1e-13
    with pytest.raises(ConvergenceError, match="did not converge") as err:
        closures.project_with_residual(clm, data, q, None, 1e-13, k - 1)
    assert err.value.iterations == k - 1 and err.value.residual > 1e-13


def test_the_projection_backtracks_from_far_off(delta):
    """0.3 rad off on every joint with the actuators held, the full Gauss-Newton step
    overshoots; halving it reaches the closures (1e-13) with the actuators unmoved."""
    clm, data = delta.clm, delta.model.createData()
    q = pin.integrate(
        delta.model, delta.q_reference, 0.3 * np.random.default_rng(5).normal(size=delta.nv)
    )
    q_proj, res = closures.project_with_residual(clm, data, q, delta.known_v, 1e-13, 50)
    assert np.abs(res).max() <= 1e-13
    assert np.abs(closures.closure_residual(clm, data, q_proj)).max() <= 1e-13
    joints = delta.model.joints[1:]
    held_q = [j.idx_q for j in joints if j.idx_v in delta.known_v and j.nq == 1]
    assert len(held_q) == delta.n_actuated and np.array_equal(q_proj[held_q], q[held_q])
