"""The actuators' limits in closed loop, the servo's stability bound, and causes named right."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.signal import cont2discrete

from itd_pin import InvalidInputError, motion
from itd_pin.control.controller import MAX_OMEGA_T, ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.exceptions import ActuatorLimitWarning
from itd_pin.simulation.loop import SimulationResult, simulate
from itd_pin.simulation.plant import PlantConfig

PLANT = PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3)
LIMIT_KEYS = {
    "max_force_N",
    "force_limit_N",
    "max_speed_m_s",
    "speed_limit_m_s",
    "stroke_margin_m",
    "violated",
    "max_force",
    "force_limit",
    "max_speed",
    "speed_limit",
    "position_margin",
}


def _run(robot, amplitude, frequency, duration=0.5, **kw):
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    base = motion.sine("x", amplitude, frequency)
    return simulate(robot, base, tool, None, None, PLANT, duration, **kw)


def test_a_gentle_run_stays_inside_every_limit_and_says_so(robot, recwarn):
    res = _run(robot, 1e-3, 12.0, duration=0.3)
    lim = res.limits()
    assert set(lim) == LIMIT_KEYS and lim["violated"] == []
    # the same numbers as the recorded series, independently
    assert lim["max_force_N"] == np.abs(res.force).max() < lim["force_limit_N"] == 40.0
    assert lim["max_speed_m_s"] == np.abs(res.actuator_qd).max() < 1.0
    p = robot.params
    margin = min((res.actuator_q - p.stroke_min).min(), (p.stroke_max - res.actuator_q).min())
    assert lim["stroke_margin_m"] == pytest.approx(margin) and lim["stroke_margin_m"] > 0
    assert res.metrics()["limits"] == lim
    assert not [w for w in recwarn if issubclass(w.category, ActuatorLimitWarning)]


def test_a_run_past_the_limits_warns_and_saturation_shows_in_the_error(robot, tmp_path):
    """The issue's case: 10 mm at 40 Hz needs ~99 N and ~1.2 m/s (limits 40 N, 1 m/s)."""
    with pytest.warns(ActuatorLimitWarning, match=r"peak force .* > limit 40 N"):
        free = _run(robot, 1e-2, 40.0, duration=0.3)
    lim = free.limits()
    assert lim["violated"] == ["force", "speed"]
    assert lim["max_force_N"] > 2 * lim["force_limit_N"]
    with pytest.warns(ActuatorLimitWarning, match="saturated"):
        sat = _run(robot, 1e-2, 40.0, duration=0.3, saturate=True)
    assert np.abs(sat.force).max() == pytest.approx(40.0)  # clipped at the limit...
    assert sat.saturated_fraction() > 0.1
    assert "force" not in sat.limits()["violated"]
    assert sat.rms_m() > 2 * free.rms_m()  # ...and the tool pays for it
    # the limits survive a round trip through the saved file
    sat.save_npz(tmp_path / "run.npz")
    assert SimulationResult.load_npz(tmp_path / "run.npz").limits() == sat.limits()


def test_the_servo_stability_bound_is_that_of_the_sampled_double_integrator():
    """Independently of the closed form in MAX_OMEGA_T's doc: discretise the actuator
    (double integrator) with a zero-order hold (scipy) and close the PD loop."""
    ad, bd, *_ = cont2discrete(
        (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.eye(2), 0), 1.0
    )

    def spectral_radius(x):  # T = 1, Ω = x
        return np.abs(np.linalg.eigvals(ad - bd @ np.array([[x * x, 2 * x]]))).max()

    assert spectral_radius(MAX_OMEGA_T * 0.999) < 1 < spectral_radius(MAX_OMEGA_T * 1.001)
    with pytest.raises(InvalidInputError, match=r"Ω·T = 1000 .* use omega < 1000 rad/s"):
        ControllerConfig(omega=1e6)
    ControllerConfig(omega=0.999 / 1e-3)


def test_a_divergence_near_the_bound_is_blamed_on_the_gain_not_the_step(robot):
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    cfg = ControllerConfig(omega=990.0, feedforward="none")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ActuatorLimitWarning)
        with pytest.raises(InvalidInputError, match="lower omega") as err:
            simulate(
                robot, motion.sine("x", 1e-3, 12.0), tool, cfg, None, PlantConfig(step=5e-4), 0.2
            )
    assert err.value.argument == "omega" and "PlantConfig.step" not in str(err.value)


def test_wrong_causes_are_named_right(robot):
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    with pytest.raises(InvalidInputError, match="Nyquist frequency 500 Hz") as err:
        simulate(robot, motion.sine("x", 1e-4, 1e6), tool, None, None, PLANT, 0.1)
    assert err.value.argument == "base"
    with pytest.raises(InvalidInputError, match="out of the robot's workspace at t = ") as err:
        simulate(robot, motion.sine("x", 0.05, 12.0), tool, None, None, PLANT, 0.2)
    assert err.value.argument == "base" and "move the tool back" not in str(err.value)


def test_a_delay_as_long_as_the_run_is_refused(robot):
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    sensors = Sensors(BaseSensor(delay=0.1))
    with pytest.raises(InvalidInputError, match="not shorter than the run") as err:
        simulate(robot, motion.sine("x", 1e-3, 12.0), tool, None, sensors, PLANT, 0.1)
    assert err.value.argument == "delay"


def test_a_revolute_actuator_past_its_limit_is_named_in_its_units():
    """The plant's stroke check names the actuated joint and speaks radians for a motor
    (the five-bar's ±π), not "slider 0 at q = ... m"."""
    from itd_pin.exceptions import StrokeLimitError
    from itd_pin.model.chain import ClosedChain
    from itd_pin.simulation.plant import Plant

    five = ClosedChain.example("five-bar")
    plant = Plant(five)
    q = five.q_reference.copy()
    q[five.actuated_q[1]] = 4.0
    with pytest.raises(StrokeLimitError) as err:
        plant.check_stroke(q, 0.25, "a hint")
    msg = str(err.value)
    assert "actuator motor_1 at q = 4 rad, its position limits are [-3.14159, 3.14159] rad" in msg
    assert "stroke" not in msg
    assert (err.value.actuator_index, err.value.actuator, err.value.unit) == (1, "motor_1", "rad")


def test_a_revolute_chain_reports_position_limits_not_a_stroke():
    """The Delta's motors driven at 5 N m reach their ±π/2 position limits: the plant's
    error and hint speak of position limits in rad (a stroke is a prismatic joint's)."""
    from itd_pin.exceptions import StrokeLimitError
    from itd_pin.model.chain import ClosedChain
    from itd_pin.simulation.plant import Plant, PlantConfig

    delta = ClosedChain.example("delta")
    fine = PlantConfig(step=1e-4)  # 5 N m whips the arms: at 1 ms the drift guard stops first
    with pytest.raises(StrokeLimitError) as err:
        Plant(delta, fine).simulate(
            None, np.full(3, 5.0), 0.5, delta.q_reference, np.zeros(delta.nv)
        )
    msg = str(err.value)
    assert "its position limits are [-1.5708, 1.5708] rad" in msg
    assert "the plant reached a position limit at t = " in msg and "stroke" not in msg
