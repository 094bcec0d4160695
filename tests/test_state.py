"""Rigid-body motion in the world, :mod:`itd_pin.state`: :class:`BodyState` (validation,
batches) and the hand's motion in a free-flyer root's coordinates (Pinocchio's XYZQUAT,
body twist, spatial acceleration), checked against Pinocchio's own ``SE3`` and its
free-flyer kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError
from itd_pin.state import batch_pair, local_motion, root_coordinates, root_coordinates_of


def _states(n: int, seed: int) -> BodyState:
    """``n`` random world states: rotations from small to beyond 2π/3, twists and
    accelerations of order one."""
    rng = np.random.default_rng(seed)
    poses = np.tile(np.eye(4), (n, 1, 1))
    for k, scale in enumerate(np.linspace(1e-3, 3.0, n)):
        poses[k, :3, :3] = pin.exp3(rng.normal(size=3) * scale)
        poses[k, :3, 3] = rng.normal(size=3)
    return BodyState(poses, rng.normal(size=(n, 6)), rng.normal(size=(n, 6)))


def test_the_batched_conversion_is_the_per_state_se3_computation():
    """Each row of root_coordinates is what pin.SE3 gives state by state: the pose's XYZQUAT,
    the twist in the body's axes (SE3(R, 0).actInv of the world-axes twist), and the
    spatial acceleration (the classical one in the body's axes less ω × v), to 1e-15."""
    states = _states(400, 3)
    xyzquat, twist, acc = root_coordinates(states)
    for k in range(len(states)):
        pose = pin.SE3(states.pose[k])
        axes = pin.SE3(pose.rotation, np.zeros(3))
        nu = axes.actInv(pin.Motion(states.twist[k]))
        classical = axes.actInv(pin.Motion(states.acceleration[k]))
        spatial = np.r_[classical.linear - np.cross(nu.angular, nu.linear), classical.angular]
        assert np.array_equal(xyzquat[k], pin.SE3ToXYZQUAT(pose))
        assert np.abs(twist[k] - nu.vector).max() <= 1e-15 * (1 + np.abs(nu.vector).max())
        assert np.abs(acc[k] - spatial).max() <= 1e-15 * (1 + np.abs(spatial).max())


def test_pinocchios_free_flyer_gives_back_the_world_motion():
    """The root's coordinates in a free-flyer model: Pinocchio's frame velocity and classical
    acceleration in LOCAL_WORLD_ALIGNED are the state's world-axes twist and acceleration
    (docs/CONVENTIONS.md), its placement the pose."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    data = model.createData()
    states = _states(50, 4)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k, (q, v, a) in enumerate(zip(*root_coordinates(states), strict=True)):
        pin.forwardKinematics(model, data, q, v, a)
        assert np.abs(data.oMi[1].homogeneous - states.pose[k]).max() <= 1e-15 * 4
        twist = pin.getVelocity(model, data, 1, lwa).vector
        acc = pin.getClassicalAcceleration(model, data, 1, lwa).vector
        assert np.abs(twist - states.twist[k]).max() <= 1e-14
        assert np.abs(acc - states.acceleration[k]).max() <= 1e-14


def test_one_state_is_its_batch_of_one_bit_for_bit():
    """local_motion and root_coordinates_of are the batch's row exactly (one conversion,
    one rounding), wherever in a batch the state sits and whatever the batch's size."""
    states = _states(200, 5)
    xyzquat, twist, acc = root_coordinates(states)
    half = root_coordinates(states[np.arange(1, 200, 2)])
    for k in range(len(states)):
        nu, spatial = local_motion(states[k])
        q1, nu1, spatial1 = root_coordinates_of(states[k])
        assert np.array_equal(q1, xyzquat[k]) and np.array_equal(nu1, twist[k])
        assert np.array_equal(nu.vector, twist[k])
        assert np.array_equal(spatial.vector, acc[k]) and np.array_equal(spatial1.vector, acc[k])
        if k % 2:
            assert np.array_equal(half[1][k // 2], twist[k])
            assert np.array_equal(half[2][k // 2], acc[k])


def test_a_body_state_refuses_what_is_not_a_motion_naming_the_field():
    """Wrong shapes, mismatched batches, non-finite values and a pose that is not a rigid
    transform are refused with the field's name; the arrays of a valid one are read-only."""
    pose = np.eye(4)
    for kwargs, field in (
        ({"pose": np.eye(3)}, "pose"),
        ({"twist": np.zeros(5)}, "twist"),
        ({"pose": np.tile(np.eye(4), (2, 1, 1)), "acceleration": np.zeros((3, 6))}, "twist"),
        ({"acceleration": np.r_[0, 0, np.nan, 0, 0, 0]}, "acceleration"),
        ({"pose": np.diag([2.0, 1.0, 1.0, 1.0])}, "pose"),
        ({"twist": ["a"] * 6}, "pose/twist/acceleration"),
    ):
        args = {"pose": pose, "twist": np.zeros(6), "acceleration": np.zeros(6), **kwargs}
        with pytest.raises(InvalidInputError, match=f"'{field}'"):
            BodyState(**args)
    state = BodyState(pose, np.ones(6), np.zeros(6))
    with pytest.raises(ValueError):
        state.twist[0] = 2.0


def test_batches_stack_index_and_pair():
    """stack then index gives back each state; as_batch adds the axis once; batch_pair
    refuses different batch sizes and an unbatched state cannot be indexed."""
    states = _states(5, 6)
    rows = [states[k] for k in range(5)]
    again = BodyState.stack(rows)
    assert len(again) == 5 and again.batched and not rows[0].batched
    assert np.array_equal(again.pose, states.pose) and np.array_equal(again.twist, states.twist)
    assert rows[0].as_batch().batch_size == 1 and states.as_batch() is states
    tool, base = batch_pair(rows[0], rows[1])
    assert tool.pose.shape == base.pose.shape == (1, 4, 4)
    with pytest.raises(InvalidInputError, match="batch sizes differ"):
        batch_pair(states, rows[0])
    with pytest.raises(InvalidInputError, match="index"):
        rows[0][0]
    with pytest.raises(InvalidInputError, match="states"):
        BodyState.stack([states])
    rest = BodyState.at_rest(states.pose)
    assert not rest.twist.any() and rest.batch_size == 5


def test_batched_xyzquat_is_pinocchios_bit_for_bit():
    """The base grid's vectorised XYZQUAT against ``pin.SE3ToXYZQUAT`` pose by pose:
    small and large rotations (both branches), slightly non-orthonormal ones."""
    import pinocchio as pin

    from itd_pin.state import xyzquat_batch

    rng = np.random.default_rng(5)
    poses = np.tile(np.eye(4), (3000, 1, 1))
    for k, scale in enumerate(np.repeat([1e-4, 0.3, 3.0], 1000)):
        poses[k, :3, :3] = pin.exp3(rng.normal(size=3) * scale)
        poses[k, :3, 3] = rng.normal(size=3)
    poses[::2, :3, :3] += 1e-9 * rng.normal(size=(1500, 3, 3))
    ref = np.array([pin.SE3ToXYZQUAT(pin.SE3(m)) for m in poses])
    got = xyzquat_batch(poses)
    assert np.array_equal(got, ref)
    # both branches were exercised
    trace = np.trace(poses[:, :3, :3], axis1=1, axis2=2)
    assert (trace > 0).sum() > 1000 and (trace <= 0).sum() > 100
