"""The analytic timing estimates (itd_pin.experiments.timing) against the simulated loop.

Each estimate is checked where its assumptions hold: 1 mm amplitude (linear),
the controller's own model as the plant, no noise; and each check is arranged
so that the term under test dominates the error (else the test could not fail).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from itd_pin import InvalidInputError, Robot, motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.experiments import timing
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig

PLANT = PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3)
T = 1e-3
TOL = 0.15  # the issue's ~15 %


def sim(robot, frequency, config, delay=0.0, duration=None, amplitude=1e-3):
    base = motion.sine("x", amplitude, frequency)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    duration = duration or (0.5 if frequency > 5 else 1.0)
    sensors = Sensors(BaseSensor(delay=delay))
    return simulate(robot, base, tool, config, sensors, PLANT, duration, progress=False)


def close(estimate, simulated, tol=TOL):
    return abs(estimate / simulated - 1.0) <= tol


@pytest.fixture(scope="module")
def terms(robot):
    return timing.slider_share(robot), timing.gravity_stiffness(robot)


def test_slider_share_is_a_mass_fraction(robot, terms):
    share, _ = terms
    assert 0.0 < share < 1.0
    # all the moving mass in the sliders (no tool, massless struts): the share tends to 1
    p = robot.params
    light = dataclasses.replace(
        p, tool_mass=1e-6, tool_inertia=np.eye(3) * 1e-12, strut_masses=p.strut_masses * 1e-6
    )
    assert timing.slider_share(Robot(light)) > 0.99


def test_pd_transfer(robot, terms):
    """PD only, undelayed reference, exact gravity: μ |S(jω)| at 12 Hz (the paper's Fig. 4)."""
    got = sim(robot, 12.0, ControllerConfig(feedforward="none")).transfer_factor()
    est = timing.pd_transfer(12.0, 60.0, terms[0], hold=T / 2)
    assert close(est, got), (est, got)
    # without the loop's hold lag: the textbook ω²/(ω²+Ω²), a few per cent off
    w = 2 * np.pi * 12.0
    assert timing.pd_transfer(12.0, 60.0, 1.0) == pytest.approx(w * w / (w * w + 3600.0))


def test_reference_delay_floor(robot, terms):
    """A reference 3 ms late: error A ω τ_r whatever the (here hold-compensated) feed-forward."""
    cfg = ControllerConfig(reference_delay=3e-3, hold="compensated", gravity_path="reference")
    got = sim(robot, 2.0, cfg).error_amplitude("x", 2.0)
    est = timing.reference_delay_floor(1e-3, 2.0, 3e-3)
    assert close(est, got), (est, got)
    pd = sim(robot, 2.0, ControllerConfig(feedforward="none")).error_amplitude("x", 2.0)
    assert got > 2 * pd  # the floor dominates: worse than PD with an undelayed reference


def test_feedforward_lag(robot, terms):
    """Feed-forward two samples late (+ half a sample of hold): FF ≈ PD · ω τ_f at 12 Hz."""
    pd = sim(robot, 12.0, ControllerConfig(feedforward="none")).transfer_factor()
    got = sim(robot, 12.0, ControllerConfig(feedforward_delay=2e-3)).transfer_factor()
    est = timing.feedforward_lag(pd, 12.0, 2e-3 + T / 2)
    assert close(est, got), (est, got)


def test_gravity_residual(robot, terms):
    """Gravity 5 ms late: the difference of the runs with gravity on the feed-forward's late
    path and on the reference path is the gravity residual A |γ| ω τ_g / (ω² + Ω²)."""
    kw = {"feedforward_delay": 5e-3, "hold": "compensated"}
    late = sim(robot, 2.0, ControllerConfig(gravity_path="feedforward", **kw))
    now = sim(robot, 2.0, ControllerConfig(gravity_path="reference", **kw))
    mask = late.steady()
    t = late.time[mask]
    w = 2 * np.pi * 2.0
    diff = late.tool_error[mask, 0] - now.tool_error[mask, 0]
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, diff, rcond=None)[0]
    got = float(np.hypot(coef[0], coef[1]))
    est = timing.gravity_residual(1e-3, 2.0, 60.0, terms[1], 5e-3)
    assert close(est, got), (est, got)
    assert got > 0.5 * late.error_amplitude("x", 2.0)  # a main part of the late run's error


def test_combined_model_with_a_sensor_delay(robot, terms):
    """Today's device timing (1 ms on every path) at 12 Hz, PD and PD+FF: the full model."""
    for ff in ("none", "closed_form"):
        cfg = ControllerConfig(feedforward=ff)
        got = sim(robot, 12.0, cfg, delay=1e-3).transfer_factor()
        est = abs(timing.transfer_estimate(12.0, 60.0, *terms, timing.path_lags(cfg, 1e-3)))
        assert close(est, got), (ff, est, got)


def test_lags_of_a_configuration():
    cfg = ControllerConfig(feedforward_delay=2e-3, hold="compensated", gravity_path="reference")
    lags = timing.path_lags(cfg, 1e-3)
    assert (lags.reference, lags.feedforward, lags.gravity) == pytest.approx((1e-3, 3e-3, 1e-3))
    lags = timing.path_lags(ControllerConfig(feedforward="none"), 0.0)
    assert lags.feedforward is None and lags.gravity == pytest.approx(T / 2)


@pytest.mark.parametrize(
    ("call", "arg"),
    [
        (lambda: timing.sensitivity(-1.0, 60.0), "frequency"),
        (lambda: timing.pd_transfer(12.0, 0.0, 0.5), "omega"),
        (lambda: timing.reference_delay_floor(1e-3, 1.0, -1e-3), "delay"),
        (lambda: timing.feedforward_lag(0.3, 12.0, float("nan")), "lag"),
    ],
)
def test_bad_arguments_are_refused(call, arg):
    with pytest.raises(InvalidInputError) as info:
        call()
    assert info.value.argument == arg
