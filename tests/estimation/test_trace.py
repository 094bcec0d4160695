"""itd_pin/estimation/trace.py: the true-minus-estimated error state and the NEES, on traces
built by hand from the truth (no filter run): the IMU point's position and velocity by pose
composition and central differences, not the module's lever-arm formula."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.control.sensing.imu import ImuSamples
from itd_pin.control.sensors import Imu
from itd_pin.estimation.trace import EstimatorTrace
from itd_pin.state import BodyState

HAND = motion.tremor(seed=0) + motion.drift(seed=1)
IMU = Imu(
    accel_scale=np.array([0.004, -0.003, 0.005]),
    gyro_scale=np.array([-0.003, 0.004, 0.002]),
    misalignment=np.array([0.01, -0.02, 0.015]),
    lever_arm=np.array([0.02, -0.01, -0.03]),
)
TIME = np.arange(0.0, 0.05, 1e-3)
IDX = np.array([3, 10, 25, 40])


def _samples() -> ImuSamples:
    rng = np.random.default_rng(0)
    n = TIME.size
    return ImuSamples(
        TIME, np.zeros((n, 3)), np.zeros((n, 3)), rng.normal(size=(n, 3)) * 0.1,
        rng.normal(size=(n, 3)) * 0.01, 0.0,
    )  # fmt: skip


def _point(t: float) -> np.ndarray:
    return (HAND.state(t).pose @ np.r_[IMU.lever_arm, 1.0])[:3]


def _exact(samples: ImuSamples, **changes) -> EstimatorTrace:
    """The trace of a filter that knows everything (the IMU frame's state, its biases and
    the unit's scale factors and misalignment), with ``changes`` applied."""
    h = 1e-5
    t = TIME[IDX]
    rot = np.array([HAND.state(s).pose[:3, :3] @ pin.exp3(IMU.misalignment) for s in t])
    fields = dict(
        time=t,
        imu_index=IDX,
        rotation=rot,
        position=np.array([_point(s) for s in t]),
        velocity=np.array([(_point(s + h) - _point(s - h)) / (2 * h) for s in t]),
        accel_bias=samples.accel_bias[IDX],
        gyro_bias=samples.gyro_bias[IDX],
        covariance=np.tile(np.diag(np.arange(1.0, 25.0)) * 1e-4, (IDX.size, 1, 1)),
        accepted=0,
        rejected=0,
        base=BodyState.stack([HAND.state(s) for s in t]),
        accel_scale=np.tile(IMU.accel_scale, (IDX.size, 1)),
        gyro_scale=np.tile(IMU.gyro_scale, (IDX.size, 1)),
        misalignment=np.tile(IMU.misalignment, (IDX.size, 1)),
    )
    fields.update(changes)
    return EstimatorTrace(**fields)


def test_a_filter_that_knows_the_truth_has_no_error():
    samples = _samples()
    err = _exact(samples).errors(HAND, IMU, samples)
    assert err.shape == (IDX.size, 24)
    np.testing.assert_allclose(err, 0.0, atol=1e-9)  # the central differences' 1e-10
    assert np.abs(_point(TIME[IDX[0]]) - HAND.state(TIME[IDX[0]]).pose[:3, 3]).max() > 0.01


def test_each_estimate_off_by_a_known_amount_shows_in_its_block():
    samples = _samples()
    exact = _exact(samples)
    dp, phi, ds = np.array([1e-3, -2e-3, 5e-4]), np.array([0.01, -0.02, 0.03]), 1e-3
    trace = _exact(
        samples,
        position=exact.position + dp,
        rotation=exact.rotation @ pin.exp3(phi),
        accel_scale=exact.accel_scale + ds,
        gyro_bias=exact.gyro_bias - 2 * ds,
        misalignment=None,
        gyro_scale=None,
    )
    err = trace.errors(HAND, IMU, samples)
    np.testing.assert_allclose(err[:, 0:3] + dp, 0.0, atol=1e-9)
    np.testing.assert_allclose(err[:, 3:6], 0.0, atol=1e-9)
    np.testing.assert_allclose(err[:, 6:9] + phi, 0.0, atol=1e-12)  # exp(-phi) relative
    np.testing.assert_allclose(err[:, 12:15] - 2 * ds, 0.0, atol=1e-15)
    np.testing.assert_allclose(err[:, 15:18] + ds, 0.0, atol=1e-15)
    np.testing.assert_array_equal(err[:, 18:21], np.tile(IMU.gyro_scale, (IDX.size, 1)))  # None
    for k in range(IDX.size):  # the unit's misalignment, none estimated
        np.testing.assert_allclose(pin.exp3(err[k, 21:24]), pin.exp3(IMU.misalignment), atol=1e-15)


def test_nees_is_the_error_weighted_by_the_covariance():
    samples = _samples()
    trace = _exact(samples, position=_exact(samples).position + 0.01)
    err = trace.errors(HAND, IMU, samples)
    expected = (err**2 / (np.arange(1.0, 25.0) * 1e-4)).sum(axis=1)
    np.testing.assert_allclose(trace.nees(HAND, IMU, samples), expected, rtol=1e-12)
    assert expected.min() > 1.0  # the offset is seen
    np.testing.assert_array_equal(
        trace.nees(HAND, IMU, samples, err), trace.nees(HAND, IMU, samples)
    )
    with pytest.raises(InvalidInputError, match="covariance"):
        _exact(samples, covariance=None).nees(HAND, IMU, samples)
