"""The closed loop: PD servo + disturbance feed-forward on the plant, base moved by the hand.

Runs use a 1 ms plant step (RK4 error ~1e-11 m there, see docs/PLANT.md) to keep
the suite fast; the controller samples at 1 ms as in the paper.
"""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import ActuatorSensor, BaseSensor, Sensors
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig

IDEAL = PlantConfig(
    chain_options={"strut_model": "lumped"}, step=1e-3
)  # the controller's own model
HOLD = 0.5e-3  # half a sample: compensates the zero-order hold


def run(robot, base, ff="none", delay=0.0, omega=60.0, duration=2.0, **kw):
    ctrl = ControllerConfig(
        feedforward=ff,
        omega=omega,
        ff_lead=kw.pop("ff_lead", 0.0),
        delay_compensation=kw.pop("delay_compensation", 0.0),
    )
    sensors = kw.pop("sensors", Sensors(BaseSensor(delay=delay)))
    tool = kw.pop("tool", motion.StaticPose(robot.params.tool_home_in_base))
    return simulate(robot, base, tool, ctrl, sensors, kw.pop("plant", IDEAL), duration, **kw)


X_1HZ = motion.sine("x", 20e-3, 1.0)  # the paper's Fig. 5 stimulus


def db(ratio: float) -> float:
    return 20.0 * np.log10(ratio)


@pytest.mark.slow
def test_feedforward_rejects_40_db_more_than_pd_at_1_hz(robot):
    """Plant = controller model, zero delay, no noise: FF beats PD by >= 40 dB.

    The feed-forward evaluates the inverse dynamics half a sample ahead, which
    compensates the zero-order hold's average lag; without it the residual is
    set by the hold (next test).
    """
    pd = run(robot, X_1HZ, "none").transfer_factor()
    ff = run(robot, X_1HZ, "closed_form", ff_lead=HOLD).transfer_factor()
    assert db(pd / ff) >= 40.0, (pd, ff)


@pytest.mark.slow
def test_without_hold_compensation_the_residual_scales_with_the_sample_time(robot):
    pd = run(robot, X_1HZ, "none").transfer_factor()
    ff_1ms = run(robot, X_1HZ, "closed_form").transfer_factor()
    fine = PlantConfig(chain_options={"strut_model": "lumped"}, step=5e-4)
    ctrl = ControllerConfig(feedforward="closed_form", sample_time=5e-4)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    ff_half = simulate(robot, X_1HZ, tool, ctrl, Sensors(BaseSensor(delay=0.0)), fine, 2.0)
    assert ff_1ms < pd
    assert ff_1ms / ff_half.transfer_factor() == pytest.approx(2.0, rel=0.1)


@pytest.mark.slow
def test_with_one_sample_of_delay_feedforward_still_beats_pd(robot):
    pd = run(robot, X_1HZ, "none", delay=1e-3).transfer_factor()
    ff = run(robot, X_1HZ, "closed_form", delay=1e-3).transfer_factor()
    assert ff < pd
    # predicting the base over the known delay recovers the delay-free rejection
    ff_comp = run(
        robot, X_1HZ, "closed_form", delay=1e-3, ff_lead=HOLD, delay_compensation=1e-3
    ).transfer_factor()
    assert db(pd / ff_comp) >= 40.0


@pytest.mark.slow
def test_error_falls_as_omega_rises(robot):
    """The paper's Fig. 7 trend. With one sample of delay the feed-forward's error is
    set by the delayed reference and hardly depends on Ω, so its trend is checked
    delay-free."""
    for ff, delay in (("none", 1e-3), ("none", 0.0), ("closed_form", 0.0)):
        errors = [
            run(robot, X_1HZ, ff, delay=delay, omega=w).transfer_factor()
            for w in (20.0, 30.0, 60.0)
        ]
        assert errors[0] > errors[1] > errors[2], (ff, delay, errors)


def test_a_too_soft_servo_drives_the_mechanism_through_a_singularity(robot):
    """Ω = 5 1/s lets the 20 mm, 1 Hz disturbance push a strut across its guide:
    the plant stops with a typed error instead of flipping the assembly mode."""
    from itd_pin import SingularityError

    with pytest.raises(SingularityError, match="reached its singularity"):
        run(robot, X_1HZ, "none", omega=5.0)


@pytest.mark.slow
def test_longer_delay_hurts_the_feedforward(robot):
    errors = [run(robot, X_1HZ, "closed_form", delay=d).transfer_factor() for d in (0, 2e-3, 4e-3)]
    assert errors[0] < errors[1] < errors[2], errors


@pytest.mark.slow
def test_rotation_needs_the_velocity_terms(robot):
    """Fig. 6 stimulus: dropping centripetal, Coriolis and normal terms costs rejection."""
    rot = motion.sine("rx", np.deg2rad(2.0), 1.0)
    full = run(robot, rot, "closed_form", ff_lead=HOLD).transfer_factor()
    reduced = run(robot, rot, "closed_form_no_velocity_terms", ff_lead=HOLD).transfer_factor()
    assert db(reduced / full) >= 6.0, (full, reduced)


def test_pinocchio_and_closed_form_feedforward_are_one_argument_apart(robot):
    """Same physics on the lumped plant: the same tool error to numerical noise."""
    a = run(robot, X_1HZ, "closed_form", duration=0.3)
    b = run(robot, X_1HZ, "pinocchio_lumped", duration=0.3)
    np.testing.assert_allclose(b.force_ff, a.force_ff, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.tool_error, a.tool_error, rtol=0, atol=1e-12)
    assert a.ff_components and not b.ff_components


def test_same_seed_same_run_different_seed_different_run(robot):
    noisy = Sensors(BaseSensor.paper(), ActuatorSensor(position_noise=1e-7))
    shake = motion.tremor(seed=3)
    a = run(robot, shake, "closed_form", sensors=noisy, duration=0.2, seed=11)
    b = run(robot, shake, "closed_form", sensors=noisy, duration=0.2, seed=11)
    c = run(robot, shake, "closed_form", sensors=noisy, duration=0.2, seed=12)
    assert np.array_equal(a.tool_error, b.tool_error) and np.array_equal(a.force, b.force)
    assert not np.array_equal(a.force, c.force)


@pytest.mark.slow
def test_circle_test_metrics(robot):
    start = robot.params.tool_home_in_base
    circle = motion.CirclePath(start, radius=0.01, speed=0.1, ramp=0.1)
    hand = motion.tremor(seed=5)
    pd = run(robot, hand, "none", delay=1e-3, tool=circle, duration=1.0)
    ff = run(robot, hand, "closed_form", delay=1e-3, tool=circle, duration=1.0)
    mean_pd, std_pd = pd.circle_error()
    mean_ff, std_ff = ff.circle_error()
    assert 0 < mean_ff < mean_pd
    assert std_ff > 0 and std_pd > 0
    assert pd.metrics()["circle"]["mean_m"] == mean_pd
    assert pd.transfer()["x"] is None  # no single sinusoid at the base


def test_bad_settings_are_refused(robot):
    with pytest.raises(InvalidInputError, match="omega"):
        ControllerConfig(omega=-60.0)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    with pytest.raises(InvalidInputError, match=r"expected one of .*offers.*'magic'"):
        simulate(robot, X_1HZ, tool, ControllerConfig(feedforward="magic"), None, IDEAL, 0.1)
    with pytest.raises(InvalidInputError, match="feedforward"):
        ControllerConfig(feedforward=42)
    with pytest.raises(InvalidInputError, match="multiple of the plant step"):
        simulate(robot, X_1HZ, tool, None, Sensors(BaseSensor(delay=1.5e-3)), IDEAL, 0.1)
    with pytest.raises(InvalidInputError, match="at least one controller sample"):
        simulate(robot, X_1HZ, tool, None, None, IDEAL, 1e-4)


@pytest.mark.slow
def test_a_recorded_hand_motion_runs_in_closed_loop(robot, tmp_path):
    """CSV replay through the delayed sensor (which reads the first sample before t = delay)."""
    import pinocchio as pin

    src = motion.tremor(seed=2)
    rows = []
    for t in np.arange(0.0, 0.3, 1e-3):
        pose = src.state(t).pose
        q = pin.Quaternion(pose[:3, :3])
        rows.append([t + 5.0, *pose[:3, 3], q.x, q.y, q.z, q.w])  # recorded from t = 5 s
    path = tmp_path / "hand.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,z,qx,qy,qz,qw", comments="")
    rec = motion.RecordedMotion.from_csv(path)
    res = run(robot, rec, "closed_form", delay=1e-3, duration=0.25)
    ref = run(robot, src, "closed_form", delay=1e-3, duration=0.25)
    assert res.status == "ok"
    # the first millisecond differs (the sensor reads the first sample); then they agree
    np.testing.assert_allclose(res.tool_error[150:], ref.tool_error[150:], atol=2e-8)


def test_more_bad_settings_are_refused(robot):
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    with pytest.raises(InvalidInputError, match="does not resolve"):
        simulate(robot, motion.sine("x", 1e-4, 200.0), tool, None, None, IDEAL, 0.1)
    with pytest.raises(InvalidInputError, match="settle"):
        simulate(robot, X_1HZ, tool, None, None, IDEAL, 0.1, settle=0.5)
    res = run(robot, X_1HZ, "none", duration=0.05)
    with pytest.raises(InvalidInputError, match="frequency"):
        res.error_amplitude("x", float("nan"))
    with pytest.raises(InvalidInputError, match="omega"):
        ControllerConfig(omega="fast")
    with pytest.raises(InvalidInputError, match="radius"):
        motion.CirclePath(np.eye(4), radius=np.inf)
    with pytest.raises(InvalidInputError, match="length"):
        motion.LinePath(np.eye(4), [1, 0, 0], np.nan, 1.0)
