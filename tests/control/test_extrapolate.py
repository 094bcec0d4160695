"""The controller's third-order prediction (``extrapolate``) and its FIFO (``delayed``).

A motion whose jerk is constant is a cubic in time: its backward-differenced jerk is exact,
so the third-order Taylor series lands on the motion itself at ``t + lead`` (to rounding).
Each term is checked by its size: without the jerk term the position misses by
``j L³ / 6``, without the acceleration term by ``a L² / 2``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin.control.controller import delayed, extrapolate
from itd_pin.state import BodyState

T = 1e-3  # [s] sample time
LEAD = 0.01  # [s] long enough that the jerk term, j L^3 / 6 = 1.7e-5 m here, is far above rounding
P = np.array([0.02, -0.01, 0.005])  # [m] position = P + V t + A t^2 / 2 + J t^3 / 6
V = np.array([0.1, 0.05, -0.2])
A = np.array([1.0, -2.0, 0.5])
J = np.array([100.0, -50.0, 80.0])  # [m/s^3]
AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
TH = (0.1, 0.5, -3.0, 60.0)  # angle about AXIS = TH0 + TH1 t + TH2 t^2 / 2 + TH3 t^3 / 6


def _cubic(t: np.ndarray) -> BodyState:
    """Sampled states of the constant-jerk motion (rotation about a fixed axis)."""
    t = np.asarray(t, dtype=float)[:, None]
    pos = P + V * t + A * t**2 / 2 + J * t**3 / 6
    vel = V + A * t + J * t**2 / 2
    acc = A + J * t
    th0, th1, th2, th3 = TH
    angle = th0 + th1 * t + th2 * t**2 / 2 + th3 * t**3 / 6
    rate = th1 + th2 * t + th3 * t**2 / 2
    ang_acc = th2 + th3 * t
    pose = np.tile(np.eye(4), (t.shape[0], 1, 1))
    for k in range(t.shape[0]):
        pose[k, :3, :3] = pin.exp3(AXIS * angle[k, 0])
    pose[:, :3, 3] = pos
    return BodyState(pose, np.hstack([vel, rate * AXIS]), np.hstack([acc, ang_acc * AXIS]))


TIMES = np.arange(20) * T


def test_third_order_prediction_is_exact_for_a_constant_jerk():
    """From the second sample on (the first has no backward difference) the prediction is
    the motion at t + lead: pose, twist and acceleration, to rounding."""
    got = extrapolate(_cubic(TIMES), LEAD, T)
    want = _cubic(TIMES + LEAD)
    np.testing.assert_allclose(got.pose[1:, :3, 3], want.pose[1:, :3, 3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got.pose[1:, :3, :3], want.pose[1:, :3, :3], rtol=0, atol=1e-14)
    np.testing.assert_allclose(got.twist[1:], want.twist[1:], rtol=0, atol=1e-13)
    np.testing.assert_allclose(got.acceleration[1:], want.acceleration[1:], rtol=0, atol=1e-12)


def test_each_taylor_term_has_its_size():
    """Against the second-order prediction (no jerk), the third-order one moves the position
    by j L³/6 and the rotation by ζ L³/6: the jerk term is there, with its factor."""
    states = _cubic(TIMES)
    got = extrapolate(states, LEAD, T)
    second = states.pose[:, :3, 3] + states.twist[:, :3] * LEAD
    second += states.acceleration[:, :3] * LEAD**2 / 2
    np.testing.assert_allclose(
        got.pose[1:, :3, 3] - second[1:], np.broadcast_to(J * LEAD**3 / 6, (19, 3)), rtol=1e-9
    )
    # the first sample has no jerk estimate: the second-order prediction
    np.testing.assert_allclose(got.pose[0, :3, 3], second[0], rtol=0, atol=1e-15)
    rot = got.pose[5, :3, :3] @ states.pose[5, :3, :3].T
    w, al = states.twist[5, 3:], states.acceleration[5, 3:]
    jerk_rotvec = AXIS * TH[3] * LEAD**3 / 6
    np.testing.assert_allclose(pin.log3(rot), w * LEAD + al * LEAD**2 / 2 + jerk_rotvec, atol=1e-14)


def test_delayed_is_a_fifo_that_holds_the_first_sample():
    states = _cubic(TIMES)
    late = delayed(states, 3)
    np.testing.assert_array_equal(late.pose[3:], states.pose[:-3])
    np.testing.assert_array_equal(late.twist[:4], np.repeat(states.twist[:1], 4, axis=0))
    assert delayed(states, 0) is states


def test_zero_lead_changes_nothing():
    states = _cubic(TIMES)
    got = extrapolate(states, 0.0, T)
    np.testing.assert_array_equal(got.pose, states.pose)
    np.testing.assert_array_equal(got.twist, states.twist)


@pytest.mark.parametrize("ff_samples", [1, 2])
def test_delay_compensation_predicts_each_path(robot, ff_samples):
    """``delay_compensation`` extrapolates the base each path sees (after its own FIFO) by
    the compensation: the plan equals one built from the base predicted by hand, on one
    shared path (``ff_samples == 1``) and on two (the feed-forward 2 samples late)."""
    from itd_pin import motion
    from itd_pin.control.controller import Controller, ControllerConfig

    times = np.arange(12) * T
    base_motion = motion.sine("x", 20e-3, 1.0) + motion.sine("rx", 0.02, 3.0)
    base = BodyState.stack([base_motion.state(t) for t in times])
    home = robot.params.tool_home_in_base
    tool = BodyState.stack([BodyState.at_rest(home)] * len(times))
    comp = 3e-3
    cfg = ControllerConfig(
        feedforward="closed_form",
        delay_compensation=comp,
        reference_delay=1e-3,
        feedforward_delay=ff_samples * 1e-3,
    )
    plan = Controller(robot, cfg).plan(tool, base)
    plain = Controller(robot, ControllerConfig(feedforward="closed_form"))
    ref = extrapolate(delayed(base, 1), comp, T)
    ff = extrapolate(delayed(base, ff_samples), comp, T)
    q_d, qd_d, _ = plain.model.references(tool, ref)
    np.testing.assert_array_equal(plan.q_d, q_d)
    np.testing.assert_array_equal(plan.qd_d, qd_d)
    forces, _ = plain.feedforward.forces(tool, ff)
    np.testing.assert_allclose(plan.feedforward, forces, rtol=0, atol=1e-12)
    # the compensation moved the reference: it is not the uncompensated one
    assert np.abs(q_d - plain.model.references(tool, delayed(base, 1))[0]).max() > 1e-6
