"""The closed loop's argument and cause checks, :mod:`itd_pin.simulation._checks`: each
wrong argument refused by its own name, the timing against the plant step and the run,
the base motion against the controller, and the cause of a failure named in the user's
terms (a divergence near the servo's bound is the gain; references out of the workspace
are the motions')."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.control.controller import MAX_OMEGA_T, ControllerConfig
from itd_pin.exceptions import SingularityError, StrokeLimitError
from itd_pin.simulation import _checks
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import IntegrationError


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


def test_the_timing_is_checked_against_the_plant_step_and_the_run():
    """Sample and delay whole multiples of the plant step, at least one sample, the settle
    inside the run: each refused by its own name; a valid set passes."""
    _checks.check_timing(1e-3, 2.5e-4, 5e-4, 0.1, 0.05)
    for args, name in (
        ((1e-3, 3e-4, 0.0, 0.1, None), "sample_time"),
        ((1e-3, 2.5e-4, 3e-4, 0.1, None), "delay"),
        ((1e-3, 2.5e-4, 0.0, 5e-4, None), "duration"),
        ((1e-3, 2.5e-4, 0.0, np.nan, None), "duration"),
        ((1e-3, 2.5e-4, 0.0, 0.1, 0.1), "settle"),
        ((1e-3, 2.5e-4, 0.0, 0.1, -1.0), "settle"),
    ):
        with pytest.raises(InvalidInputError) as err:
            _checks.check_timing(*args)
        assert err.value.argument == name, args


def test_the_base_motion_is_checked_against_the_controller():
    """A base at the controller's Nyquist frequency, a delay as long as the run and a
    recording shorter than the run are refused; a fixed root takes no base."""
    ts = 1e-3
    _checks.check_base_timing(motion.sine("x", 1e-3, 499.0), 1.0, ts, 1e-3)
    with pytest.raises(InvalidInputError, match="Nyquist frequency 500 Hz") as err:
        _checks.check_base_timing(motion.sine("x", 1e-3, 500.0), 1.0, ts, 0.0)
    assert err.value.argument == "base"
    with pytest.raises(InvalidInputError) as err:
        _checks.check_base_timing(motion.sine("x", 1e-3, 5.0), 0.01, ts, 0.01)
    assert err.value.argument == "delay"
    recording = type("Recording", (), {"times": np.linspace(0.0, 0.5, 6), "state": None})()
    with pytest.raises(InvalidInputError, match=r"ends at 0\.5 s") as err:
        _checks.check_base_timing(recording, 1.0, ts, 0.0)
    assert err.value.argument == "duration"
    with pytest.raises(InvalidInputError, match="fixed in the world"):
        _checks.check_base(motion.StaticPose(), hand_held=False)
    with pytest.raises(InvalidInputError, match="state"):
        _checks.check_base(None, hand_held=True)


def test_a_divergence_is_blamed_on_the_gain_only_near_the_servos_bound():
    """Below half the bound the plant's own error stands; from there on the message names
    omega, the time and Omega T."""
    exc = IntegrationError("non-finite state", 0.25)
    low = ControllerConfig(omega=0.4 * MAX_OMEGA_T / 1e-3)
    assert _checks.diverged(exc, low) is exc
    high = ControllerConfig(omega=0.9 * MAX_OMEGA_T / 1e-3)
    blamed = _checks.diverged(exc, high)
    assert blamed.argument == "omega" and "t = 0.25 s" in str(blamed)
    assert f"Ω·T = {0.9 * MAX_OMEGA_T:.3g}" in str(blamed)


def test_references_outside_the_workspace_are_the_motions_fault():
    """A stroke end of the references is reported about the base motion (hand-held) or the
    tool path (fixed root), with the time and the stroke in mm; another cause in its own
    words."""
    stroke = StrokeLimitError(2, -0.05, (-0.04, 0.06), sample=3, actuator="slider_3", unit="m")
    times = 1e-3 * np.arange(10)
    hand = _checks.outside_workspace(stroke, times, hand_held=True)
    assert hand.argument == "base" and "at t = 0.003 s" in str(hand)
    assert "q = -50 mm, its stroke is [-40, 60] mm" in str(hand)
    fixed = _checks.outside_workspace(SingularityError("rank lost"), times, hand_held=False)
    assert fixed.argument == "tool" and "(rank lost)" in str(fixed)
