"""IMU and tracker models, the SE(3) error-state Kalman filter and the estimator in closed loop."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.stats import chi2

from itd_pin import InvalidInputError, Robot, motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Imu, OpticalTracker, Sensors, TrackerBase
from itd_pin.estimation import BaseStateFilter, EstimatedBase, EstimatorConfig, base_sensing
from itd_pin.exceptions import EstimatorDivergedError
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig

HAND = motion.tremor(seed=0) + motion.drift(seed=1)
TILTED = motion.MultiSine(
    np.r_[2e-3, 1e-3, 1e-3, 0.05, 0.03, 0.04],
    np.r_[3.0, 2.0, 4.0, 2.5, 1.5, 3.5],
    center=np.r_[np.c_[pin.exp3(np.r_[0.3, -0.2, 0.5]), [0.1, 0.2, 0.3]], [[0, 0, 0, 1]]],
)
IDEAL_TRACKER = OpticalTracker(
    rate=1000.0, latency=0.0, position_noise=0.0, orientation_noise=0.0, dropout=0.0
)
PLANT = PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3)
CTRL = ControllerConfig(ff_lead=0.5e-3)


def _unmodelled_free(grade: str) -> Imu:
    """The grade without scale-factor errors and misalignment, and the filter told so
    (tolerances zero): only noise and biases."""
    return Imu.grade(
        grade,
        accel_scale=np.zeros(3),
        gyro_scale=np.zeros(3),
        misalignment=np.zeros(3),
        scale_tolerance=0.0,
        misalignment_tolerance=0.0,
    )


def _hand_runs(imu: Imu, grade: str, seeds=range(3)):
    """Seeded 4 s runs of hand motion (tremor + drift): consumer IMU + 100 Hz/10 ms
    tracker, tactical IMU + Polaris-like 60 Hz/14 ms tracker."""
    tracker = OpticalTracker() if grade == "consumer" else OpticalTracker.polaris_vega()
    times = np.arange(4001) * 1e-3
    runs = []
    for seed in seeds:
        trace, samples, _ = EstimatedBase(imu, tracker).estimate(
            HAND, times, np.random.default_rng(seed)
        )
        err = trace.errors(HAND, imu, samples)
        runs.append((trace, samples, err, trace.nees(HAND, imu, samples, err)))
    return runs


# ----------------------------------------------------------------------------- sensor models
def test_accelerometer_senses_gravity_and_the_lever_arm_by_finite_differences():
    imu = Imu(lever_arm=np.r_[0.03, -0.02, 0.05], misalignment=np.r_[0.01, -0.02, 0.015])
    s = imu.measure(TILTED, 0.05, np.random.default_rng(0))
    mis = pin.exp3(imu.misalignment)
    h = 1e-4
    for i in (0, 17, 50):
        t = s.time[i]

        def point(tt):
            pose = TILTED.state(tt).pose
            return pose[:3, 3] + pose[:3, :3] @ imu.lever_arm

        a_fd = (point(t + h) - 2 * point(t) + point(t - h)) / h**2
        rot = TILTED.state(t).pose[:3, :3] @ mis
        expected = rot.T @ (a_fd - np.r_[0.0, 0.0, -9.81])
        np.testing.assert_allclose(s.specific_force[i], expected, atol=2e-5)
        np.testing.assert_allclose(s.angular_rate[i], rot.T @ TILTED.state(t).twist[3:], atol=1e-14)
    at_rest = Imu().measure(motion.StaticPose(TILTED.center), 0.01, np.random.default_rng(0))
    np.testing.assert_allclose(
        at_rest.specific_force, np.tile(TILTED.center[:3, :3].T @ [0, 0, 9.81], (11, 1)), atol=1e-12
    )


def test_imu_noise_density_and_bias_walk_statistics():
    imu = Imu(
        rate=500.0,
        accel_noise_density=2e-3,
        gyro_noise_density=3e-4,
        accel_bias_walk=1e-3,
        gyro_bias_walk=2e-4,
    )
    still = motion.StaticPose()
    s = imu.measure(still, 4.0, np.random.default_rng(3))
    err_f = s.specific_force - [0.0, 0.0, 9.81] - s.accel_bias
    np.testing.assert_allclose(err_f.std(axis=0), 2e-3 * np.sqrt(500.0), rtol=0.06)
    np.testing.assert_allclose(
        (s.angular_rate - s.gyro_bias).std(axis=0), 3e-4 * np.sqrt(500.0), rtol=0.06
    )
    # random walk: increments of variance walk² Δt
    steps = np.diff(s.accel_bias, axis=0)
    np.testing.assert_allclose(steps.std(axis=0), 1e-3 / np.sqrt(500.0), rtol=0.06)


def test_tracker_frames_rate_latency_noise_and_dropouts():
    tr = OpticalTracker(rate=250.0, latency=7e-3, position_noise=1e-4, dropout=0.2)
    frames = tr.measure(HAND, 4.0, 1e-3, np.random.default_rng(1))
    np.testing.assert_allclose(np.diff(frames.time), 4e-3, atol=1e-12)
    np.testing.assert_allclose(frames.arrival - frames.time, 7e-3)
    assert abs(1.0 - frames.valid.mean() - 0.2) < 0.04
    ok = np.flatnonzero(frames.valid)
    truth = np.array([HAND.state(t).pose[:3, 3] for t in frames.time[ok]])
    np.testing.assert_allclose((frames.pose[ok, :3, 3] - truth).std(axis=0), 1e-4, rtol=0.1)


@pytest.mark.parametrize(
    ("make", "argument"),
    [
        (lambda: OpticalTracker(rate=0.0), "tracker_rate"),
        (lambda: OpticalTracker(rate=0.5), "tracker_rate"),
        (lambda: OpticalTracker(latency=-1e-3), "tracker_latency"),
        (lambda: OpticalTracker(position_noise=-1.0), "tracker_position_noise"),
        (lambda: OpticalTracker(dropout=1.0), "tracker_dropout"),
        (lambda: Imu(rate=-5.0), "imu_rate"),
        (lambda: Imu(accel_noise_density=-1e-3), "accel_noise_density"),
        (lambda: Imu(gyro_bias_walk=float("nan")), "gyro_bias_walk"),
        (lambda: Imu.grade("navigation"), "imu"),
        (lambda: EstimatorConfig(gate_probability=1.0), "gate_probability"),
        (lambda: base_sensing("psychic"), "base_sensing"),
    ],
)
def test_bad_sensor_settings_are_typed_errors_naming_the_option(make, argument):
    with pytest.raises(InvalidInputError) as info:
        make()
    assert info.value.argument == argument


def test_latency_beyond_the_run_and_an_imu_slower_than_the_controller_are_refused():
    times = np.arange(0, 21) * 1e-3
    with pytest.raises(InvalidInputError, match="duration") as info:
        EstimatedBase(Imu(), OpticalTracker(latency=0.05)).measure(HAND, times, None)
    assert info.value.argument == "tracker_latency"
    with pytest.raises(InvalidInputError) as info:
        TrackerBase(OpticalTracker(latency=0.05)).measure(HAND, times, np.random.default_rng(0))
    assert info.value.argument == "tracker_latency"
    with pytest.raises(InvalidInputError) as info:
        EstimatedBase(Imu(rate=300.0), OpticalTracker(latency=0.0)).measure(HAND, times, None)
    assert info.value.argument == "imu_rate"


# ----------------------------------------------------------------------------- the filter
@pytest.fixture(scope="module", params=["consumer", "tactical"])
def hand_runs(request):
    """Three seeded runs of :func:`_hand_runs`, the unit free of scale and misalignment."""
    imu = _unmodelled_free(request.param)
    return imu, _hand_runs(imu, request.param)


@pytest.mark.slow
@pytest.mark.parametrize("grade", ["consumer", "tactical"])
def test_filter_is_consistent_with_every_sensor_error_on(grade):
    """The shipped grades as they are: noise, turn-on biases and their walks, scale-factor
    errors, misalignment, lever arm; a tracker with noise, latency and dropouts. The
    filter estimates the scale factors and the misalignment (24 error states; priors: the
    grade's tolerances) and is consistent: over three seeded runs, the mean NEES at each
    tick is χ²(3·24)/3, so its average lies in that law's 95 % band, and each run's NEES is
    inside the 95 % band of χ²(24) at >= 90 % of the ticks (95 % expected)."""
    imu = Imu.grade(grade)
    assert imu.accel_scale.any() and imu.gyro_scale.any() and imu.misalignment.any()
    runs = _hand_runs(imu, grade)
    dof, m = 24, len(runs)
    nees = np.array([r[3] for r in runs])
    lo, hi = chi2.ppf([0.025, 0.975], dof)
    inside = np.mean((nees > lo) & (nees < hi))
    assert inside >= 0.90, f"NEES inside [{lo:.2f}, {hi:.2f}] for {inside:.1%} of ticks"
    mean_lo, mean_hi = chi2.ppf([0.025, 0.975], m * dof) / m
    assert mean_lo < nees.mean(axis=0).mean() < mean_hi, nees.mean()
    for trace, *_ in runs:
        assert trace.rejected <= 0.01 * (trace.accepted + trace.rejected)
    # what the 15-state filter missed: the misalignment seen against gravity as an
    # accelerometer "bias" (8.6 mg for the consumer unit); now within the filter's σ
    trace, _, err, _ = runs[0]
    sigma = np.sqrt(np.einsum("nii->ni", trace.covariance))
    assert np.all(np.abs(err[-1]) < 4 * sigma[-1])


@pytest.mark.slow
def test_biases_converge_within_three_sigma_in_under_ten_seconds(hand_runs):
    imu, runs = hand_runs
    for trace, samples, err, _ in runs:  # at 4 s
        err = err[:, 9:]
        sigma = np.sqrt(np.einsum("nii->ni", trace.covariance))[:, 9:]
        assert np.all(np.abs(err[-1]) < 3 * sigma[-1])
        # and learnt: σ well below the turn-on spread, the error well below the bias
        assert np.all(sigma[-1, :3] < 0.05 * imu.accel_bias_turn_on)
        assert np.all(sigma[-1, 3:] < 0.05 * imu.gyro_bias_turn_on)
        assert np.all(np.abs(err[-1, :3]) < 0.1 * np.abs(samples.accel_bias[0]).max())
        assert np.all(np.abs(err[-1, 3:]) < 0.1 * np.abs(samples.gyro_bias[0]).max())


@pytest.mark.parametrize(
    ("imu", "tracker"),
    [
        (Imu.consumer(), OpticalTracker(dropout=0.2)),
        (Imu.tactical(latency=2e-3), OpticalTracker(rate=500.0, latency=3e-3)),
    ],
)
def test_event_by_event_and_tick_by_tick_filters_agree(imu, tracker):
    rng = np.random.default_rng(4)
    samples = imu.measure(HAND, 0.4, rng)
    frames = tracker.measure(HAND, 0.4, imu.period, rng)
    ticks = np.arange(401) * 1e-3
    filt = BaseStateFilter(imu, tracker)
    runs = [
        filt.run(samples, frames, ticks, HAND.state(0.0), np.random.default_rng(1), sequential=mode)
        for mode in (True, False)
    ]
    a, b = runs
    assert a.accepted == b.accepted > 0
    np.testing.assert_array_equal(a.imu_index, b.imu_index)
    for name in ("pose", "twist", "acceleration"):
        np.testing.assert_allclose(getattr(a.base, name), getattr(b.base, name), rtol=0, atol=1e-12)
    # the covariances on the scale of each entry's σ_i σ_j: the cross terms of the biases with
    # the misalignment are small differences of large products, so an entry-wise relative
    # bound would measure cancellation; the passes' rotations differ by rounding only (the
    # event pass multiplies them as a prefix product)
    sigma = np.sqrt(np.einsum("nii->ni", b.covariance))
    scaled = np.abs(a.covariance - b.covariance) / (sigma[:, :, None] * sigma[:, None, :])
    assert scaled.max() <= 1e-10, scaled.max()


def test_errors_from_the_recorded_truth_equal_those_from_the_motion():
    imu = _unmodelled_free("consumer")
    times = np.arange(201) * 1e-3
    trace, samples, _ = EstimatedBase(imu, OpticalTracker()).estimate(
        TILTED, times, np.random.default_rng(2)
    )
    bare = dataclasses.replace(samples, truth=None)
    np.testing.assert_allclose(
        trace.errors(TILTED, imu, samples), trace.errors(TILTED, imu, bare), atol=1e-15
    )


def test_ideal_sensors_give_the_true_base_state():
    times = np.arange(301) * 1e-3
    est = EstimatedBase(Imu(), IDEAL_TRACKER, EstimatorConfig.ideal()).measure(
        TILTED, times, np.random.default_rng(0)
    )
    truth = BaseSensor(delay=0.0).measure(TILTED, times, None)
    np.testing.assert_allclose(est.pose, truth.pose, atol=1e-9)
    np.testing.assert_allclose(est.twist[20:], truth.twist[20:], atol=1e-6)
    np.testing.assert_allclose(est.acceleration[20:, :3], truth.acceleration[20:, :3], atol=1e-3)


def test_seeded_estimates_are_bit_identical():
    times = np.arange(401) * 1e-3
    est = EstimatedBase(Imu.consumer(), OpticalTracker(dropout=0.1))
    a = est.measure(HAND, times, np.random.default_rng(7))
    b = est.measure(HAND, times, np.random.default_rng(7))
    c = est.measure(HAND, times, np.random.default_rng(8))
    for name in ("pose", "twist", "acceleration"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.twist, c.twist)


def test_a_filter_that_cannot_follow_stops_with_a_typed_error_naming_the_tracker():
    # the tracker is 100x noisier than the filter's model of it: innovations fail the gate
    times = np.arange(1001) * 1e-3
    imu = _unmodelled_free("tactical")
    model = OpticalTracker(position_noise=1e-6, orientation_noise=1e-6, dropout=0.0)
    truth = OpticalTracker(position_noise=1e-3, orientation_noise=1e-2, dropout=0.0)
    samples = imu.measure(HAND, 1.0, np.random.default_rng(0))
    frames = truth.measure(HAND, 1.0, imu.period, np.random.default_rng(1))
    with pytest.raises(EstimatorDivergedError) as info:
        BaseStateFilter(imu, model).run(
            samples, frames, times, HAND.state(0.0), np.random.default_rng(2)
        )
    assert info.value.sensor == "tracker" and 0 < info.value.time < 1.0
    bad = samples.specific_force.copy()
    bad[123, 1] = np.nan
    broken = type(samples)(
        samples.time,
        bad,
        samples.angular_rate,
        samples.accel_bias,
        samples.gyro_bias,
        samples.latency,
    )
    with pytest.raises(EstimatorDivergedError) as info:
        BaseStateFilter(imu, OpticalTracker()).run(
            broken, frames, times, HAND.state(0.0), np.random.default_rng(2)
        )
    assert info.value.sensor == "imu" and info.value.time == pytest.approx(0.123)


# ----------------------------------------------------------------------------- closed loop
def _run(robot, base, kind, duration, **kw):
    res = simulate(
        robot,
        base,
        motion.StaticPose(robot.params.tool_home_in_base),
        CTRL,
        Sensors(base_sensing(kind, **kw)),
        PLANT,
        duration,
        seed=0,
        progress=False,
    )
    return res


@pytest.mark.slow
def test_estimator_beats_the_tracker_alone_by_10_db_at_12_hz(robot: Robot):
    base = motion.sine("x", 1e-3, 12.0)
    tracker = OpticalTracker(rate=100.0, latency=10e-3)
    est = _run(robot, base, "estimator", 0.75, imu=Imu.tactical(), tracker=tracker)
    alone = _run(robot, base, "tracker", 0.75, tracker=tracker)
    gain_db = 20 * np.log10(alone.transfer_factor() / est.transfer_factor())
    assert gain_db >= 10.0, f"estimator only {gain_db:.1f} dB better than the tracker alone"
    assert est.settings["base_sensing"]["kind"] == "estimator"


@pytest.mark.slow
def test_estimator_error_at_1_hz_is_below_the_latency_floor(robot: Robot):
    amplitude, frequency, latency = 20e-3, 1.0, 10e-3
    res = _run(
        robot,
        motion.sine("x", amplitude, frequency),
        "estimator",
        2.0,
        imu=Imu.tactical(),
        tracker=OpticalTracker(rate=100.0, latency=latency),
    )
    floor = amplitude * 2 * np.pi * frequency * latency  # A ω τ
    error = res.error_amplitude("x", frequency)
    assert error < floor / 3, f"{error * 1e3:.4g} mm vs the A·ω·τ floor {floor * 1e3:.4g} mm"


def test_ideal_sensors_through_the_estimator_reproduce_ideal_sensing(robot: Robot):
    base = motion.sine("x", 1e-3, 12.0)
    ideal = _run(robot, base, "ideal", 0.6)
    est = _run(
        robot,
        base,
        "estimator",
        0.6,
        imu=Imu(),
        tracker=IDEAL_TRACKER,
        config=EstimatorConfig.ideal(),
    )
    a, b = ideal.transfer_factor(), est.transfer_factor()
    assert f"{a:.4g}" == f"{b:.4g}" and f"{20 * np.log10(a):.1f}" == f"{20 * np.log10(b):.1f}"
    assert f"{ideal.rms_m() * 1e3:.4g}" == f"{est.rms_m() * 1e3:.4g}"


def test_cli_records_the_sensing_and_names_the_flag_of_a_bad_option(tmp_path, capsys):
    from itd_pin.cli import main

    out = tmp_path / "m.json"
    argv = [
        "simulate",
        "--duration",
        "0.1",
        "--frequency",
        "12",
        "--base-sensing",
        "estimator",
        "--imu",
        "consumer",
        "--tracker-latency",
        "0.005",
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    sensing = json.loads(out.read_text())["settings"]["base_sensing"]
    assert sensing["kind"] == "estimator" and sensing["tracker"]["latency"] == 0.005
    assert sensing["imu"]["gyro_noise_density"] > 1e-4  # the consumer grade
    bad = ["simulate", "--duration", "0.1", "--base-sensing", "tracker", "--tracker-latency", "0.5"]
    assert main(bad) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tracker-latency" in err[0] and "duration" in err[0]
    assert main(["simulate", "--base-sensing", "estimator", "--tracker-rate", "0.5"]) == 2
    assert "--tracker-rate" in capsys.readouterr().err
