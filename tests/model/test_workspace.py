"""itd_pin/model/workspace.py: the box of tool poses (``home · (t, Rz Ry Rx)``, ``t`` in root
axes) and its checks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin.exceptions import InvalidInputError
from itd_pin.model.workspace import Workspace


def _home() -> np.ndarray:
    home = np.eye(4)
    home[:3, :3] = pin.rpy.rpyToMatrix(0.4, -0.3, 1.1)  # a turned home: the side matters
    home[:3, 3] = [0.1, -0.2, 0.3]
    return home


def test_samples_fill_the_box_about_the_home_pose():
    half = np.array([0.02, 0.0, 0.05, 0.1, 0.2, 0.0])
    box = Workspace(_home(), half)
    poses = box.sample(400, seed=7)
    assert poses.shape == (400, 4, 4)
    offset = poses[:, :3, 3] - box.home[:3, 3]  # root axes
    rpy = np.array([pin.rpy.matrixToRpy(box.home[:3, :3].T @ p[:3, :3]) for p in poses])
    u = np.hstack([offset, rpy])
    assert np.all(np.abs(u) <= half + 1e-12)
    moving = half > 0
    assert np.all(np.abs(u[:, moving]).max(axis=0) > 0.9 * half[moving])  # the box is filled
    np.testing.assert_allclose(np.mean(u[:, moving] / half[moving], axis=0), 0.0, atol=0.1)
    np.testing.assert_array_equal(poses[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (400, 1)))


def test_seeded_and_reproducible():
    box = Workspace(_home(), np.full(6, 0.01))
    np.testing.assert_array_equal(box.sample(5, seed=1), box.sample(5, seed=1))
    assert not np.allclose(box.sample(5, seed=1), box.sample(5, seed=2))


def test_bad_boxes_are_refused():
    with pytest.raises(InvalidInputError, match="half_range"):
        Workspace(np.eye(4), np.array([0.01, -0.01, 0, 0, 0, 0]))
    with pytest.raises(InvalidInputError, match="half_range"):
        Workspace(np.eye(4), np.zeros(5))
    skewed = np.eye(4)
    skewed[0, 1] = 0.5
    with pytest.raises(InvalidInputError, match="home"):
        Workspace(skewed, np.zeros(6))
