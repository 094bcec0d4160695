"""itd_pin/robots/itd2/models.py: the ITD II's chain hooks and control model, each against an
independent route (Pinocchio's frame velocity, the closed form in NumPy). The strut check's
one-state/batch agreement: tests/robots/itd2/test_strut_check.py."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState
from itd_pin.robots.itd2 import kinematics as closed_form
from itd_pin.robots.itd2.models import ClosedFormControlModel, _strut_ratio
from tests.conftest import random_motion_pair

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def chain(robot):
    return robot.chain("distributed")


def test_initial_state_moves_the_tool_and_the_base_as_asked(robot, chain):
    tool, base = random_motion_pair(robot, np.random.default_rng(11))
    q, v = chain.initial_state(tool, base)
    assert np.abs(chain.closure_residual(q)).max() <= 1e-12
    model, data = chain.model, chain.model.createData()
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    idx = robot.indices
    for frame, body in ((idx.tool_frame, tool), (idx.base_frame, base)):
        np.testing.assert_allclose(data.oMf[frame].homogeneous, body.pose, atol=1e-12)
        twist = pin.getFrameVelocity(model, data, frame, LWA).vector
        np.testing.assert_allclose(twist, body.twist, atol=1e-11)


def test_the_strut_ratio_is_the_closed_forms(robot, chain):
    """σ r_st,z / l from the chain's coordinates equals the closed form's strut vectors."""
    rng = np.random.default_rng(12)
    p, data = robot.params, chain._strut_check_data()
    for _ in range(3):
        tool, base = random_motion_pair(robot, rng)
        q, _ = chain.initial_state(tool, base)
        poses = closed_form.slider_poses(p, np.linalg.inv(base.pose) @ tool.pose)
        expected = p.assembly_mode * poses.r_st[..., 2] / p.strut_lengths
        np.testing.assert_allclose(_strut_ratio(q, *data), expected.ravel(), atol=1e-12)


def test_control_model_references_are_the_closed_form(robot):
    tool, base = random_motion_pair(robot, np.random.default_rng(13))
    q_d, qd_d, mass = (np.squeeze(x) for x in ClosedFormControlModel(robot).references(tool, base))
    kin = closed_form.slider_kinematics(robot.params, tool, base)  # the NumPy reference
    np.testing.assert_allclose(q_d, kin.poses.q.ravel(), atol=1e-14)
    np.testing.assert_allclose(qd_d, kin.qd.ravel(), atol=1e-12)
    tool_in_base = np.linalg.inv(base.pose) @ tool.pose
    np.testing.assert_allclose(mass, robot.actuator_mass_matrix(tool_in_base), rtol=1e-12)
    rest = BodyState.at_rest(base.pose @ robot.params.tool_home_in_base)
    _, qd_rest, _ = ClosedFormControlModel(robot).references(rest, BodyState.at_rest(base.pose))
    np.testing.assert_allclose(qd_rest, 0.0, atol=1e-15)
