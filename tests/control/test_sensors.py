"""Sensor models: delay, white noise, bias, scale error, misalignment, quantisation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.control.sensors import ActuatorSensor, BaseSensing, BaseSensor

MOTION = motion.MultiSine(
    np.r_[1e-3, 2e-3, 1e-3, 0.02, 0.01, 0.03], np.r_[2.0, 3.0, 1.0, 2.5, 1.5, 4.0]
)


def test_delay_is_a_time_shift():
    times = np.arange(0.0, 0.1, 1e-3)
    meas = BaseSensor(delay=3e-3).measure(MOTION, times, np.random.default_rng(0))
    for k in (0, 10, 50):  # the batched evaluation rounds differently: 1e-15, not bitwise
        truth = MOTION.state(times[k] - 3e-3)
        np.testing.assert_allclose(meas.pose[k], truth.pose, rtol=0, atol=1e-15)
        np.testing.assert_allclose(meas.twist[k], truth.twist, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(meas.acceleration[k], truth.acceleration, rtol=1e-14, atol=1e-14)


def test_noise_statistics_and_seed():
    times = np.arange(0.0, 5.0, 1e-3)
    sensor = BaseSensor(delay=0.0, accel_noise=0.17e-3, gyro_noise=0.17)
    a = sensor.measure(MOTION, times, np.random.default_rng(1))
    b = sensor.measure(MOTION, times, np.random.default_rng(1))
    truth = BaseSensor(delay=0.0).measure(MOTION, times, np.random.default_rng(1))
    assert np.array_equal(a.acceleration, b.acceleration)
    acc_err = a.acceleration[:, :3] - truth.acceleration[:, :3]
    gyro_err = a.twist[:, 3:] - truth.twist[:, 3:]
    np.testing.assert_allclose(acc_err.std(axis=0), 0.17e-3, rtol=0.05)
    np.testing.assert_allclose(gyro_err.std(axis=0), 0.17, rtol=0.05)
    np.testing.assert_array_equal(a.pose, truth.pose)  # pose passes through


def test_bias_scale_and_misalignment():
    times = np.array([0.3])
    truth = MOTION.state(0.3)
    rot = truth.pose[:3, :3]
    bias = np.array([0.01, -0.02, 0.03])
    s = BaseSensor(delay=0.0, gyro_bias=bias).measure(MOTION, times, np.random.default_rng(0))
    np.testing.assert_allclose(rot.T @ (s.twist[0, 3:] - truth.twist[3:]), bias, atol=1e-15)
    s = BaseSensor(delay=0.0, accel_scale=np.full(3, 0.02)).measure(
        MOTION, times, np.random.default_rng(0)
    )
    np.testing.assert_allclose(s.acceleration[0, :3], 1.02 * truth.acceleration[:3], rtol=1e-12)
    mis = np.array([0.0, 0.0, 0.05])
    s = BaseSensor(delay=0.0, misalignment=mis).measure(MOTION, times, np.random.default_rng(0))
    expected = rot @ pin.exp3(mis).T @ rot.T @ truth.twist[3:]
    np.testing.assert_allclose(s.twist[0, 3:], expected, atol=1e-15)


def test_actuator_sensor_quantisation_and_validation():
    q, qd = np.linspace(-0.01, 0.01, 6), np.linspace(-0.1, 0.1, 6)
    mq, mqd = ActuatorSensor(position_resolution=1e-3).measure(q, qd, np.random.default_rng(0))
    np.testing.assert_allclose(mq, np.round(q / 1e-3) * 1e-3)
    np.testing.assert_array_equal(mqd, qd)
    with pytest.raises(InvalidInputError, match="accel_noise"):
        BaseSensor(accel_noise=-1.0)
    with pytest.raises(InvalidInputError, match="position_noise"):
        ActuatorSensor(position_noise=np.nan)


def test_the_slider_names_are_deprecated_aliases_of_the_actuator_names():
    import itd_pin
    from itd_pin.control import sensors

    encoders = ActuatorSensor(position_noise=1e-6)
    with pytest.warns(DeprecationWarning, match="use ActuatorSensor"):
        assert sensors.SliderSensor is ActuatorSensor
    with pytest.warns(DeprecationWarning, match="use ActuatorSensor"):
        from itd_pin.control.sensors import SliderSensor  # noqa: F401
    with pytest.warns(DeprecationWarning, match=r"use Sensors\(actuators=\.\.\.\)"):
        old = sensors.Sensors(sliders=encoders)
    assert old.actuators is encoders
    with pytest.warns(DeprecationWarning, match="use Sensors.actuators"):
        assert old.sliders is encoders
    assert sensors.Sensors(None, encoders).actuators is encoders
    assert isinstance(sensors.Sensors().actuators, ActuatorSensor)
    with pytest.warns(DeprecationWarning), pytest.raises(InvalidInputError, match="sliders"):
        sensors.Sensors(actuators=encoders, sliders=encoders)
    with pytest.raises(InvalidInputError, match="ActuatorSensor"):
        sensors.Sensors(actuators=object())
    assert "ActuatorSensor" in itd_pin.__all__ and itd_pin.ActuatorSensor is ActuatorSensor


class _TrueStatesLater(BaseSensing):
    """A base sensing written outside the package: the true states, ``delay`` late."""

    def __init__(self, delay: float) -> None:
        self.delay = delay

    def measure(self, motion_, times, rng):
        return motion.sample(motion_, np.maximum(np.asarray(times) - self.delay, 0.0))

    def settings(self) -> dict:
        return {"kind": "true-states-later", "delay": self.delay}

    def noise(self) -> dict:
        return {"accel_noise_m_s2": 0.0, "gyro_noise_rad_s": 0.0}


@pytest.mark.filterwarnings("ignore::itd_pin.exceptions.ActuatorLimitWarning")
def test_a_new_base_sensing_plugs_into_the_loop(robot):
    """A ``BaseSensing`` subclass (no edit of the package): the loop takes its delay
    (checked against the plant step), its noise and settings into the run's settings,
    and with no delay it runs the ``ideal`` sensing's run bit for bit."""
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import Sensors
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    base = motion.sine("x", 1e-3, 12.0)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    args = (ControllerConfig(),)
    kw = {"plant": PlantConfig(step=1e-3), "duration": 0.05}
    ours = simulate(robot, base, tool, *args, Sensors(_TrueStatesLater(0.0)), **kw)
    ideal = simulate(robot, base, tool, *args, Sensors(BaseSensor(delay=0.0)), **kw)
    assert np.array_equal(ours.tool_error, ideal.tool_error)
    late = simulate(robot, base, tool, *args, Sensors(_TrueStatesLater(2e-3)), **kw)
    assert late.settings["delay_s"] == 2e-3 and late.settings["accel_noise_m_s2"] == 0.0
    assert late.settings["base_sensing"]["kind"] == "true-states-later"
    assert not np.array_equal(late.tool_error, ideal.tool_error)
    with pytest.raises(InvalidInputError, match="delay"):
        simulate(robot, base, tool, *args, Sensors(_TrueStatesLater(1.5e-3)), **kw)
    with pytest.raises(InvalidInputError, match="base sensing"):
        Sensors(object())


def test_a_base_sensing_registered_by_name_reaches_the_api_and_the_cli(tmp_path, capsys):
    """``register_base_sensing`` alone (no edit of the package): ``base_sensing(name)``
    builds the member, ``itd-pin simulate --base-sensing NAME`` offers and runs it (the run's
    settings are the member's), and the name goes with ``unregister_base_sensing``."""
    import json

    from itd_pin.cli import main
    from itd_pin.estimation.sensing import (
        BASE_SENSING,
        base_sensing,
        base_sensing_names,
        register_base_sensing,
        unregister_base_sensing,
    )

    assert base_sensing_names() == BASE_SENSING == ("ideal", "measured", "tracker", "estimator")
    register_base_sensing(
        "true-later", lambda measured, imu, tracker, config: _TrueStatesLater(2e-3)
    )
    try:
        assert base_sensing_names()[-1] == "true-later"
        assert base_sensing("true-later").delay == 2e-3
        with pytest.raises(InvalidInputError, match="registered already"):
            register_base_sensing("true-later", lambda *parts: _TrueStatesLater(0.0))
        out = tmp_path / "run.json"
        argv = [
            "simulate",
            "--duration",
            "0.05",
            "--base-sensing",
            "true-later",
            "--json",
            str(out),
        ]
        assert main(argv) == 0
        settings = json.loads(out.read_text())["settings"]
        assert settings["base_sensing"] == {"kind": "true-states-later", "delay": 2e-3}
        assert settings["delay_s"] == 2e-3
    finally:
        unregister_base_sensing("true-later")
    assert "true-later" not in base_sensing_names()
    assert main(["simulate", "--base-sensing", "true-later"]) == 2
    assert "true-later" in capsys.readouterr().err
    register_base_sensing("junk", lambda *parts: object())
    try:
        with pytest.raises(InvalidInputError, match="'junk' built a object, not a base sensing"):
            base_sensing("junk")
    finally:
        unregister_base_sensing("junk")
    with pytest.raises(InvalidInputError, match="not registered"):
        unregister_base_sensing("junk")


def test_the_estimator_registers_itself_from_above_the_sensors():
    """The control layer's registry names nothing of the estimator (which reads the
    sensors: tests/test_layering.py, no folder circle): imported alone it offers its three
    members and loads nothing of ``itd_pin.estimation``; the estimation's entry point adds
    ``estimator`` last, without loading Pinocchio (the CLI's ``--help`` reads it)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from itd_pin.control.sensing import registry\n"
        "print(registry.base_sensing_names(), any(m.startswith('itd_pin.estimation')"
        " for m in sys.modules))\n"
        "from itd_pin.estimation import sensing\n"
        "print(sensing.base_sensing_names(), 'pinocchio' in sys.modules)\n"
        "print(type(sensing.base_sensing('estimator')).__name__)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.splitlines() == [
        "('ideal', 'measured', 'tracker') False",
        "('ideal', 'measured', 'tracker', 'estimator') False",
        "EstimatedBase",
    ]
