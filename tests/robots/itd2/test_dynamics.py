"""Inverse dynamics two ways: the closed form (eqs. 18-19) and Pinocchio on the closed chain."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import (
    BodyState,
    InvalidInputError,
    Robot,
    SingularityError,
    StrokeLimitError,
    UnreachablePoseError,
)
from itd_pin.robots.itd2 import RobotParams
from itd_pin.robots.itd2.dynamics import FORCE_COMPONENTS
from tests.conftest import SmoothMotion, random_motion_pair, random_rigid, random_workspace_pose


def _stack(states: list[BodyState]) -> BodyState:
    return BodyState.stack(states)


def test_closed_form_equals_pinocchio_lumped_at_200_states(robot):
    """The paper's model and Pinocchio's RNEA on the lumped closed chain: the same physics."""
    rng = np.random.default_rng(2007)
    pairs = [random_motion_pair(robot, rng) for _ in range(200)]
    tool, base = _stack([t for t, _ in pairs]), _stack([b for _, b in pairs])
    cf = robot.actuator_forces(tool, base, "closed_form").total
    pl = robot.actuator_forces(tool, base, "pinocchio_lumped").total
    scale = np.maximum(np.abs(pl).max(axis=1, keepdims=True), 1.0)
    assert np.abs(cf - pl).max() <= 1e-9 * scale.max()
    assert (np.abs(cf - pl) / scale).max() <= 1e-9


def test_arbitrary_gravity_direction():
    rng = np.random.default_rng(5)
    g = rng.normal(size=3)
    robot = Robot(RobotParams.itd2(), gravity_world=9.81 * g / np.linalg.norm(g))
    for _ in range(20):
        tool, base = random_motion_pair(robot, rng)
        cf = robot.actuator_forces(tool, base, "closed_form").total
        pl = robot.actuator_forces(tool, base, "pinocchio_lumped").total
        assert np.abs(cf - pl).max() <= 1e-9 * max(1.0, np.abs(pl).max())


def test_batched_closed_form_equals_single_calls(robot):
    rng = np.random.default_rng(8)
    pairs = [random_motion_pair(robot, rng) for _ in range(5)]
    batch = robot.actuator_forces(_stack([t for t, _ in pairs]), _stack([b for _, b in pairs]))
    for k, (t, b) in enumerate(pairs):
        single = robot.actuator_forces(t, b)
        np.testing.assert_allclose(batch.total[k], single.total, rtol=0, atol=1e-13)
        for name in FORCE_COMPONENTS:
            np.testing.assert_allclose(
                batch.components[name][k], single.components[name], atol=1e-13
            )


def test_components_sum_exactly_and_vanish_where_physics_says(robot):
    rng = np.random.default_rng(9)
    tool, base = random_motion_pair(robot, rng)
    res = robot.actuator_forces(tool, base)
    assert set(res.components) == set(FORCE_COMPONENTS)
    np.testing.assert_allclose(res.components_sum(), res.total, rtol=0, atol=1e-14)
    # pure base translation, tool held still in the world (the paper's Fig. 4 situation)
    base_t = BodyState(base.pose, np.r_[0.05, 0.0, 0.0, 0, 0, 0], np.r_[5.7, 0.0, 0.0, 0, 0, 0])
    still = BodyState.at_rest(tool.pose)
    res_t = robot.actuator_forces(still, base_t)
    assert np.abs(res_t.components["coriolis"]).max() == 0.0
    assert np.abs(res_t.components["centripetal"]).max() == 0.0
    assert np.abs(res_t.components["normal"]).max() > 1e-5
    assert np.abs(res_t.components["slider_inertial"]).max() > 1e-3
    # base rotation (the paper's Fig. 6): Coriolis and centripetal parts appear
    base_r = BodyState(base.pose, np.r_[0, 0, 0, 0.6, 0.2, 0.0], np.r_[0, 0, 0, 4.0, 0, 0])
    res_r = robot.actuator_forces(still, base_r)
    assert np.abs(res_r.components["coriolis"]).max() > 1e-5
    assert np.abs(res_r.components["centripetal"]).max() > 1e-5
    # the no-velocity variant is the full model minus exactly those parts
    nv = robot.actuator_forces(still, base_r, "closed_form_no_velocity_terms")
    velocity = sum(res_r.components[k] for k in ("centripetal", "coriolis", "normal"))
    np.testing.assert_allclose(nv.total, res_r.total - velocity, atol=1e-14)
    assert set(nv.components) == {"tool_inertial", "slider_inertial", "gravity"}


@pytest.mark.parametrize("model", ["closed_form", "pinocchio_lumped", "pinocchio_distributed"])
def test_static_equilibrium_with_a_tilted_base(robot, model):
    """At rest: the actuators carry the moving weight along the guides, the hand all of it."""
    rng = np.random.default_rng(10)
    p = robot.params
    moving = p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()
    total_mass = moving + p.base_mass
    for _ in range(5):
        base_pose = random_rigid(rng)
        tool = BodyState.at_rest(base_pose @ random_workspace_pose(robot, rng))
        res = robot.actuator_forces(tool, BodyState.at_rest(base_pose), model)
        g_base = base_pose[:3, :3].T @ robot.gravity_world
        assert res.total.sum() == pytest.approx(-moving * g_base[2], rel=1e-12, abs=1e-12)
        if model.startswith("pinocchio"):
            hand_world = base_pose[:3, :3] @ res.hand_wrench_base[:3]
            np.testing.assert_allclose(hand_world, -total_mass * robot.gravity_world, atol=1e-12)


@pytest.mark.parametrize("strut_model", ["lumped", "distributed"])
@pytest.mark.parametrize("moving_base", [False, True])
def test_virtual_power_equals_rate_of_energy(robot, strut_model, moving_base):
    r"""Actuator (and hand) power = d/dt (kinetic + potential energy) from Pinocchio's energies.

    With the base fixed: :math:`\sum F_i \dot q_i = \dot E`. With the hand moving
    the base, the hand's power :math:`w \cdot \nu_B` adds in: this checks the
    hand wrench. The closure forces do no work.
    """
    rng = np.random.default_rng(11 + moving_base)
    clm = robot.closed_loop(strut_model)
    model, data = clm.model, clm.model.createData()
    base0 = random_rigid(rng, 0.1, 0.5)
    if moving_base:
        base_motion = SmoothMotion(rng, base0[:3, 3], base0[:3, :3], 0.005, 0.02)
    else:
        base_motion = SmoothMotion(rng, base0[:3, 3], base0[:3, :3], 0.0, 0.0)
    tool0 = base0 @ robot.params.tool_home_in_base
    tool_motion = SmoothMotion(rng, tool0[:3, 3], tool0[:3, :3], 0.005, 0.02)

    def energy(t):
        q, v, _ = robot.state(tool_motion.state(t), base_motion.state(t), strut_model)
        return pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(
            model, data, q
        )

    h = 1e-3
    c1 = np.array([-1, 9, -45, 0, 45, -9, 1]) / 60.0
    idx = robot.indices
    for t in (0.13, 0.71):
        tool, base = tool_motion.state(t), base_motion.state(t)
        res = robot.actuator_forces(tool, base, f"pinocchio_{strut_model}")
        _, v, _ = robot.state(tool, base, strut_model)
        power = res.total @ v[idx.slider_v] + res.hand_wrench_base @ v[idx.base_v]
        de_dt = c1 @ np.array([energy(t + k * h) for k in range(-3, 4)]) / h
        assert power == pytest.approx(de_dt, rel=1e-7, abs=1e-9)


def test_distributed_minus_lumped_vanishes_with_the_strut_mass(robot):
    rng = np.random.default_rng(12)
    states = [random_motion_pair(robot, rng) for _ in range(5)]
    diffs = []
    for scale in (1.0, 1e-3, 0.0):
        params = dataclasses.replace(robot.params, strut_masses=robot.params.strut_masses * scale)
        r = Robot(params)
        d = 0.0
        for tool, base in states:
            f_l = r.actuator_forces(tool, base, "pinocchio_lumped").total
            f_d = r.actuator_forces(tool, base, "pinocchio_distributed").total
            d = max(d, np.abs(f_d - f_l).max())
        diffs.append(d)
    assert diffs[0] > 1e-4  # the strut inertia matters at full mass
    assert diffs[1] == pytest.approx(diffs[0] * 1e-3, rel=1e-6)  # linear in the strut mass
    assert diffs[2] <= 1e-12


def test_actuator_mass_matrix(robot):
    rng = np.random.default_rng(13)
    poses = np.array([random_workspace_pose(robot, rng) for _ in range(10)])
    mq = robot.actuator_mass_matrix(poses)
    mq_pin = robot.actuator_mass_matrix(poses, "pinocchio_lumped")
    np.testing.assert_allclose(mq, mq_pin, rtol=0, atol=1e-12 * np.abs(mq).max())
    assert np.all(np.linalg.eigvalsh(mq) > 0)
    np.testing.assert_allclose(mq, np.swapaxes(mq, 1, 2), atol=1e-15)
    # kinetic energy identity with the base fixed: 1/2 qd^T M_q qd = Pinocchio's KE
    clm = robot.closed_loop("distributed")
    data = clm.model.createData()
    tool = BodyState(poses[0], rng.normal(size=6) * [0.1, 0.1, 0.1, 1, 1, 1], np.zeros(6))
    q, v, _ = robot.state(tool, BodyState.at_rest(np.eye(4)), "distributed")
    qd = v[robot.indices.slider_v]
    mq_d = robot.actuator_mass_matrix(poses[0], "pinocchio_distributed")
    ke = pin.computeKineticEnergy(clm.model, data, q, v)
    assert 0.5 * qd @ mq_d @ qd == pytest.approx(ke, rel=1e-12)


# ----------------------------------------------------------------- bad input
def test_outside_the_stroke_is_refused(robot):
    params = dataclasses.replace(robot.params, stroke_max=np.full(6, 0.005))
    r = Robot(params)
    pose = params.tool_home_in_base.copy()
    pose[2, 3] += 0.01  # 10 mm forward: every slider needs ~10 mm > 5 mm stroke
    tool, base = BodyState.at_rest(pose), BodyState.at_rest(np.eye(4))
    for model in ("closed_form", "pinocchio_lumped"):
        with pytest.raises(StrokeLimitError) as err:
            r.actuator_forces(tool, base, model)
        assert err.value.stroke == (params.stroke_min[err.value.slider], 0.005)
        assert err.value.position > 0.005
    assert r.actuator_forces(tool, base, check_limits=False).total.shape == (6,)


def test_unreachable_and_singular_are_refused(robot):
    pose = robot.params.tool_home_in_base.copy()
    pose[0, 3] += 0.2
    with pytest.raises(UnreachablePoseError):
        robot.actuator_forces(BodyState.at_rest(pose), BodyState.at_rest(np.eye(4)))
    # a strut with its slider exactly level with its tool joint: cannot push along the guide
    p = robot.params
    flat = p.tool_home_in_base.copy()
    d = p.slider_guides_xy[0] - (flat[:2, 3] + p.tool_joints[0, :2])
    flat[:2, 3] -= d / np.linalg.norm(d) * (p.strut_lengths[0] * (1 - 1e-14) - np.linalg.norm(d))
    with pytest.raises(SingularityError, match="across its guide"):
        robot.actuator_forces(BodyState.at_rest(flat), BodyState.at_rest(np.eye(4)))


def test_mismatched_batches_and_unknown_model_are_refused(robot):
    tool = BodyState.at_rest(np.stack([robot.params.tool_home_in_base] * 3))
    base = BodyState.at_rest(np.stack([np.eye(4)] * 2))
    for model in ("closed_form", "pinocchio_lumped"):
        with pytest.raises(
            InvalidInputError, match=r"batch sizes differ.*\(3, 4, 4\).*\(2, 4, 4\)"
        ):
            robot.actuator_forces(tool, base, model)
    with pytest.raises(InvalidInputError, match="expected one of"):
        robot.actuator_forces(tool[0], base[0], "newton")


@pytest.mark.parametrize("strut_model", ["lumped", "distributed"])
def test_lean_pinocchio_path_equals_the_generic_one(robot, strut_model):
    """actuator_forces("pinocchio_*") takes a lean path; the generic closure code is the oracle."""
    rng = np.random.default_rng(17)
    for _ in range(40):
        tool, base = random_motion_pair(robot, rng)
        ref = robot.closed_loop_forces(tool, base, strut_model, check_limits=False)
        got = robot.actuator_forces(tool, base, f"pinocchio_{strut_model}", check_limits=False)
        scale = max(1.0, np.abs(ref.actuator).max())
        np.testing.assert_allclose(got.total, ref.actuator, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(
            got.hand_wrench_base, ref.root_wrench, rtol=0, atol=1e-12 * scale
        )
        np.testing.assert_allclose(got.closure_forces, ref.closure, rtol=0, atol=1e-12 * scale)
