"""itd_pin/robots/itd2/workspace.py: the workspace box's poses and its check, the slider range
against the generic chain's numerical inverse kinematics (not the closed form)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from itd_pin.robots.itd2.workspace import check_workspace, workspace_poses


@pytest.fixture(scope="module")
def corners(robot):
    return check_workspace(robot.params, robot.indices.universal_rotations, n_interior=0)


def _offsets(params, poses):
    home = params.tool_home_in_base
    rpy = np.array([pin.rpy.matrixToRpy(home[:3, :3].T @ p[:3, :3]) for p in poses])
    return np.hstack([poses[:, :3, 3] - home[:3, 3], rpy])


def test_the_64_corners_come_first_then_the_seeded_interior(robot):
    p = robot.params
    scale = np.r_[p.workspace_translation, p.workspace_rotation]
    poses = workspace_poses(p, n_interior=30, seed=4)
    assert poses.shape == (94, 4, 4)
    u = _offsets(p, poses)
    signs = u[:64] / scale
    np.testing.assert_allclose(np.abs(signs), 1.0, atol=1e-12)
    assert len({tuple(np.sign(s)) for s in signs}) == 64  # every corner, once
    assert np.all(np.abs(u[64:]) < scale)
    np.testing.assert_array_equal(poses, workspace_poses(p, n_interior=30, seed=4))


def test_slider_range_and_margin_equal_the_generic_inverse_kinematics(robot, corners):
    """Over the 64 corners: q_min, q_max and the stroke margin from the generic chain's
    Gauss-Newton inverse kinematics (base at the world origin)."""
    p = robot.params
    chain = robot.chain("lumped")
    q = np.array(
        [chain.actuator_positions(chain.inverse_kinematics(pose)) for pose in workspace_poses(p, 0)]
    )
    np.testing.assert_allclose(corners.q_min, q.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(corners.q_max, q.max(axis=0), atol=1e-9)
    margin = np.minimum(q - p.stroke_min, p.stroke_max - q).min()
    assert corners.stroke_margin == pytest.approx(margin, abs=1e-9)
    assert corners.reachable and corners.ok and corners.n_poses == 64
    length = np.mean(np.linalg.norm(p.tool_joints, axis=1))
    assert corners.condition_length == pytest.approx(length, rel=1e-15)
    assert 1.0 <= corners.max_condition < 100.0


def test_a_short_stroke_and_an_unreachable_box_fail_the_check(robot, corners):
    p = robot.params
    short = dataclasses.replace(p, stroke_max=corners.q_max - 1e-3)
    rep = check_workspace(short, robot.indices.universal_rotations, n_interior=0)
    assert rep.stroke_margin == pytest.approx(-1e-3, abs=1e-12)
    assert rep.reachable and not rep.ok
    wide = dataclasses.replace(p, workspace_translation=p.workspace_translation * 20)
    rep = check_workspace(wide, robot.indices.universal_rotations, n_interior=0)
    assert not rep.reachable and not rep.ok and rep.stroke_margin == -np.inf
