"""Closed-form kinematics, eqs. (1)–(17), against Pinocchio and finite differences."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError, Robot, SingularityError, UnreachablePoseError
from itd_pin.robots.itd2 import RobotParams
from itd_pin.robots.itd2 import kinematics as closed_form
from tests.conftest import SmoothMotion, random_motion_pair, random_rigid, random_workspace_pose

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def test_ik_meets_every_tool_joint_at_200_poses(robot):
    """Closed-form q and strut angles, put through Pinocchio FK, close every loop to 1e-12 m."""
    rng = np.random.default_rng(20070101)
    model, data = robot.model, robot.model.createData()
    idx = robot.indices
    worst = 0.0
    for _ in range(250):
        base = random_rigid(rng)
        tool = base @ random_workspace_pose(robot, rng)
        q = robot.configuration(tool, base, polish=False)
        pin.framesForwardKinematics(model, data, q)
        for i in range(6):
            gap = (
                data.oMf[idx.strut_end_frames[i]].translation
                - data.oMf[idx.tool_joint_frames[i]].translation
            )
            worst = max(worst, np.abs(gap).max())
        np.testing.assert_allclose(data.oMf[idx.tool_frame].homogeneous, tool, atol=1e-13)
    assert worst <= 1e-12, worst


def test_batch_equals_single(robot):
    rng = np.random.default_rng(3)
    pairs = [random_motion_pair(robot, rng) for _ in range(7)]
    tool = BodyState(
        np.array([t.pose for t, _ in pairs]),
        np.array([t.twist for t, _ in pairs]),
        np.array([t.acceleration for t, _ in pairs]),
    )
    base = BodyState(
        np.array([b.pose for _, b in pairs]),
        np.array([b.twist for _, b in pairs]),
        np.array([b.acceleration for _, b in pairs]),
    )
    batch = robot.slider_kinematics(tool, base)
    for n, (t, b) in enumerate(pairs):
        single = robot.slider_kinematics(t, b)
        np.testing.assert_allclose(batch.q[n], single.q[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(batch.qd[n], single.qd[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(batch.qdd[n], single.qdd[0], rtol=0, atol=1e-13)
    poses = np.array([np.linalg.inv(b.pose) @ t.pose for t, b in pairs])
    assert robot.slider_positions(poses).shape == (7, 6)
    assert robot.slider_positions(poses[0]).shape == (6,)


def test_slider_rates_are_the_full_kinematics_bit_for_bit(robot):
    """``slider_rates`` (eqs. 1-7 alone: the NumPy reference of a controller's references)
    equals ``slider_kinematics`` bit for bit, and the controller's compiled references
    agree with both to rounding."""
    rng = np.random.default_rng(11)
    pairs = [random_motion_pair(robot, rng) for _ in range(9)]
    tool, base = (
        BodyState(
            *(
                np.array([getattr(p[j], a) for p in pairs])
                for a in ("pose", "twist", "acceleration")
            )
        )
        for j in (0, 1)
    )
    kin = robot.slider_kinematics(tool, base)
    poses, rates = closed_form.slider_rates(robot.params, tool, base)
    assert np.array_equal(poses.r_st, kin.poses.r_st) and np.array_equal(poses.q, kin.q)
    assert np.array_equal(rates, kin.qd)
    assert np.abs(rates).max() > 1e-3  # the states move: the velocities are not trivially equal
    q, qd, mass = robot.control_model().references(tool, base)
    assert np.abs(q - kin.q).max() <= 1e-13 * np.abs(kin.q).max()
    assert np.abs(qd - kin.qd).max() <= 1e-13 * np.abs(kin.qd).max()
    ref = robot.actuator_mass_matrix(kin.poses.tool_in_base)
    assert np.abs(mass - ref).max() <= 1e-13 * np.abs(ref).max()


def _rel(err: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(err).max() / np.abs(ref).max())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_velocity_and_acceleration_vs_finite_differences(robot, seed):
    """qd, qdd from twists equal time derivatives of the pose IK along smooth motions.

    Base and tool both translate and rotate (the base's rotation is where the
    centripetal and Coriolis terms appear); 6th-order central differences.
    """
    rng = np.random.default_rng(seed)
    base_motion = SmoothMotion(
        rng, rng.uniform(-0.2, 0.2, 3), random_rigid(rng)[:3, :3], 0.008, 0.05
    )
    home = robot.params.tool_home_in_base
    base0 = base_motion.pose(0.0)
    tool0 = base0 @ home
    tool_motion = SmoothMotion(rng, tool0[:3, 3], tool0[:3, :3], 0.004, 0.02)

    def q_of(t):
        rel = np.linalg.inv(base_motion.pose(t)) @ tool_motion.pose(t)
        return robot.slider_positions(rel)

    def qd_of(t):
        return robot.slider_kinematics(tool_motion.state(t), base_motion.state(t)).qd[0]

    h = 1e-3
    c1 = np.array([-1, 9, -45, 0, 45, -9, 1]) / 60.0  # 6th-order first derivative
    c2 = np.array([2, -27, 270, -490, 270, -27, 2]) / 180.0  # 6th-order second derivative
    for t in rng.uniform(0.0, 2.0, 4):
        ts = t + h * np.arange(-3, 4)
        qs = np.array([q_of(s) for s in ts])
        qds = np.array([qd_of(s) for s in ts])
        kin = robot.slider_kinematics(tool_motion.state(t), base_motion.state(t))
        qd_fd = c1 @ qs / h
        qdd_fd = c2 @ qs / h**2
        qdd_fd_from_qd = c1 @ qds / h
        assert _rel(kin.qd[0] - qd_fd, kin.qd[0]) <= 1e-7
        assert _rel(kin.qdd[0] - qdd_fd, kin.qdd[0]) <= 1e-7
        assert _rel(kin.qdd[0] - qdd_fd_from_qd, kin.qdd[0]) <= 1e-7


def test_velocity_and_acceleration_vs_pinocchio(robot):
    """Closed form vs Pinocchio at 200 random states with a moving, rotating, tilted base.

    Pinocchio's side solves the 18 slider and universal-joint rates from the
    closure Jacobian and drift (robot.state), independently of eqs. (6)-(17);
    the tool-joint and slider-joint motions are compared with Pinocchio's frame
    velocities and classical accelerations.
    """
    rng = np.random.default_rng(42)
    model = robot.model
    data = model.createData()
    idx = robot.indices
    worst = {"qd": 0.0, "qdd": 0.0, "joint_v": 0.0, "joint_a": 0.0, "slider_a": 0.0}
    for _ in range(200):
        tool, base = random_motion_pair(robot, rng)
        kin = robot.slider_kinematics(tool, base)
        q, v, a = robot.state(tool, base)
        worst["qd"] = max(worst["qd"], _rel(kin.qd[0] - v[idx.slider_v], kin.qd[0]))
        worst["qdd"] = max(worst["qdd"], _rel(kin.qdd[0] - a[idx.slider_v], kin.qdd[0]))
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        rb = base.pose[:3, :3]
        vt = np.array(
            [pin.getFrameVelocity(model, data, f, LWA).linear for f in idx.tool_joint_frames]
        )
        at = np.array(
            [
                pin.getFrameClassicalAcceleration(model, data, f, LWA).linear
                for f in idx.tool_joint_frames
            ]
        )
        asl = np.array(
            [
                pin.getFrameClassicalAcceleration(model, data, f, LWA).linear
                for f in idx.slider_frames
            ]
        )
        vt_cf = kin.tool_joint_vel[0] @ rb.T
        at_cf = kin.tool_joint_acc[0] @ rb.T
        as_cf = kin.slider_joint_acc[0] @ rb.T
        worst["joint_v"] = max(worst["joint_v"], _rel(vt_cf - vt, vt))
        worst["joint_a"] = max(worst["joint_a"], _rel(at_cf - at, at))
        worst["slider_a"] = max(worst["slider_a"], _rel(as_cf - asl, asl))
    assert max(worst.values()) <= 1e-10, worst


def test_slider_com_acceleration_vs_pinocchio():
    """Eq. (17) with the alpha_B x r_scg term: slider centre-of-gravity acceleration, base z.

    A lateral centre-of-gravity offset makes the alpha_B x r_scg term (omitted
    by the printed eq. 17) non-zero; the default's axial offset would hide it.
    """
    params = dataclasses.replace(
        RobotParams.itd2(),
        slider_com_offsets=np.tile([0.004, -0.003, -0.010], (6, 1)),
    )
    robot = Robot(params)
    rng = np.random.default_rng(7)
    model = robot.model
    data = model.createData()
    idx = robot.indices
    for _ in range(50):
        tool, base = random_motion_pair(robot, rng)
        kin = robot.slider_kinematics(tool, base)
        q, v, a = robot.state(tool, base)
        pin.forwardKinematics(model, data, q, v, a)
        rb = base.pose[:3, :3]
        for i in range(6):
            jid = model.frames[idx.slider_frames[i]].parentJoint
            com = pin.SE3(np.eye(3), robot.params.slider_com_offsets[i])
            acc = pin.getFrameClassicalAcceleration(model, data, jid, com, LWA).linear
            assert abs((rb.T @ acc)[2] - kin.slider_com_acc_z[0, i]) <= 1e-10 * max(
                1.0, np.abs(acc).max()
            )


def test_components_sum_and_vanish_where_physics_says(robot):
    rng = np.random.default_rng(11)
    tool, base = random_motion_pair(robot, rng)
    kin = robot.slider_kinematics(tool, base)
    np.testing.assert_allclose(sum(kin.qdd_parts.values()), kin.qdd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        sum(kin.slider_com_acc_z_parts.values()), kin.slider_com_acc_z, rtol=0, atol=1e-12
    )
    # pure base translation, tool held still in the world: no centripetal or Coriolis part
    base_t = BodyState(base.pose, np.r_[0.3, -0.2, 0.1, 0, 0, 0], np.r_[4.0, 1.0, -2.0, 0, 0, 0])
    still = BodyState.at_rest(tool.pose)
    kin_t = robot.slider_kinematics(still, base_t)
    for part in ("centripetal", "coriolis"):
        assert np.abs(kin_t.qdd_parts[part]).max() == 0.0
    assert np.abs(kin_t.qdd_parts["normal"]).max() > 1e-3  # strut rotation velocity
    assert np.abs(kin_t.qdd_parts["inertial"]).max() > 1e-2
    # base rotation: both appear
    base_r = BodyState(base.pose, np.r_[0, 0, 0, 1.0, 0.5, 0], np.r_[0, 0, 0, 2.0, 0, 0])
    kin_r = robot.slider_kinematics(still, base_r)
    for part in ("centripetal", "coriolis"):
        assert np.abs(kin_r.qdd_parts[part]).max() > 1e-4


def test_jacobian_matches_fixed_base_velocity(robot):
    rng = np.random.default_rng(5)
    pose = random_workspace_pose(robot, rng)
    twist_b = rng.normal(size=6)
    jac = robot.actuator_jacobian(pose)
    kin = robot.slider_kinematics(
        BodyState(
            pose, np.r_[pose[:3, :3] @ twist_b[:3] * 0 + twist_b[:3], twist_b[3:]], np.zeros(6)
        ),
        BodyState.at_rest(np.eye(4)),
    )
    np.testing.assert_allclose(jac @ twist_b, kin.qd[0], rtol=1e-12, atol=1e-15)


# ----------------------------------------------------------------- bad input
def test_unreachable_pose_names_strut_and_excess(robot):
    pose = robot.params.tool_home_in_base.copy()
    pose[0, 3] += 0.2  # far to +x: the struts on the -x side cannot reach
    with pytest.raises(UnreachablePoseError) as err:
        robot.slider_positions(pose)
    e = err.value
    p = robot.params
    tj = pose[:3, 3] + p.tool_joints[e.strut]
    expected = np.linalg.norm(p.slider_guides_xy[e.strut] - tj[:2]) - p.strut_lengths[e.strut]
    assert e.excess == pytest.approx(expected, rel=1e-12)
    assert e.excess > 0
    assert f"strut {e.strut}" in str(e)
    batch = np.stack([robot.params.tool_home_in_base, pose])
    with pytest.raises(UnreachablePoseError) as err:
        robot.slider_positions(batch)
    assert err.value.sample == 1


def test_singular_pose_is_refused(robot):
    """A strut exactly across its guide (r_st,z = 0) raises SingularityError."""
    p = robot.params
    pose = p.tool_home_in_base.copy()
    # slide the tool sideways along the guide-to-joint direction of strut 0 until it lies flat
    d = p.slider_guides_xy[0] - (pose[:2, 3] + p.tool_joints[0, :2])
    u = d / np.linalg.norm(d)
    pose[:2, 3] -= u * (p.strut_lengths[0] * (1 - 1e-14) - np.linalg.norm(d))
    with pytest.raises(SingularityError, match="across its guide"):
        closed_form.slider_poses(p, pose)


@pytest.mark.parametrize(
    "value, fragment",
    [
        (np.full((4, 4), np.nan), "non-finite"),
        (np.eye(3), "expected shape (4, 4) or (N, 4, 4)"),
        (np.ones((2, 4, 3)), "expected shape"),
        ("pose", "cannot convert"),
    ],
)
def test_bad_pose_input_names_argument(robot, value, fragment):
    with pytest.raises(InvalidInputError) as err:
        robot.slider_positions(value)
    assert "tool_in_base" in str(err.value)
    assert fragment in str(err.value)


def test_non_rigid_transform_refused(robot):
    pose = robot.params.tool_home_in_base.copy()
    pose[:3, :3] *= 1.01
    with pytest.raises(InvalidInputError, match="proper rotation"):
        robot.slider_positions(pose)


def test_empty_batch_refused(robot):
    with pytest.raises(InvalidInputError, match="empty batch"):
        robot.slider_positions(np.zeros((0, 4, 4)))
    with pytest.raises(InvalidInputError, match="pose"):
        BodyState.at_rest(np.zeros((0, 4, 4)))


def test_mismatched_batches_refused(robot):
    tool = BodyState.at_rest(np.stack([robot.params.tool_home_in_base] * 3))
    base = BodyState.at_rest(np.stack([np.eye(4)] * 2))
    with pytest.raises(InvalidInputError, match="batch sizes differ"):
        robot.slider_kinematics(tool, base)


def test_body_state_validates():
    with pytest.raises(InvalidInputError, match="twist"):
        BodyState(np.eye(4), np.zeros(5), np.zeros(6))
    with pytest.raises(InvalidInputError, match="acceleration"):
        BodyState(np.eye(4), np.zeros(6), np.r_[np.zeros(5), np.inf])
    with pytest.raises(InvalidInputError, match="twist"):
        BodyState(np.stack([np.eye(4)] * 2), np.zeros(6), np.zeros((2, 6)))
    s = BodyState.at_rest(np.eye(4))
    assert not s.pose.flags.writeable
