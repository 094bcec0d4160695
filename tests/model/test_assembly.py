"""itd_pin/model/assembly.py: closed-loop assembly and completion, against finite differences
of the assembly itself (an independent route to the rates)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ClosedChain
from itd_pin.exceptions import InvalidInputError
from itd_pin.state import BodyState


@pytest.fixture(scope="module")
def five_bar() -> ClosedChain:
    return ClosedChain.example("five-bar")


def _actuators(chain: ClosedChain) -> np.ndarray:
    """Actuator positions of a pose off the home one, inside the workspace."""
    target = chain.workspace.sample(1, seed=3)[0]
    return chain.actuator_positions(chain.inverse_kinematics(target))


def test_assemble_holds_the_actuators_and_closes_the_loop(five_bar):
    qa = _actuators(five_bar)
    q = five_bar.assemble(qa)
    assert np.abs(five_bar.closure_residual(q)).max() <= 1e-12
    np.testing.assert_array_equal(five_bar.actuator_positions(q), qa)
    assert not np.allclose(q, five_bar.q_reference)  # the passive joints moved


def test_complete_equals_the_derivatives_of_the_assembly(five_bar):
    """v and a from the closures equal central differences of q(t) = assemble(qa(t)) along
    qa(t) = qa + qd t + qdd t^2 / 2."""
    chain, h = five_bar, 3e-3  # truncation and rounding both ~1e-6 here
    qa = _actuators(chain)
    qd, qdd = np.array([0.3, -0.2]), np.array([1.5, 2.0])
    q0 = chain.assemble(qa)

    def q_at(t):
        return chain.assemble(qa + qd * t + 0.5 * qdd * t**2, q_guess=q0)

    qm, qp = q_at(-h), q_at(h)
    v_fd = pin.difference(chain.model, qm, qp) / (2 * h)
    a_fd = (pin.difference(chain.model, q0, qp) - pin.difference(chain.model, qm, q0)) / h**2
    v, a = chain.complete(q0, qd, qdd)
    np.testing.assert_allclose(v, v_fd, atol=1e-5)
    np.testing.assert_allclose(a, a_fd, atol=1e-5)
    np.testing.assert_array_equal(v[chain.actuated_v], qd)
    assert np.abs(v).max() > 0.1 and np.abs(a).max() > 0.5  # not a trivial motion
    q, v2, a2 = chain.state(qa, qd, qdd)  # both at once
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_array_equal(v2, v)
    np.testing.assert_array_equal(a2, a)


def test_a_fixed_root_takes_no_base_motion(five_bar):
    base = BodyState.at_rest(np.eye(4))
    with pytest.raises(InvalidInputError, match="fixed-root"):
        five_bar.root_motion(base)
    with pytest.raises(InvalidInputError, match="fixed-root"):
        five_bar.state(np.zeros(2), np.zeros(2), np.zeros(2), base)
