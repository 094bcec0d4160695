"""Prescribed motions: analytic twists and accelerations equal the derivatives of the poses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import InvalidInputError, motion


def _fd_twist(m, t, h=1e-5):
    """World-aligned twist by central differences of the pose (log of the rotation increment)."""
    p_m, p_p = m.state(t - h).pose, m.state(t + h).pose
    v = (p_p[:3, 3] - p_m[:3, 3]) / (2 * h)
    w = pin.log3(p_p[:3, :3] @ p_m[:3, :3].T) / (2 * h)
    return np.r_[v, w]


@pytest.mark.parametrize("seed", [0, 1])
def test_multisine_derivatives(seed):
    rng = np.random.default_rng(seed)
    center = np.eye(4)
    center[:3, :3] = pin.exp3(rng.normal(size=3))
    center[:3, 3] = rng.normal(size=3)
    m = motion.MultiSine(
        amplitudes=np.r_[rng.uniform(0, 0.02, 3), rng.uniform(0, 0.1, 3)],
        frequencies=rng.uniform(0.5, 12, 6),
        phases=rng.uniform(0, 2 * np.pi, 6),
        center=center,
    )
    for t in rng.uniform(0, 1, 5):
        s = m.state(t)
        np.testing.assert_allclose(
            s.twist, _fd_twist(m, t), rtol=0, atol=1e-7 * np.abs(s.twist).max()
        )
        h = 1e-5
        acc_fd = (m.state(t + h).twist - m.state(t - h).twist) / (2 * h)
        np.testing.assert_allclose(s.acceleration, acc_fd, atol=1e-5 * np.abs(s.acceleration).max())


def test_sine_axis_and_frequency():
    m = motion.sine("x", 0.001, 12.0)
    assert m.max_frequency == 12.0
    assert m.state(1.0 / 48).pose[0, 3] == pytest.approx(0.001)  # quarter period: peak
    r = motion.sine("rx", np.deg2rad(2), 1.0)
    assert pin.log3(r.state(0.25).pose[:3, :3])[0] == pytest.approx(np.deg2rad(2))
    with pytest.raises(InvalidInputError, match="axis"):
        motion.sine("w", 1.0, 1.0)
    with pytest.raises(InvalidInputError, match="frequencies"):
        motion.MultiSine(np.ones(6), -np.ones(6))


def test_static_pose_is_at_rest():
    pose = np.eye(4)
    pose[:3, 3] = [1, 2, 3]
    s = motion.StaticPose(pose).state(5.0)
    np.testing.assert_array_equal(s.pose, pose)
    assert not s.twist.any() and not s.acceleration.any()
