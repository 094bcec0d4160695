"""Robot: full configurations, projection onto the closures, workspace, static forces."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError, Robot
from itd_pin.exceptions import StrokeLimitError
from itd_pin.model import closures
from tests.conftest import random_motion_pair, random_rigid, random_workspace_pose

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def test_state_reproduces_the_prescribed_motions(robot):
    """Pinocchio FK of the completed (q, v, a) gives back the tool and base motions."""
    rng = np.random.default_rng(0)
    model = robot.model
    data = model.createData()
    idx = robot.indices
    for _ in range(20):
        tool, base = random_motion_pair(robot, rng)
        q, v, a = robot.state(tool, base)
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        for frame, state in ((idx.tool_frame, tool), (idx.base_frame, base)):
            np.testing.assert_allclose(data.oMf[frame].homogeneous, state.pose, atol=1e-12)
            vel = pin.getFrameVelocity(model, data, frame, LWA).vector
            acc = pin.getFrameClassicalAcceleration(model, data, frame, LWA).vector
            np.testing.assert_allclose(vel, state.twist, atol=1e-12)
            np.testing.assert_allclose(acc, state.acceleration, atol=1e-11)
        assert np.abs(robot.closure_residual(q)).max() <= 1e-12


@pytest.mark.parametrize("hold", ["base_and_tool", "base_only", "nothing"])
def test_projection_of_an_arbitrary_configuration(robot, hold):
    rng = np.random.default_rng(1)
    clm = robot.closed_loop()
    data = clm.model.createData()
    idx = robot.indices
    for _ in range(10):
        base = random_rigid(rng)
        q = robot.configuration(base @ random_workspace_pose(robot, rng), base)
        fixed = {
            "base_and_tool": idx.known_v,
            "base_only": np.arange(6),
            "nothing": None,
        }[hold]
        kick = rng.normal(size=clm.model.nv) * 0.02
        if fixed is not None:  # a held tool pose must stay reachable: perturb the rest only
            kick[fixed] = 0.0
        q_bad = pin.integrate(clm.model, q, kick)
        q_proj = closures.project_configuration(clm, data, q_bad, fixed_dofs=fixed)
        assert np.abs(robot.closure_residual(q_proj)).max() <= 1e-12
        if fixed is not None:  # the held coordinates did not move
            dq = pin.difference(clm.model, q_bad, q_proj)
            assert np.abs(dq[fixed]).max() <= 1e-14


def test_velocity_projection(robot):
    rng = np.random.default_rng(2)
    clm = robot.closed_loop()
    data = clm.model.createData()
    q = robot.configuration(random_workspace_pose(robot, rng))
    v = closures.complete_velocity(clm, data, q, rng.normal(size=clm.model.nv), fixed_dofs=None)
    jac = closures.closure_jacobian(clm, data, q)
    assert np.abs(jac @ v).max() <= 1e-12


def test_mobility_is_twelve(robot):
    clm = robot.closed_loop()
    q = robot.configuration(robot.params.tool_home_in_base)
    jac = closures.closure_jacobian(clm, robot.data(), q)
    assert clm.model.nv - np.linalg.matrix_rank(jac) == 12


def test_workspace_is_reachable_and_well_conditioned(robot):
    rep = robot.check_workspace(n_interior=500, seed=0)
    assert rep.reachable and rep.ok
    assert rep.n_poses == 564
    assert rep.stroke_margin > 0.005  # 5 mm left at the worst corner
    assert rep.max_condition < 10
    assert rep.min_strut_z_ratio > 0.3
    assert rep.max_universal_angle < np.deg2rad(60)
    # the corners alone do not bound the slider range (q is not monotone in the Euler
    # angles): the interior sample matters, and it only widens the range
    corners = robot.check_workspace(n_interior=0)
    assert np.all(rep.q_max >= corners.q_max) and np.all(rep.q_min <= corners.q_min)
    assert np.any(rep.q_min < corners.q_min - 1e-4)


def test_static_equilibrium_at_home(robot):
    """At rest the actuators carry the moving weight; the hand carries everything."""
    p = robot.params
    g = 9.81
    moving = p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()
    for strut_model in ("lumped", "distributed"):
        f = robot.closed_loop_forces(
            BodyState.at_rest(p.tool_home_in_base), BodyState.at_rest(np.eye(4)), strut_model
        )
        assert f.actuator.sum() == pytest.approx(moving * g, rel=1e-12)
        np.testing.assert_allclose(
            f.root_wrench[:3], [0, 0, (moving + p.base_mass) * g], atol=1e-12
        )


def test_robot_refuses_wrong_params():
    with pytest.raises(InvalidInputError, match="RobotParams"):
        Robot(params={"tool_mass": 1.0})  # type: ignore[arg-type]


def test_state_refuses_batches(robot):
    pose = np.stack([robot.params.tool_home_in_base] * 2)
    with pytest.raises(InvalidInputError, match="one sample"):
        robot.state(BodyState.at_rest(pose), BodyState.at_rest(np.stack([np.eye(4)] * 2)))


def test_projection_of_an_unreachable_pose_raises(robot):
    from itd_pin import ConvergenceError

    clm = robot.closed_loop()
    idx = robot.indices
    q = robot.configuration(robot.params.tool_home_in_base)
    q[idx.tool_q.start] += 0.1  # tool 100 mm sideways, held fixed: no strut reaches
    with pytest.raises(ConvergenceError) as err:
        closures.project_configuration(clm, clm.model.createData(), q, fixed_dofs=idx.known_v)
    assert err.value.residual > 1e-3


def test_slider_positions_applies_the_stroke_rule_of_actuator_forces(robot):
    pose = robot.params.tool_home_in_base.copy()
    pose[2, 3] += 0.07  # every slider past its upper stroke end (+60 mm)
    with pytest.raises(StrokeLimitError) as from_positions:
        robot.slider_positions(pose)
    with pytest.raises(StrokeLimitError) as from_forces:
        robot.actuator_forces(BodyState.at_rest(pose), BodyState.at_rest(np.eye(4)))
    assert from_positions.value.slider == from_forces.value.slider
    assert from_positions.value.position == pytest.approx(from_forces.value.position)
    q = robot.slider_positions(pose, check_limits=False)
    assert np.all(q > robot.params.stroke_max)
