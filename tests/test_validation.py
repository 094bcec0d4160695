"""Bad input: refused with a typed error naming the argument; near-rotations repaired."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError, InvalidParameterError, motion
from itd_pin._validation import ROTATION_TOLERANCE, check_homogeneous
from itd_pin.control.controller import ControllerConfig
from itd_pin.exceptions import StrokeLimitError
from itd_pin.robots.itd2 import RobotParams
from itd_pin.simulation.loop import simulate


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


def test_slider_positions_applies_the_stroke_rule_of_actuator_forces(robot):
    pose = robot.params.tool_home_in_base.copy()
    pose[2, 3] += 0.07  # every slider past its upper stroke end (+60 mm)
    with pytest.raises(StrokeLimitError) as from_positions:
        robot.slider_positions(pose)
    with pytest.raises(StrokeLimitError) as from_forces:
        robot.actuator_forces(BodyState.at_rest(pose), BodyState.at_rest(np.eye(4)))
    assert from_positions.value.slider == from_forces.value.slider
    assert from_positions.value.position == pytest.approx(from_forces.value.position)
    q = robot.slider_positions(pose, check_limits=False)
    assert np.all(q > robot.params.stroke_max)


@pytest.mark.parametrize(
    ("change", "argument"),
    [
        ({"controller": {"omega": 60}}, "controller"),
        ({"base": None}, "base"),
        ({"tool": np.eye(4)}, "tool"),
        ({"duration": "1"}, "duration"),
        ({"duration": True}, "duration"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"sensors": "ideal"}, "sensors"),
        ({"plant": 1e-3}, "plant"),
    ],
)
def test_simulate_refuses_wrong_types_by_name(robot, change, argument):
    kw = {
        "robot": robot,
        "base": motion.sine("x", 1e-3, 12.0),
        "tool": motion.StaticPose(robot.params.tool_home_in_base),
        "controller": ControllerConfig(),
        "duration": 0.01,
        **change,
    }
    with pytest.raises(InvalidInputError) as err:
        simulate(**kw)
    assert err.value.argument == argument


@pytest.mark.parametrize("value", ["1", True, b"1", None])
def test_robot_params_refuse_non_numbers(value):
    with pytest.raises(InvalidParameterError, match="tool_mass"):
        _with(tool_mass=value)


def _with(**change):
    import dataclasses

    return dataclasses.replace(RobotParams.itd2(), **change)


def test_robot_params_refuse_string_arrays():
    with pytest.raises(InvalidParameterError, match="slider_masses"):
        _with(slider_masses=["0.25"] * 6)


def test_circle_path_needs_a_speed():
    with pytest.raises(InvalidInputError, match="speed"):
        motion.CirclePath(np.eye(4), speed=0.0)


@pytest.mark.parametrize("iterations", [0, -1, 2.5, True])
def test_calibration_needs_at_least_one_bisection_step(iterations):
    from itd_pin.experiments.calibration import calibrate_slider_mass

    with pytest.raises(InvalidInputError, match="iterations"):
        calibrate_slider_mass(iterations=iterations)


def test_csv_reader_refuses_binary_and_short_recordings(robot, tmp_path):
    binary = tmp_path / "hand.csv"
    binary.write_bytes(b"t,x,y,z,qx,qy,qz,qw\n\xff\xfe\x00\x01")
    with pytest.raises(InvalidInputError, match="not a text CSV"):
        motion.RecordedMotion.from_csv(binary)
    with pytest.raises(InvalidInputError, match="is a folder"):
        motion.RecordedMotion.from_csv(tmp_path)
    rows = [[t, 0, 0, 0, 0, 0, 0, 1] for t in np.arange(0, 0.1, 1e-3)]
    short = tmp_path / "short.csv"
    np.savetxt(short, rows, delimiter=",", header="t,x,y,z,qx,qy,qz,qw", comments="")
    rec = motion.RecordedMotion.from_csv(short)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    with pytest.raises(InvalidInputError, match=r"ends at 0\.099 s") as err:
        simulate(robot, rec, tool, None, None, None, 0.5)
    assert err.value.argument == "duration"
