"""itd_pin.design.sensing: the tool's error under an IMU + tracker estimator, predicted by the
linearised loop driven by the estimator's own error, against the time-domain simulation of
the same run; the loop's closed-form disturbance path; the sensing map's choice."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.analysis.linearise import equilibrium, linearise_plant
from itd_pin.analysis.sampled import injection
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.sensors import Sensors
from itd_pin.design._sensed_loop import _injection
from itd_pin.design.sensing import (
    Sensing,
    SensingMap,
    attenuation,
    band_rms,
    estimation_error,
    loop_response,
    tool_error,
)
from itd_pin.estimation import base_sensing
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import Plant

CONFIG = ControllerConfig(feedforward="closed_form")
HAND = motion.sine("x", 0.2e-3, 9.0)  # the case: 0.2 mm at 9 Hz along x, 141 µm RMS
DURATION = 1.0


@pytest.fixture(scope="module")
def response(robot):
    return loop_response(robot, round(DURATION / 1e-3) + 1, CONFIG)


def test_closed_form_injection_equals_the_augmented_discretisation(robot):
    """The base motion's state increment over a sample, (e^{jωT} − e^{AT})(jω − A)⁻¹ E(ω), is
    the exosystem's c2d block (analysis.sampled.injection) at every frequency, 0 included
    (1e-12 relative: two exact formulas of one integral in floating point)."""
    ctrl = Controller(robot, CONFIG)
    plant = Plant(robot, None)
    home = robot.params.tool_home_in_base
    lin = linearise_plant(plant, equilibrium(plant, ctrl, home, np.eye(4)))
    omega = 2 * np.pi * np.array([0.0, 0.5, 1.0, 9.0, 100.0, 499.0])
    ref = injection(lin, omega, 1e-3)
    ours = _injection(lin, omega, 1e-3, injection)
    for k in range(omega.size):
        assert np.abs(ours[k] - ref[k]).max() <= 1e-12 * np.abs(ref[k]).max(), omega[k]


@pytest.mark.slow
@pytest.mark.parametrize(
    "sensing", [Sensing(60.0, 20e-3, imu="consumer"), Sensing(100.0, 10e-3, imu="tactical")]
)
def test_predicted_tool_error_is_the_simulated_one(robot, response, sensing):
    """The linear loop driven by the estimator's error (the same seeded realisation) gives
    the simulate() run's tool error sample by sample: the residual is the plant's and the
    controller's nonlinearity at a 0.2 mm motion, second order in it (measured 0.09 µm of
    81 µm and 0.06 of 57): bounded at 1 % of the RMS."""
    est = estimation_error(sensing, HAND, DURATION, seed=0)
    y = tool_error(response, est)
    res = simulate(
        robot, HAND, motion.StaticPose(robot.params.tool_home_in_base), CONFIG,
        Sensors(sensing.base_sensing()), None, DURATION, seed=0, progress=False,
    )  # fmt: skip
    mask = res.steady()
    diff = res.tool_error[mask, :3] - y[mask, :3]
    diff_rms = np.sqrt(np.mean(np.sum(diff**2, axis=1)))
    predicted = attenuation(response, est)
    assert diff_rms <= 0.01 * res.rms_m()
    assert predicted.broadband_rms_m == pytest.approx(res.rms_m(), rel=0.01)
    # the hand's 141 µm RMS (0.2 mm / √2) is what the attenuation divides
    assert predicted.hand_rms_m == pytest.approx(0.2e-3 / np.sqrt(2), rel=0.01)


@pytest.mark.slow
def test_exact_sensing_is_the_ideal_run(robot, response):
    """No sensing error: the prediction is the loop's own residual, the ideal-sensing run's
    1.8 µm RMS (1 %, as above)."""
    est = estimation_error(None, HAND, DURATION)
    res = simulate(
        robot, HAND, motion.StaticPose(robot.params.tool_home_in_base), CONFIG,
        Sensors(base_sensing("ideal")), None, DURATION, seed=0, progress=False,
    )  # fmt: skip
    assert attenuation(response, est).broadband_rms_m == pytest.approx(res.rms_m(), rel=0.01)


def test_a_better_imu_attenuates_more_and_the_hand_at_rest_sets_a_floor(robot, response):
    """The tactical IMU leaves less of the hand in the tremor band than the consumer one on
    the same tracker; with the hand at rest the tool still errs (the noise floor), and at a
    0.2 mm hand motion that floor is most of the broadband error (docs/ESTIMATION.md's
    finding: the stimuli's broadband errors lie near the floors)."""
    still = motion.StaticPose()
    out = {}
    for grade in ("consumer", "tactical"):
        s = Sensing(100.0, 10e-3, imu=grade)
        floor = estimation_error(s, still, DURATION)
        out[grade] = attenuation(response, estimation_error(s, HAND, DURATION), floor=floor)
    assert out["tactical"].attenuation_db > out["consumer"].attenuation_db + 3.0
    for a in out.values():
        assert 0.8 * a.broadband_rms_m < a.noise_floor_rms_m < 1.25 * a.broadband_rms_m


def test_band_rms_of_a_sine_and_of_white_noise():
    """A sine inside the band gives A/√2 (Hann leakage: 1e-3 relative for whole periods
    inside the window); white noise over the full band its own RMS (Parseval, exact)."""
    t = np.arange(2000) * 1e-3
    sine = 3e-4 * np.sin(2 * np.pi * 9.0 * t)[:, None]
    assert band_rms(sine, 1e-3, (6.0, 12.0)) == pytest.approx(3e-4 / np.sqrt(2), rel=1e-3)
    assert band_rms(sine, 1e-3, (20.0, 40.0)) < 1e-3 * 3e-4
    noise = np.random.default_rng(0).standard_normal((2000, 2))
    noise -= noise.mean(axis=0)
    full = band_rms(noise, 1e-3, (0.0, 500.0))
    windowed = np.sqrt(
        np.sum((noise * np.hanning(2000)[:, None]) ** 2) / np.sum(np.hanning(2000) ** 2)
    )
    assert full == pytest.approx(windowed, rel=1e-12)


def _cell(imu, rate, latency, att, noise=0.05e-3):
    return {
        "imu": imu,
        "tracker_rate_hz": rate,
        "tracker_latency_s": latency,
        "tracker_noise_m": noise,
        "attenuation_db": att,
        "meets": att >= 15.0,
    }


def test_the_cheapest_sensing_is_the_undominated_one_of_the_cheapest_grade():
    cells = [
        _cell("consumer", 60, 0.02, 10.0),
        _cell("consumer", 200, 0.02, 16.0),
        _cell("consumer", 100, 0.005, 15.5),
        _cell("consumer", 200, 0.005, 18.0),  # dominated by both the cheaper consumer cells
        _cell("tactical", 60, 0.02, 25.0),
    ]
    m = SensingMap(cells, 15.0, (6.0, 12.0), 1.4e-4, {})
    cheap = m.cheapest()
    assert [(c["imu"], c["tracker_rate_hz"]) for c in cheap] == [
        ("consumer", 100),
        ("consumer", 200),
        ("tactical", 60),
    ]
    assert m.requirement() == (
        "15 dB over 6–12 Hz needs a consumer IMU with a σ 0.05 mm tracker at ≥ 100 Hz at "
        "≤ 5 ms (or ≥ 200 Hz at ≤ 20 ms)"
    )
    none = SensingMap(cells[:1], 15.0, (6.0, 12.0), 1.4e-4, {})
    assert "no swept sensing reaches it" in none.requirement()
    assert "10.0 dB" in none.requirement()


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"imu": "navigation"}, "imu"),
        ({"tracker_rate_hz": 0.5}, "tracker_rate_hz"),
        ({"tracker_latency_s": -1e-3}, "tracker_latency_s"),
        ({"tracker_noise_m": float("nan")}, "tracker_noise_m"),
        ({"tracker_rate_hz": 1000.5}, "tracker_rate_hz"),  # above the IMU's 1 kHz
    ],
)
def test_bad_sensing_is_refused_naming_the_field(kwargs, name):
    with pytest.raises(InvalidInputError) as err:
        Sensing(**kwargs)
    assert err.value.argument == name
