"""Input checks (itd_pin._validation): near-rotations (float32, six decimals) repaired to the
nearest rotation, the rest refused with a typed error naming the argument."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError
from itd_pin._validation import ROTATION_TOLERANCE, check_homogeneous


def _rotation(seed=3):
    rng = np.random.default_rng(seed)
    return pin.exp3(rng.normal(size=3))


def test_float32_and_six_decimal_rotations_are_accepted_and_repaired(robot):
    exact = robot.params.tool_home_in_base.copy()
    exact[:3, :3] = exact[:3, :3] @ _rotation()
    for approx in (exact.astype(np.float32).astype(float), np.round(exact, 6)):
        err = np.abs(approx[:3, :3].T @ approx[:3, :3] - np.eye(3)).max()
        assert 1e-12 < err < ROTATION_TOLERANCE
        fixed = check_homogeneous(approx, "pose")
        assert np.abs(fixed[:3, :3].T @ fixed[:3, :3] - np.eye(3)).max() < 1e-14
        assert np.abs(fixed - exact).max() < 2e-6  # the nearest rotation: back near the truth
        state = BodyState.at_rest(approx)
        assert np.abs(state.pose[:3, :3].T @ state.pose[:3, :3] - np.eye(3)).max() < 1e-14
        q = robot.slider_positions(approx)
        np.testing.assert_allclose(q, robot.slider_positions(exact), atol=1e-5)


def test_rotations_beyond_the_tolerance_are_refused_and_exact_ones_untouched():
    pose = np.eye(4)
    pose[:3, :3] = _rotation() * (1 + 1e-5)
    with pytest.raises(InvalidInputError, match="not a proper rotation"):
        check_homogeneous(pose, "pose")
    pose[:3, :3] = _rotation() @ np.diag([1.0, 1.0, -1.0])  # a reflection
    with pytest.raises(InvalidInputError, match="det"):
        check_homogeneous(pose, "pose")
    exact = np.eye(4)
    assert check_homogeneous(exact, "pose") is exact
