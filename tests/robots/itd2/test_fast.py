"""The compiled closed-form kernel equals the NumPy reference implementation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from itd_pin import BodyState, InvalidInputError, Robot, SingularityError, UnreachablePoseError
from itd_pin.robots.itd2 import RobotParams, _fast
from itd_pin.robots.itd2.dynamics import FORCE_COMPONENTS
from tests.conftest import random_motion_pair


def _batch(robot, rng, n):
    pairs = [random_motion_pair(robot, rng) for _ in range(n)]

    def stack(states):
        return BodyState.stack(states)

    return stack([t for t, _ in pairs]), stack([b for _, b in pairs])


@pytest.mark.parametrize("n", [1, 300, _fast.PARALLEL_THRESHOLD + 5])
@pytest.mark.slow
def test_compiled_equals_numpy(n):
    # lateral slider centre-of-gravity offsets and a tool centre-of-gravity offset
    # exercise every term of eqs. (17)-(19)
    params = dataclasses.replace(
        RobotParams.itd2(),
        slider_com_offsets=np.tile([0.003, -0.002, -0.01], (6, 1)),
        tool_com=np.array([0.001, -0.002, 0.004]),
    )
    robot = Robot(params, gravity_world=[0.5, -1.0, -9.7])
    rng = np.random.default_rng(n)
    tool, base = _batch(robot, rng, n)
    fast = robot.actuator_forces(tool, base, backend="compiled")
    ref = robot.actuator_forces(tool, base, backend="python")
    scale = np.abs(ref.total).max()
    np.testing.assert_allclose(fast.total, ref.total, rtol=0, atol=1e-14 * scale)
    for name in FORCE_COMPONENTS:
        np.testing.assert_allclose(
            fast.components[name], ref.components[name], rtol=0, atol=1e-14 * scale
        )


def test_compiled_single_sample_and_no_velocity_variant(robot):
    rng = np.random.default_rng(3)
    tool, base = random_motion_pair(robot, rng)
    for model in ("closed_form", "closed_form_no_velocity_terms"):
        fast = robot.actuator_forces(tool, base, model, backend="compiled")
        ref = robot.actuator_forces(tool, base, model, backend="python")
        assert fast.total.shape == (6,)
        np.testing.assert_allclose(fast.total, ref.total, rtol=1e-12, atol=1e-13)
        assert set(fast.components) == set(ref.components)


def test_compiled_errors_match_the_reference(robot):
    pose = robot.params.tool_home_in_base.copy()
    pose[0, 3] += 0.2
    tool = BodyState.at_rest(np.stack([robot.params.tool_home_in_base, pose]))
    base = BodyState.at_rest(np.stack([np.eye(4)] * 2))
    with pytest.raises(UnreachablePoseError) as fast_err:
        robot.actuator_forces(tool, base, backend="compiled")
    with pytest.raises(UnreachablePoseError) as ref_err:
        robot.actuator_forces(tool, base, backend="python")
    assert (fast_err.value.strut, fast_err.value.sample) == (
        ref_err.value.strut,
        ref_err.value.sample,
    )
    assert fast_err.value.excess == pytest.approx(ref_err.value.excess, rel=1e-12)
    p = robot.params
    flat = p.tool_home_in_base.copy()
    d = p.slider_guides_xy[0] - (flat[:2, 3] + p.tool_joints[0, :2])
    flat[:2, 3] -= d / np.linalg.norm(d) * (p.strut_lengths[0] * (1 - 1e-14) - np.linalg.norm(d))
    with pytest.raises(SingularityError, match="across its guide"):
        robot.actuator_forces(BodyState.at_rest(flat), BodyState.at_rest(np.eye(4)))


def _forces_in_child(n: int) -> np.ndarray:
    """A large (threaded) closed-form batch, in a worker process."""
    robot = Robot.itd2()
    tool, base = _batch(robot, np.random.default_rng(5), n)
    return robot.actuator_forces(tool, base).total


@pytest.mark.slow
def test_threaded_kernel_before_a_fork_and_thread_count():
    """A threaded batch in the parent, then fork-started workers run it too (no pool survives
    a call: nothing to deadlock on in the child); 1 thread or several give the same numbers."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    n = _fast.PARALLEL_THRESHOLD + 7
    _fast.set_threads(2)
    try:
        parent = _forces_in_child(n)
        _fast.set_threads(1)
        np.testing.assert_array_equal(_forces_in_child(n), parent)
    finally:
        _fast.set_threads(None)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        futures = [pool.submit(_forces_in_child, n) for _ in range(2)]
        for f in futures:
            np.testing.assert_array_equal(f.result(timeout=120), parent)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(InvalidInputError, match="positive integer"):
            _fast.set_threads(bad)
    assert _fast.threads() >= 1


def test_compiled_references_equal_numpy_and_defer_to_it(monkeypatch, robot):
    """A controller's q, qd and M_q in one compiled pass: within 1e-13 of the NumPy reference
    (a tool centre-of-gravity offset, random moving states); where a strut cannot reach, or
    the Frobenius bound does not clear the conditioning limit, the reference decides: the
    same error, or its own values."""
    from itd_pin.robots.itd2 import dynamics
    from itd_pin.robots.itd2.kinematics import slider_rates

    params = dataclasses.replace(RobotParams.itd2(), tool_com=np.array([0.001, -0.002, 0.004]))
    bot = Robot(params)
    tool, base = _batch(bot, np.random.default_rng(12), 400)
    pack = bot._kernel_constants(False)
    poses, qd = slider_rates(params, tool, base)
    ref = (poses.q, qd, bot.actuator_mass_matrix(poses.tool_in_base))
    fast = _fast.closed_form_references(params, pack, tool, base)
    for got, want in zip(fast, ref, strict=True):
        assert got.shape == want.shape
        assert np.abs(got - want).max() <= 1e-13 * np.abs(want).max()
    assert np.abs(qd).max() > 1e-3  # moving states
    # a strut that cannot reach: the reference's error (strut, sample)
    far = tool.pose.copy()
    far[7, 0, 3] += 0.3
    errors = []
    for call in (
        lambda t: _fast.closed_form_references(params, pack, t, base),
        lambda t: slider_rates(params, t, base),
    ):
        with pytest.raises(UnreachablePoseError) as err:
            call(BodyState(far, tool.twist, tool.acceleration))
        errors.append((str(err.value), err.value.sample))
    assert errors[0] == errors[1] and errors[0][1] == 7
    # the bound is not cleared: the reference's refusal, word for word
    monkeypatch.setattr(dynamics, "MAX_JACOBIAN_CONDITION", 1.0)
    errors = []
    for call in (
        lambda: _fast.closed_form_references(params, pack, tool, base),
        lambda: bot.actuator_mass_matrix(poses.tool_in_base),
    ):
        with pytest.raises(SingularityError) as err:
            call()
        errors.append(str(err.value))
    assert errors[0] == errors[1] and "sample 0" in errors[0]
    # a bound above the limit but every condition number inside it: the reference's values
    cond = np.linalg.cond(bot.actuator_jacobian(poses.tool_in_base))
    monkeypatch.setattr(dynamics, "MAX_JACOBIAN_CONDITION", float(cond.max()) * 1.0001)
    for got, want in zip(_fast.closed_form_references(params, pack, tool, base), ref, strict=True):
        assert np.array_equal(got, want)
