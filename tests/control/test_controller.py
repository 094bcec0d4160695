"""The controller's timing paths: reference delay, feed-forward delay, gravity path, hold.

Identities between configurations that must describe the same controller
(a sensor delay equals the same delay on both paths; hold compensation equals
a half-sample lead; the gravity path only moves the gravity forces), checked
on the batched plan of a moving base, and the validation of every field.
"""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.control.controller import Controller, ControllerConfig, delayed
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig
from itd_pin.state import BodyState

T = 1e-3
TIMES = np.arange(60) * T
BASE = motion.sine("x", 20e-3, 1.0) + motion.sine("rx", 0.02, 3.0)


def _plan(robot, delay=0.0, times=TIMES, **cfg):
    tool_motion = motion.StaticPose(robot.params.tool_home_in_base)
    config = ControllerConfig(sample_time=T, **cfg)
    base = BaseSensor(delay=delay).measure(BASE, times, np.random.default_rng(0))
    tool = BodyState.stack([tool_motion.state(t) for t in times])
    lead = config.feedforward_lead
    tool_lead = BodyState.stack([tool_motion.state(t + lead) for t in times]) if lead else None
    return Controller(robot, config).plan(tool, base, tool_lead)


@pytest.mark.parametrize("ff", ["none", "closed_form", "pinocchio_lumped"])
def test_a_sensor_delay_equals_the_same_delay_on_both_paths(robot, ff):
    """Sensor delay 2 ms == sensor 0 + reference and feed-forward delays 2 ms (once filled)."""
    times = TIMES[:12] if ff.startswith("pinocchio") else TIMES  # Pinocchio's batch is slower
    a = _plan(robot, delay=2e-3, times=times, feedforward=ff)
    b = _plan(robot, times=times, feedforward=ff, reference_delay=2e-3, feedforward_delay=2e-3)
    for name in ("q_d", "qd_d", "feedforward"):
        np.testing.assert_allclose(getattr(b, name)[2:], getattr(a, name)[2:], rtol=0, atol=1e-12)
    # before the FIFO fills it holds the first measurement
    np.testing.assert_array_equal(b.q_d[:3], np.repeat(b.q_d[2:3], 3, axis=0))


def test_the_paths_are_separate(robot):
    """Reference from one delay, feed-forward from the other."""
    ref = _plan(robot, delay=1e-3)
    ff = _plan(robot, delay=3e-3)
    both = _plan(robot, delay=1e-3, feedforward_delay=2e-3)
    np.testing.assert_array_equal(both.q_d, ref.q_d)
    np.testing.assert_array_equal(both.mass_matrix, ref.mass_matrix)
    np.testing.assert_allclose(both.feedforward[2:], ff.feedforward[2:], rtol=0, atol=1e-12)
    assert np.abs(both.feedforward - ref.feedforward).max() > 1e-4  # [N] it did move


def test_hold_compensation_is_a_half_sample_lead(robot):
    a = _plan(robot, hold="compensated")
    b = _plan(robot, ff_lead=T / 2)
    np.testing.assert_array_equal(a.feedforward, b.feedforward)
    assert ControllerConfig(hold="compensated", ff_lead=1e-3).feedforward_lead == 1.5e-3


@pytest.mark.parametrize("ff", ["none", "closed_form"])
def test_gravity_from_the_reference_path(robot, ff):
    """Gravity at the reference path's pose; the rest of the feed-forward from its own path."""
    got = _plan(robot, feedforward=ff, feedforward_delay=3e-3, gravity_path="reference")
    gravity_now = _plan(robot, feedforward="none").feedforward  # gravity, undelayed
    dynamic_late = _plan(
        robot, feedforward=ff, feedforward_delay=3e-3, gravity_compensation=False
    ).feedforward
    np.testing.assert_allclose(got.feedforward, dynamic_late + gravity_now, rtol=0, atol=1e-12)
    if ff == "closed_form":
        np.testing.assert_array_equal(got.components["gravity"], gravity_now)
    # on one path, the switch changes nothing
    same = _plan(robot, feedforward=ff, gravity_path="reference").feedforward
    np.testing.assert_array_equal(same, _plan(robot, feedforward=ff).feedforward)


def test_delayed_is_a_fifo():
    poses = np.tile(np.eye(4), (5, 1, 1))
    poses[:, 0, 3] = np.arange(5)
    states = BodyState.at_rest(poses)
    np.testing.assert_array_equal(delayed(states, 2).pose[:, 0, 3], [0, 0, 0, 1, 2])
    assert delayed(states, 0) is states


def test_simulate_records_the_timing(robot):
    cfg = ControllerConfig(feedforward_delay=2e-3, hold="compensated", gravity_path="reference")
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    res = simulate(
        robot, BASE, tool, cfg, Sensors(BaseSensor(delay=0.0)),
        PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3), 0.02,
    )  # fmt: skip
    s = res.settings
    assert (s["reference_delay_s"], s["feedforward_delay_s"]) == (0.0, 2e-3)
    assert (s["gravity_path"], s["hold"]) == ("reference", "compensated")
    assert res.status == "ok" and np.all(np.isfinite(res.tool_error))


@pytest.mark.parametrize(
    ("kw", "arg"),
    [
        ({"reference_delay": -1e-3}, "reference_delay"),
        ({"feedforward_delay": 1.5e-3}, "feedforward_delay"),
        ({"feedforward_delay": float("nan")}, "feedforward_delay"),
        ({"reference_delay": "1ms"}, "reference_delay"),
        ({"gravity_path": "tool"}, "gravity_path"),
        ({"hold": "foh"}, "hold"),
    ],
)
def test_bad_timing_settings_are_refused(kw, arg):
    with pytest.raises(InvalidInputError) as info:
        ControllerConfig(**kw)
    assert info.value.argument == arg


def test_the_identified_model_is_the_members_own_option(robot):
    """``feedforward=Identified(robot, model)`` plans what the deprecated
    ``feedforward="identified", identified=model`` planned, bit for bit; the old form warns."""
    from itd_pin.identification.identify import IdentifiedModel
    from itd_pin.robots.itd2.feedforward import Identified

    model = IdentifiedModel.from_robot(robot)
    times = TIMES[:6]
    new = _plan(robot, times=times, feedforward=Identified(robot, model))
    with pytest.warns(DeprecationWarning, match=r"feedforward=.*Identified\(robot, model\)"):
        old = _plan(robot, times=times, feedforward="identified", identified=model)
    assert np.array_equal(new.feedforward, old.feedforward) and np.any(new.feedforward != 0)
    assert np.array_equal(new.mass_matrix, old.mass_matrix)
    with pytest.raises(InvalidInputError, match="invalid argument 'model'"):
        Identified(robot, object())
