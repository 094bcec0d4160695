"""The plant: constrained forward dynamics under a prescribed moving base."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from itd_pin import BodyState, InvalidInputError, Robot, SingularityError, StrokeLimitError, motion
from itd_pin.simulation.plant import (
    MAX_STEP,
    Friction,
    IntegrationError,
    Plant,
    PlantConfig,
    TrajectoryError,
)


def _passive(robot_gravity_free, friction=None, duration=2.0):
    plant = Plant(robot_gravity_free, PlantConfig(friction=friction))
    base = motion.StaticPose()
    tool = BodyState(
        robot_gravity_free.params.tool_home_in_base,
        np.r_[0.005, -0.003, 0.004, 0.1, -0.05, 0.08],
        np.zeros(6),
    )
    q0, v0 = plant.initial_state(tool, base.state(0.0))
    res = plant.simulate(base, np.zeros(6), duration, q0, v0, record_every=1)
    return plant, res, np.array([plant.energy(q, v) for q, v in zip(res.q, res.v, strict=True)])


@pytest.mark.slow
def test_passive_motion_conserves_energy():
    """No gravity, no friction, base fixed, zero forces: energy constant to 1e-6 over 2 s."""
    robot = Robot(gravity_world=np.zeros(3))
    _, res, energy = _passive(robot)
    assert res.ok and res.time[-1] == pytest.approx(2.0)
    assert np.ptp(energy) / energy[0] <= 1e-6
    assert res.max_closure_residual() <= 1e-9
    assert np.abs(res.actuator_v).max() > 1e-3  # it really moved
    assert np.ptp(res.actuator_q, axis=0).max() > 1e-3


def test_friction_dissipates_energy_monotonically():
    robot = Robot(gravity_world=np.zeros(3))
    _, _, energy = _passive(robot, friction=Friction(), duration=0.5)
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 0.5 * energy[0]


def _holding_forces(robot, k=3000.0, d=60.0):
    """A joint-space PD about home plus the static holding forces (keeps the sliders in stroke)."""
    idx = robot.indices
    static = robot.actuator_forces(
        BodyState.at_rest(robot.params.tool_home_in_base), BodyState.at_rest(np.eye(4))
    ).total

    def forces(t, q, v):
        return static - k * q[idx.slider_q] - d * v[idx.slider_v]

    return forces


@pytest.mark.slow
def test_closure_residual_stays_below_1e_9_over_10_s_of_shaking(robot):
    shake = motion.MultiSine(
        amplitudes=np.r_[0.002, 0.0015, 0.001, np.deg2rad([1.0, 0.8, 0.5])],
        frequencies=np.r_[5.0, 7.0, 3.0, 6.0, 4.0, 9.0],
        phases=np.r_[0.0, 1.0, 2.0, 0.5, 1.5, 2.5],
    )
    plant = Plant(robot, PlantConfig(step=5e-4))
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), shake.state(0))
    res = plant.simulate(shake, _holding_forces(robot), 10.0, q0, v0, record_every=1)
    assert res.time.size == 20001  # every step checked
    assert res.ok and res.time[-1] == pytest.approx(10.0)
    assert res.max_closure_residual() <= 1e-9
    # the base really moved the mechanism
    assert np.ptp(res.actuator_q, axis=0).max() > 1e-4


def test_base_follows_the_prescribed_motion(robot):
    shake = motion.sine("rx", np.deg2rad(2.0), 2.0)
    plant = Plant(robot)
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), shake.state(0))
    res = plant.simulate(shake, _holding_forces(robot), 0.05, q0, v0, record_every=50)
    idx = robot.indices
    import pinocchio as pin

    for t, q in zip(res.time, res.q, strict=True):
        pose = pin.XYZQUATToSE3(q[idx.base_q]).homogeneous
        np.testing.assert_allclose(pose, shake.state(t).pose, atol=1e-14)


# ----------------------------------------------------------------- bad input
def test_step_too_large_is_refused(robot):
    with pytest.raises(InvalidInputError, match=r"plant step must lie in"):
        PlantConfig(step=2 * MAX_STEP)
    with pytest.raises(InvalidInputError, match=r"does not resolve the base motion"):
        plant = Plant(robot, PlantConfig(step=1e-3))
        shake = motion.sine("x", 0.001, 100.0)
        q0, v0 = plant.initial_state(
            BodyState.at_rest(robot.params.tool_home_in_base), shake.state(0)
        )
        plant.simulate(shake, np.zeros(6), 0.1, q0, v0)


def test_drift_beyond_the_limit_stops_with_a_typed_error(robot):
    plant = Plant(robot, PlantConfig(step=1e-3, max_drift=1e-15))
    base = motion.StaticPose()
    tool = BodyState(robot.params.tool_home_in_base, np.r_[0.05, 0, 0, 0, 0, 1.0], np.zeros(6))
    q0, v0 = plant.initial_state(tool, base.state(0))
    with pytest.raises(IntegrationError, match=r"reduce PlantConfig\.step"):
        plant.simulate(base, np.zeros(6), 0.01, q0, v0)


def test_forces_past_the_stroke(robot):
    plant = Plant(robot)
    base = motion.StaticPose()
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), base.state(0))
    push = np.full(6, 30.0)  # all sliders forward: the tool accelerates until a stroke end
    with pytest.raises(StrokeLimitError):
        plant.simulate(base, push, 1.0, q0, v0)
    res = plant.simulate(base, push, 1.0, q0, v0, on_error="stop")
    assert not res.ok and res.status == "StrokeLimitError"
    assert res.time[-1] < 1.0
    assert np.all(np.isfinite(res.q))
    stroke = robot.params.stroke
    assert np.all(res.actuator_q <= stroke[:, 1] + 1e-12)


class _NaNAfter:
    max_frequency = 1.0

    def __init__(self, t_bad):
        self.t_bad = t_bad

    def state(self, t):
        twist = np.zeros(6)
        if t > self.t_bad:
            twist[0] = np.nan
        return BodyState(np.eye(4), twist, np.zeros(6))


def test_nan_base_trajectory_is_reported(robot):
    plant = Plant(robot)
    base = _NaNAfter(0.002)
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), base.state(0))
    with pytest.raises(TrajectoryError, match=r"t = 0\.00\d+ s.*twist.*non-finite"):
        plant.simulate(base, _holding_forces(robot), 0.01, q0, v0)
    res = plant.simulate(base, _holding_forces(robot), 0.01, q0, v0, on_error="stop")
    assert res.status == "TrajectoryError" and np.all(np.isfinite(res.q))


def test_perturbed_parameters_change_the_plant(robot):
    heavy = dataclasses.replace(robot.params, tool_mass=robot.params.tool_mass * 1.1)
    plant = Plant(robot, PlantConfig(chain_options={"params": heavy}))
    assert plant.robot.params.tool_mass == pytest.approx(robot.params.tool_mass * 1.1)
    assert robot.params.tool_mass != plant.robot.params.tool_mass


def test_plant_argument_validation(robot):
    plant = Plant(robot)
    base = motion.StaticPose()
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), base.state(0))
    for kwargs, fragment in (
        ({"duration": np.nan}, "duration"),
        ({"duration": np.inf}, "duration"),
        ({"record_every": 0}, "record_every"),
        ({"v0": v0[:5]}, "v0"),
    ):
        args = {"duration": 0.01, "q0": q0, "v0": v0, **kwargs}
        with pytest.raises(InvalidInputError, match=fragment):
            plant.simulate(
                base, np.zeros(6), args.pop("duration"), args.pop("q0"), args.pop("v0"), **args
            )
    for bad in ({"projection_tol": -1.0}, {"max_drift": np.nan}, {"step": "fast"}):
        with pytest.raises(InvalidInputError):
            PlantConfig(**bad)


def test_slider_names_are_deprecated_aliases(robot):
    """PlantResult.slider_q/slider_v and SimulationResult.slider_q/slider_qd are the
    actuator-named series, each read with a DeprecationWarning naming the new name."""
    from itd_pin.simulation import _checks
    from itd_pin.simulation.loop import simulate

    plant = Plant(robot, PlantConfig(step=1e-3))
    base = motion.StaticPose()
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), base.state(0))
    res = plant.simulate(base, np.zeros(6), 0.003, q0, v0)
    run = simulate(robot, base, motion.StaticPose(robot.params.tool_home_in_base), duration=0.003)
    for result, old, new in (
        (res, "slider_q", "actuator_q"),
        (res, "slider_v", "actuator_v"),
        (run, "slider_q", "actuator_q"),
        (run, "slider_qd", "actuator_qd"),
    ):
        with pytest.warns(DeprecationWarning, match=f"{old} is deprecated; use {new}"):
            assert getattr(result, old) is getattr(result, new)
    # a chain's singular configuration is not called a strut's: the error's own words
    exc = _checks.outside_workspace(SingularityError("rank lost"), np.zeros(3), False)
    assert "(rank lost)" in str(exc) and "strut" not in str(exc)
