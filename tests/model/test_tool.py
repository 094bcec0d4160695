"""itd_pin/model/tool.py: the tool's pose, task error and inverse kinematics, the rates of
``tool_state`` against finite differences of its own inverse kinematics along a tool path."""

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


def test_inverse_kinematics_puts_the_tool_there_with_the_loop_closed(five_bar):
    target = five_bar.workspace.home.copy()
    target[[0, 2], 3] += [0.02, -0.01]  # the task axes: x, z
    q = five_bar.inverse_kinematics(target)
    np.testing.assert_allclose(five_bar.tool_pose(q)[[0, 2], 3], target[[0, 2], 3], atol=1e-12)
    assert np.abs(five_bar.closure_residual(q)).max() <= 1e-12
    np.testing.assert_allclose(five_bar.task_error(q, target), 0.0, atol=1e-12)


def test_task_error_is_the_tool_position_minus_the_target_on_the_task_axes(five_bar):
    q = five_bar.q_reference
    pose = five_bar.tool_pose(q)
    shifted = pose.copy()
    shifted[:3, 3] += [0.004, 0.5, -0.007]  # y is not a task axis: not in the error
    np.testing.assert_allclose(five_bar.task_error(q, shifted), [-0.004, 0.007], atol=1e-15)


def test_tool_state_rates_are_the_derivatives_of_the_inverse_kinematics(five_bar):
    """A tool path p(t) = p0 + d t + e t^2 / 2 in x, z: tool_state's v and a equal central
    differences of the configurations its inverse kinematics gives along the path."""
    chain, h = five_bar, 5e-4  # truncation: 1.4e-7 in v, 2.5e-6 in a
    p0 = chain.workspace.home[:3, 3] + [0.01, 0.0, 0.005]
    d, e = np.array([0.05, 0.0, -0.03]), np.array([0.4, 0.0, 0.6])

    def state(t):
        pose = np.eye(4)
        pose[:3, 3] = p0 + d * t + 0.5 * e * t**2
        return BodyState(pose, np.r_[d + e * t, 0, 0, 0], np.r_[e, 0, 0, 0])

    q0, v, a = chain.tool_state(state(0.0))
    qm, qp = (chain.inverse_kinematics(state(t).pose, q_guess=q0) for t in (-h, h))
    v_fd = pin.difference(chain.model, qm, qp) / (2 * h)
    a_fd = (pin.difference(chain.model, q0, qp) - pin.difference(chain.model, qm, q0)) / h**2
    np.testing.assert_allclose(v, v_fd, atol=1e-6)
    np.testing.assert_allclose(a, a_fd, atol=2e-5)
    assert np.abs(v).max() > 0.1 and np.abs(a).max() > 1.0  # not a trivial motion


def test_a_chain_without_a_tool_and_bad_motions_are_refused(five_bar):
    with pytest.raises(InvalidInputError, match="fixed-root"):
        five_bar.tool_state(BodyState.at_rest(np.eye(4)), BodyState.at_rest(np.eye(4)))
    batch = BodyState.stack([BodyState.at_rest(np.eye(4))] * 2)
    with pytest.raises(InvalidInputError, match="unbatched"):
        five_bar.tool_state(batch)


def test_a_repeated_inverse_kinematics_is_the_first_solve_without_solving_again(monkeypatch):
    """The same start, target and settings give the first solve's q bit for bit, without the
    Gauss-Newton (a design evaluation asks for the tool's home three times), as a fresh copy,
    with the kinematics on ``data`` as the solve left them; another target, start or
    tolerance solves again."""
    chain = ClosedChain.example("five-bar")  # its own memo
    target = chain.workspace.home.copy()
    target[[0, 2], 3] += [0.01, 0.004]
    q1 = chain.inverse_kinematics(target)
    placements = [m.homogeneous.copy() for m in chain.data.oMi]
    tool = chain.data.oMf[chain.tool_frame].homogeneous.copy()
    pin.framesForwardKinematics(chain.model, chain.data, chain.q_reference)  # moved away
    solves = []
    solve = type(chain)._solve_ik
    monkeypatch.setattr(
        type(chain), "_solve_ik", lambda self, *args: solves.append(1) or solve(self, *args)
    )
    q2 = chain.inverse_kinematics(target)
    assert not solves and q2 is not q1 and np.array_equal(q2, q1)
    assert all(
        np.array_equal(m.homogeneous, p) for m, p in zip(chain.data.oMi, placements, strict=True)
    )
    assert np.array_equal(chain.data.oMf[chain.tool_frame].homogeneous, tool)
    q2[:] = 0.0  # the caller's copy: the memo keeps its own
    assert np.array_equal(chain.inverse_kinematics(target), q1) and not solves
    moved = target.copy()
    moved[0, 3] += 1e-3
    chain.inverse_kinematics(moved)
    chain.inverse_kinematics(target, tol=1e-10)
    chain.inverse_kinematics(target, q_guess=q1)
    assert len(solves) == 3
