"""The mechanisms a real 1 kHz controller has, as the timing grid models them
(issue 23): a base-sensor latency, a one-sample computation delay, and base rates by
backward differences of the measured pose; and the ``realisable`` flag of each grid row.

Each mechanism is checked against the physics it stands for: the computation delay shifts
the control's phase by ωT at the stimulus frequency and the loop it closes is the timing
model's with the delay in the PD's loop and on the feed-forward; the differences are the
analytic derivatives half a sample (first) and one sample (second) back, to the O(T²) of
their Taylor remainders.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from itd_pin import Robot, motion
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.experiments import paper, timing, timing_fit
from itd_pin.experiments.timing_sensing import DifferencedBase, backward_differences
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig

PLANT = PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3)
T = 1e-3
TOL = 0.15  # the timing model against simulation: the issue's ~15 % (test_timing.py)


def _phase(signal: np.ndarray, frequency: float) -> float:
    """[rad] phase of ``signal`` (sampled every T) at ``frequency`` over its whole periods."""
    k = np.arange(signal.shape[0])
    return float(np.angle(np.sum(signal * np.exp(-2j * np.pi * frequency * k * T))))


def test_computation_delay_shifts_the_control_by_one_sample():
    """The plan's feed-forward under a one-sample computation delay is the undelayed one a
    sample later: at 10 Hz its phase lags by ωT = 2π · 10 · 1 ms (exact over whole periods;
    1e-9 rad is rounding)."""
    robot = Robot()
    times = np.arange(600) * T
    base = motion.sine("x", 1e-3, 10.0).states(times)
    tool = motion.StaticPose(robot.params.tool_home_in_base).states(times)
    ff = {}
    for c in (0.0, T):
        cfg = ControllerConfig(feedforward="closed_form", computation_delay=c)
        ff[c] = Controller(robot, cfg).plan(tool, base).feedforward[:, 0]
    np.testing.assert_array_equal(ff[T][1:], ff[0.0][:-1])
    window = slice(100, 600)  # five periods of 10 Hz
    lag = _phase(ff[0.0][window], 10.0) - _phase(ff[T][window], 10.0)
    assert lag == pytest.approx(2 * np.pi * 10.0 * T, abs=1e-9)


def _transfer(robot, cfg, frequency, sensing):
    base = motion.sine("x", 1e-3, frequency)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    res = simulate(robot, base, tool, cfg, Sensors(sensing), PLANT, 0.5, progress=False)
    return res.transfer_factor()


@pytest.fixture(scope="module")
def terms(robot):
    return timing.slider_share(robot), timing.gravity_stiffness(robot)


def _model(cfg, terms, frequency, sensor_delay=0.0, rates="sensed"):
    lags = timing.path_lags(cfg, sensor_delay, rates)
    return abs(timing.transfer_estimate(frequency, cfg.omega, *terms, lags))


def test_computation_delay_in_the_loop_is_the_models(robot, terms):
    """The closed loop with the force one sample late (the encoders read late, the plan's
    base paths one sample later) is the timing model's with τ_c in the PD's loop lag and on
    the feed-forward: PD+FF at 12 Hz triples (the feed-forward's lag grows from half a
    sample to 1.5), PD at 30 Hz rises by the loop's lost phase margin. Without the delay in
    the model the PD+FF estimate is off by far more than the model's tolerance."""
    for ff, f in (("closed_form", 12.0), ("none", 30.0)):
        cfg = ControllerConfig(feedforward=ff, computation_delay=T)
        got = _transfer(robot, cfg, f, BaseSensor(delay=0.0))
        est = _model(cfg, terms, f)
        assert abs(est / got - 1) <= TOL, (ff, est, got)
    undelayed = _model(dataclasses.replace(cfg, computation_delay=0.0), terms, 30.0)
    assert undelayed < got  # the PD loses phase margin: its sensitivity rises
    cfg = ControllerConfig(feedforward="closed_form", computation_delay=T)
    got = _transfer(robot, cfg, 12.0, BaseSensor(delay=0.0))
    assert _model(dataclasses.replace(cfg, computation_delay=0.0), terms, 12.0) < got / 2


def _first_bound(amp, w):
    """[per unit of the signal's derivative] |(x(t)-x(t-T))/T - x'(t-T/2)| for a sine:
    A ω (1 - sinc(ωT/2)) ≤ A ω (ωT)²/24."""
    return amp * w * (w * T) ** 2 / 24


def test_backward_differences_lag_half_a_sample_each():
    """On a sine (translation along x, rotation about y), the first difference of the
    measured pose is the velocity half a sample back, the second the acceleration one
    sample back, within their Taylor remainders A ω (ωT)²/24 and A ω² (ωT)²/12 (plus
    rounding of the differences, 1e-9 and 1e-6); read at the sample itself they would be
    ~A ω² T/2 off, far outside."""
    f, amp = 12.0, 2e-3
    w = 2 * np.pi * f
    times = np.arange(200) * T
    for axis, row in (("x", 0), ("ry", 4)):
        sensing = DifferencedBase(BaseSensor(delay=1e-3))
        got = sensing.measure(motion.sine(axis, amp, f), times, np.random.default_rng(0))
        late = times - 1e-3  # the sensor's latency on every path
        vel = amp * w * np.cos(w * (late - T / 2))
        acc = -amp * w * w * np.sin(w * (late - T))
        # about a fixed axis log3 gives the angle's increment exactly: the same bounds
        vel_tol = _first_bound(amp, w) + 1e-9
        acc_tol = amp * w**2 * (w * T) ** 2 / 12 + 1e-6
        sl = slice(3, None)
        assert np.max(np.abs(got.twist[sl, row] - vel[sl])) <= vel_tol, axis
        assert np.max(np.abs(got.acceleration[sl, row] - acc[sl])) <= acc_tol, axis
        now = amp * w * np.cos(w * late)
        assert np.max(np.abs(got.twist[sl, row] - now[sl])) > 10 * vel_tol


def test_backward_differences_of_a_ramp_and_a_parabola_are_exact():
    """A constant velocity differences to itself; a constant acceleration's second
    difference is that acceleration (1e-9: rounding of the differences)."""
    n = 10
    pose = np.repeat(np.eye(4)[None], n, axis=0)
    t = np.arange(n) * T
    pose[:, 0, 3] = 0.3 * t + 2.0 * t**2
    twist, acc = backward_differences(pose, T)
    np.testing.assert_allclose(twist[1:, 0], 0.3 + 2.0 * (2 * t[1:] - T), atol=1e-9)
    np.testing.assert_allclose(acc[2:, 0], 4.0, atol=1e-6)


def test_differenced_rates_in_the_loop_are_the_models(robot, terms):
    """The loop planning from the differenced pose (every path one sample late) is the
    timing model's with the reference's velocity half a sample and the feed-forward's
    acceleration one sample later than the sensed rates: PD+FF at 12 Hz."""
    cfg = ControllerConfig(feedforward="closed_form")
    sensor = BaseSensor(delay=1e-3)
    got = _transfer(robot, cfg, 12.0, DifferencedBase(sensor))
    est = _model(cfg, terms, 12.0, 1e-3, "differenced")
    assert abs(est / got - 1) <= TOL, (est, got)
    sensed = _transfer(robot, cfg, 12.0, sensor)
    assert abs(_model(cfg, terms, 12.0, 1e-3) / sensed - 1) <= TOL
    assert got > 1.2 * sensed  # the differences' lag shows


def test_lags_of_the_mechanisms():
    """The computation delay adds to the PD's loop lag and every feed-forward force, not to
    the reference; differenced rates delay the reference's velocity half a sample and the
    feed-forward's inertial term one sample, not gravity (a function of the pose)."""
    cfg = ControllerConfig(computation_delay=T, gravity_path="reference")
    lags = timing.path_lags(cfg, 1e-3, "differenced")
    assert lags.reference == pytest.approx(1e-3)
    assert lags.pd_hold == pytest.approx(T / 2 + T)
    assert lags.feedforward == pytest.approx(1e-3 + T / 2 + T + T)
    assert lags.gravity == pytest.approx(1e-3 + T + T / 2)
    assert lags.velocity == pytest.approx(T / 2)
    assert timing.rate_lags("sensed", T) == (0.0, 0.0)


def _rule(p: paper.Profile) -> bool:
    """The issue's rule, written out: every path's measurement at least one sample old
    (the sensor's latency, on every path), and rates a device computes (differences)."""
    return p.sensor_delay >= T - 1e-12 and p.rates == "differenced"


def test_realisable_flag_follows_the_rule():
    structures = timing_fit.grid()
    assert len(structures) == 224 and len({p.name for p in structures}) == 224
    assert sum(p.realisable for p in structures) == 56
    for p in structures:
        assert p.realisable == _rule(p), p.name
    assert not paper.PAPER_PROFILE.realisable  # zero latency
    assert not paper.DEVICE.realisable  # the sensor's exact rates
    assert dataclasses.replace(paper.DEVICE, rates="differenced").realisable
    assert not dataclasses.replace(paper.DEVICE, sensor_delay=0.0, rates="differenced").realisable


def test_the_frequency_response_refuses_a_computation_delay(robot):
    """The z-domain analysis models no computation delay: it refuses one rather than
    answer for another loop."""
    from itd_pin import InvalidInputError
    from itd_pin.analysis.frequency import frequency_response

    cfg = ControllerConfig(computation_delay=T)
    with pytest.raises(InvalidInputError) as err:
        frequency_response(robot, robot.params.tool_home_in_base, cfg, [1.0])
    assert err.value.argument == "computation_delay"
