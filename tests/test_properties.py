"""Property tests: for arbitrary input the public entry points return finite numbers or raise
an :class:`~itd_pin.ItdError`, never another exception and never a NaN.

The profile (tests/conftest.py) bounds the examples in ``make test``;
``HYPOTHESIS_PROFILE=thorough`` searches longer.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from itd_pin import BodyState, ItdError, motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor
from itd_pin.robots.itd2 import RobotParams
from itd_pin.simulation.plant import PlantConfig

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
SMALL = st.floats(-1e3, 1e3, allow_nan=False)
ANYTHING = st.one_of(
    ANY_FLOAT,
    st.integers(-(10**20), 10**20),
    st.booleans(),
    st.none(),
    st.text(max_size=5),
    st.lists(ANY_FLOAT, max_size=7),
)


def _finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


def _pose(rotvec, translation):
    import pinocchio as pin

    pose = np.eye(4)
    pose[:3, :3] = pin.exp3(np.asarray(rotvec, dtype=float))
    pose[:3, 3] = translation
    return pose


def _ok_or_itd(fn, *args, **kwargs):
    """Call; return the result, or None when it raised an ItdError (anything else escapes)."""
    try:
        return fn(*args, **kwargs)
    except ItdError:
        return None


VECTOR3 = st.lists(st.floats(-4, 4), min_size=3, max_size=3)
NEAR_HOME = st.lists(st.floats(-0.08, 0.08), min_size=3, max_size=3)


@pytest.mark.slow
@given(field=st.sampled_from([f.name for f in dataclasses.fields(RobotParams)]), value=ANYTHING)
def test_robot_params_any_field_any_value(field, value):
    params = _ok_or_itd(dataclasses.replace, RobotParams.itd2(), **{field: value})
    if params is not None:
        for f in dataclasses.fields(params):
            v = getattr(params, f.name)
            if isinstance(v, (float, np.ndarray)):
                assert _finite(v), f.name


@given(
    pose=st.lists(ANY_FLOAT, min_size=16, max_size=16),
    twist=st.lists(ANY_FLOAT, min_size=6, max_size=6),
    acc=st.lists(ANY_FLOAT, min_size=6, max_size=6),
)
def test_body_state_any_numbers(pose, twist, acc):
    state = _ok_or_itd(BodyState, np.reshape(pose, (4, 4)), twist, acc)
    if state is not None:
        assert _finite(state.pose, state.twist, state.acceleration)


@given(rotvec=VECTOR3, shift=NEAR_HOME, noise=st.floats(0, 1e-5))
def test_slider_positions_any_pose(robot, rotvec, shift, noise):
    pose = robot.params.tool_home_in_base @ _pose(np.asarray(rotvec) * 0.1, shift)
    pose[:3, :3] += noise  # up to a little beyond the rotation tolerance
    q = _ok_or_itd(robot.slider_positions, pose)
    if q is not None:
        assert q.shape == (6,) and _finite(q)
        p = robot.params
        assert np.all(q >= p.stroke_min) and np.all(q <= p.stroke_max)


@given(
    rotvec=VECTOR3,
    shift=NEAR_HOME,
    twist=st.lists(st.floats(-1e6, 1e6), min_size=6, max_size=6),
    acc=st.lists(st.floats(-1e9, 1e9), min_size=6, max_size=6),
    base_twist=st.lists(SMALL, min_size=6, max_size=6),
    model=st.sampled_from(["closed_form", "closed_form_no_velocity_terms", "pinocchio_lumped"]),
)
def test_actuator_forces_any_motion(robot, rotvec, shift, twist, acc, base_twist, model):
    pose = robot.params.tool_home_in_base @ _pose(np.asarray(rotvec) * 0.1, shift)
    tool = BodyState(pose, twist, acc)
    base = BodyState(np.eye(4), base_twist, np.zeros(6))
    res = _ok_or_itd(robot.actuator_forces, tool, base, model)
    if res is not None:
        assert _finite(res.total)


@given(
    omega=ANYTHING,
    ff=st.sampled_from(["none", "closed_form", "nonsense", ""]),
    sample_time=ANYTHING,
    lead=ANYTHING,
)
def test_controller_config_any_settings(omega, ff, sample_time, lead):
    cfg = _ok_or_itd(
        ControllerConfig, omega=omega, feedforward=ff, sample_time=sample_time, ff_lead=lead
    )
    if cfg is not None:
        assert _finite(cfg.omega, cfg.sample_time, cfg.ff_lead)
        assert cfg.omega * cfg.sample_time < 1


@given(step=ANYTHING, struts=st.sampled_from(["lumped", "distributed", "wobbly"]))
def test_plant_config_any_settings(step, struts):
    cfg = _ok_or_itd(PlantConfig, chain_options={"strut_model": struts}, step=step)
    if cfg is not None:
        assert _finite(cfg.step) and cfg.step > 0


@given(delay=ANYTHING, noise=ANYTHING)
def test_base_sensor_any_settings(delay, noise):
    sensor = _ok_or_itd(BaseSensor, delay=delay, accel_noise=noise)
    if sensor is not None:
        assert _finite(sensor.delay, sensor.accel_noise)


@given(
    axis=st.sampled_from(["x", "rz", "q"]),
    amplitude=ANY_FLOAT,
    frequency=ANY_FLOAT,
    radius=ANYTHING,
    speed=ANYTHING,
)
def test_motions_any_settings(axis, amplitude, frequency, radius, speed):
    sine = _ok_or_itd(motion.sine, axis, amplitude, frequency)
    if sine is not None:
        assert _finite(sine.state(0.01).pose, sine.state(0.01).acceleration)
    circle = _ok_or_itd(motion.CirclePath, np.eye(4), radius=radius, speed=speed)
    if circle is not None:
        s = circle.state(0.3)
        assert _finite(s.pose, s.twist, s.acceleration)


@given(data=st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode)))
def test_csv_reader_any_bytes(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("csv") / "hand.csv"
    header = b"t,x,y,z,qx,qy,qz,qw\n"
    for content in (data, header + data):
        path.write_bytes(content)
        rec = _ok_or_itd(motion.RecordedMotion.from_csv, path)
        if rec is not None:
            s = rec.state(rec.start_time)
            assert _finite(s.pose, s.twist, s.acceleration)


FLAGS = [
    "--amplitude",
    "--frequency",
    "--omega",
    "--delay",
    "--duration",
    "--seed",
    "--samples",
    "--iterations",
    "--json",
    "--plot",
    "--axis",
    "--ff",
    "--stimulus",
    "--version",
    "-h",
]
TOKENS = st.one_of(
    st.sampled_from(FLAGS),
    st.sampled_from(["simulate", "summary", "calibrate", "urdf", "reproduce", "-", "--"]),
    ANY_FLOAT.map(repr),
    st.integers().map(str),
    st.text(max_size=6),
)


@given(argv=st.lists(TOKENS, max_size=6))
def test_cli_parser_any_argv(argv):
    """Parsing either gives a namespace or exits with one line on stderr (never a traceback)."""
    from itd_pin.cli import parse_args

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            args = parse_args(argv)
        except SystemExit as exc:
            assert exc.code in (0, 2)
            if exc.code == 2:
                lines = err.getvalue().splitlines()
                assert len(lines) == 1 and lines[0].startswith("itd-pin: error: "), lines
            return
    assert callable(args.func)
    for name, value in vars(args).items():
        if isinstance(value, float):
            assert np.isfinite(value), name


# ---------------------------------------------------------------- inputs that must succeed
# Each entry point above may refuse an input with an ItdError; these name the inputs it must
# accept (so an entry point that refuses everything fails) and check what it then returns.

NEAR_HOME_SMALL = st.lists(st.floats(-0.005, 0.005), min_size=3, max_size=3)  # [m]
ROT_SMALL = st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3)  # [rad]
FINITE6 = st.lists(st.floats(-1e3, 1e3), min_size=6, max_size=6)


@given(mass=st.floats(0.01, 5.0), tool=st.floats(0.01, 2.0))
def test_robot_params_physical_masses_succeed(mass, tool):
    params = dataclasses.replace(RobotParams.itd2().with_slider_mass(mass), tool_mass=tool)
    assert np.all(params.slider_masses == mass) and params.tool_mass == tool


@given(rotvec=VECTOR3, translation=st.lists(SMALL, min_size=3, max_size=3), twist=FINITE6)
def test_body_state_rigid_pose_succeeds(rotvec, translation, twist):
    pose = _pose(rotvec, translation)
    state = BodyState(pose, twist, twist)
    np.testing.assert_array_equal(state.pose, pose)
    np.testing.assert_array_equal(state.twist, twist)


@given(rotvec=ROT_SMALL, shift=NEAR_HOME_SMALL)
def test_slider_positions_inside_the_workspace_succeed(robot, rotvec, shift):
    """5 mm and 3° about home is well inside the workspace: the IK (eqs. 1-5) must answer,
    within the strokes."""
    pose = robot.params.tool_home_in_base @ _pose(rotvec, shift)
    q = robot.slider_positions(pose)
    assert q.shape == (6,) and _finite(q)
    p = robot.params
    assert np.all(q >= p.stroke_min) and np.all(q <= p.stroke_max)


@given(
    rotvec=ROT_SMALL,
    shift=NEAR_HOME_SMALL,
    twist=st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6),
    acc=st.lists(st.floats(-50, 50), min_size=6, max_size=6),
    model=st.sampled_from(["closed_form", "pinocchio_lumped"]),
)
def test_actuator_forces_near_home_succeed(robot, rotvec, shift, twist, acc, model):
    pose = robot.params.tool_home_in_base @ _pose(rotvec, shift)
    tool = BodyState(pose, twist, acc)
    res = robot.actuator_forces(tool, BodyState.at_rest(np.eye(4)), model, check_limits=False)
    assert res.total.shape == (6,) and _finite(res.total)


@given(
    sample_time=st.floats(1e-4, 1e-2),
    omega_t=st.floats(1e-3, 0.95),
    lead=st.floats(0.0, 0.01),
    ff=st.sampled_from(["none", "closed_form"]),
)
def test_controller_config_stable_settings_succeed(sample_time, omega_t, lead, ff):
    cfg = ControllerConfig(
        omega=omega_t / sample_time, feedforward=ff, sample_time=sample_time, ff_lead=lead
    )
    assert (cfg.sample_time, cfg.ff_lead, cfg.feedforward) == (sample_time, lead, ff)
    assert cfg.omega * cfg.sample_time < 1


@given(step=st.floats(1e-5, 1e-3), struts=st.sampled_from(["lumped", "distributed"]))
def test_plant_config_positive_step_succeeds(step, struts):
    assert PlantConfig(chain_options={"strut_model": struts}, step=step).step == step


@given(delay=st.floats(0.0, 0.1), noise=st.floats(0.0, 10.0))
def test_base_sensor_physical_settings_succeed(delay, noise):
    sensor = BaseSensor(delay=delay, accel_noise=noise)
    assert (sensor.delay, sensor.accel_noise) == (delay, noise)


@given(
    axis=st.sampled_from(["x", "y", "z", "rx", "ry", "rz"]),
    amplitude=st.floats(-0.1, 0.1),
    frequency=st.floats(0.01, 100.0),
    radius=st.floats(1e-3, 0.1),
    speed=st.floats(1e-3, 1.0),
)
def test_motions_physical_settings_succeed(axis, amplitude, frequency, radius, speed):
    s = motion.sine(axis, amplitude, frequency).state(0.01)
    assert _finite(s.pose, s.twist, s.acceleration)
    c = motion.CirclePath(np.eye(4), radius=radius, speed=speed).state(0.3)
    assert _finite(c.pose, c.twist, c.acceleration)
