"""The controller linearised in the measured base motion
(:mod:`itd_pin.analysis.linear_controller`): its gains against :meth:`Controller.plan`
evaluated independently at other steps, and its kinematic consistency."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.analysis import linearise_controller
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.model.chain import ClosedChain
from itd_pin.state import BodyState
from tests.analysis._finite_differences import relative_error as _rel


def test_controller_linearisation_is_kinematically_consistent(robot):
    """The references' pose gain equals their rates' twist gain (d/dt of the same map)."""
    ctrl = Controller(robot, ControllerConfig(feedforward="pinocchio_lumped"))
    base = np.eye(4)
    base[:3, :3] = pin.rpy.rpyToMatrix(0.1, 0.2, -0.3)
    lin = linearise_controller(ctrl, base @ robot.params.tool_home_in_base, base)
    assert _rel(lin.q_d["pose"], lin.qd_d["twist"]) < 1e-8
    assert np.abs(lin.q_d["acceleration"]).max() == 0.0


def _tilted_base() -> np.ndarray:
    base = np.eye(4)
    base[:3, :3] = pin.rpy.rpyToMatrix(0.1, 0.2, -0.3)
    return base


def test_rate_gains_are_plan_at_any_step(robot):
    """At rest the feed-forward is linear in the base's acceleration and at most quadratic
    in its twist, so the gains equal ``plan`` differenced at steps the linearisation never
    uses: one-sided at 0.37 for the acceleration, central at 0.3 for the twist (1e-9
    relative); the gravity forces do not move with the rates."""
    ctrl = Controller(robot, ControllerConfig(feedforward="closed_form"))
    base = _tilted_base()
    tool = base @ robot.params.tool_home_in_base
    lin = linearise_controller(ctrl, tool, base)
    rot, zero = base[:3, :3], np.zeros(6)

    def forces(twist_local, acc_local):
        world = [np.r_[rot @ x[:3], rot @ x[3:]] for x in (twist_local, acc_local)]
        plan = ctrl.plan(
            BodyState.at_rest(tool[None]), BodyState(base[None], *[w[None] for w in world])
        )
        return plan.feedforward[0]

    rest = forces(zero, zero)
    for k in range(6):
        e = np.eye(6)[k]
        acc = (forces(zero, 0.37 * e) - rest) / 0.37
        twist = (forces(0.3 * e, zero) - forces(-0.3 * e, zero)) / 0.6
        full_acc = lin.feedforward["acceleration"][:, k] + lin.gravity["acceleration"][:, k]
        full_twist = lin.feedforward["twist"][:, k] + lin.gravity["twist"][:, k]
        assert _rel(full_acc, acc) < 1e-9 and _rel(full_twist, twist) < 1e-9
    assert np.abs(lin.gravity["acceleration"]).max() == 0.0
    assert np.abs(lin.gravity["twist"]).max() == 0.0
    # the pose: gravity turns with the base (its share is the gravity gain), central
    # differences at 1e-4 rad err by O(step²) ~ 1e-8 relative
    step = 1e-4
    for k in (3, 4):
        moved = [
            base @ pin.exp6(pin.Motion(np.zeros(3), s * step * np.eye(3)[k - 3])).homogeneous
            for s in (1.0, -1.0)
        ]
        ff = [
            ctrl.plan(BodyState.at_rest(tool[None]), BodyState.at_rest(m[None])).feedforward[0]
            for m in moved
        ]
        pose = (ff[0] - ff[1]) / (2 * step)
        full_pose = lin.feedforward["pose"][:, k] + lin.gravity["pose"][:, k]
        assert _rel(full_pose, pose) < 1e-6
        assert _rel(lin.feedforward["pose"][:, k], pose) > 1e-3  # gravity's share is real


def test_a_fixed_root_has_no_base_columns():
    """The five-bar (fixed root): every gain has zero columns, the rest values are the plan's."""
    chain = ClosedChain.example("five-bar")
    ctrl = Controller(chain, ControllerConfig())
    tool = chain.tool_pose(chain.q_reference)
    lin = linearise_controller(ctrl, tool, np.eye(4))
    for gains in (lin.q_d, lin.qd_d, lin.feedforward, lin.gravity, lin.mass_pd):
        assert all(g.shape == (chain.n_actuated, 0) for g in gains.values())
    plan = ctrl.plan(BodyState.at_rest(tool[None]), None)
    assert np.array_equal(lin.q_d0, plan.q_d[0])


def test_the_static_error_and_the_gravity_split_equal_planning_again(robot):
    """:func:`with_static_error` (the PD's mass term at a static error, from the kept mass
    matrices) equals planning again with that error, and the gravity gain (subtracted from
    the one plan) equals the plan with and without gravity compensation, bit for bit."""
    import dataclasses

    from itd_pin.analysis.linear_controller import BASE_AXES, _base_rows, with_static_error

    ctrl = Controller(robot, ControllerConfig(feedforward="closed_form"))
    base = _tilted_base()
    tool_in_world = base @ robot.params.tool_home_in_base
    e0 = np.array([1e-5, -2e-5, 3e-6, 0.0, 4e-6, -1e-6])
    lin = linearise_controller(ctrl, tool_in_world, base)
    again = linearise_controller(ctrl, tool_in_world, base, e0)
    fast = with_static_error(lin, ctrl.config.omega, e0)
    for kind in ("pose", "twist", "acceleration"):
        np.testing.assert_array_equal(fast.mass_pd[kind], again.mass_pd[kind])
    assert np.abs(fast.mass_pd["pose"]).max() > 0  # the error acts (M_q moves with the pose)
    # the gravity gain against two independent plans (each timing option off, as in
    # linearise_controller)
    rows = _base_rows(base)
    tool = BodyState.at_rest(np.repeat(tool_in_world[None], len(rows), axis=0))
    plans = {}
    for g in (True, False):
        cfg = dataclasses.replace(ctrl.config, feedforward=ctrl.feedforward, gravity_compensation=g)
        plans[g] = Controller(robot, cfg).plan(tool, rows)
    gravity = plans[True].feedforward - plans[False].feedforward
    step = 1e-6  # POSE_STEP
    want = ((gravity[1:13:2] - gravity[2:13:2]) / (2.0 * step)).T
    assert want.shape == (6, BASE_AXES)
    np.testing.assert_array_equal(lin.gravity["pose"], want)
    assert np.abs(want).max() > 0
