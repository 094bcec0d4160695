"""A run's record, :mod:`itd_pin.simulation.result`: :class:`SimulationResult`'s metrics
on series whose answers are known (a sine's amplitude, RMS and peak; the actuators'
limits; the share of clipped samples) and its files (NPZ, CSV, their keys)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig
from itd_pin.simulation.result import LIMIT_ALIASES, SimulationResult

N_A = 3


def _result(error: np.ndarray, force=None, qd=None, **settings) -> SimulationResult:
    """A record of ``error`` (n, 6) sampled at 1 kHz from t = 0, everything else at rest."""
    n = error.shape[0]
    eye = np.tile(np.eye(4), (n, 1, 1))
    zeros = np.zeros((n, N_A))
    return SimulationResult(
        time=1e-3 * np.arange(n), tool_in_world=eye, tool_desired=eye, base_in_world=eye,
        tool_error=error, actuator_q=zeros, actuator_qd=zeros if qd is None else qd,
        q_d=zeros, force=zeros if force is None else force, force_pd=zeros, force_ff=zeros,
        ff_components={}, closure_residual=np.zeros(n), settings=settings,
    )  # fmt: skip


def test_the_metrics_of_a_known_sine():
    """A 2 mm, 12 Hz error on y with an offset, and a stimulus of 20 mm on y: the transfer
    factor is 0.1 (its own axis; 0 elsewhere), the RMS 2 mm / sqrt(2) over whole periods,
    the peak 2 mm, and the metrics start where the settings say."""
    t = 1e-3 * np.arange(1000)
    error = np.zeros((1000, 6))
    error[:, 1] = 2e-3 * np.sin(2 * np.pi * 12.0 * t + 0.4)
    error[:250, 1] += 1.0  # a transient the steady state leaves out
    stimulus = {"axis": "y", "amplitude": -20e-3, "frequency": 12.0}
    res = _result(error, stimulus=stimulus, settle_s=0.25)
    assert res.transfer_factor() == pytest.approx(0.1, rel=1e-12)
    assert res.transfer()["x"] == pytest.approx(0.0, abs=1e-15)
    assert res.rms_m() == pytest.approx(2e-3 / np.sqrt(2), rel=1e-12)
    assert res.max_m() == pytest.approx(2e-3, rel=1e-3) and res.max_m() <= 2e-3
    assert res.rms_rad() == 0.0
    assert res.rms_m(settle=0.0) > 0.4  # the transient counted
    with pytest.raises(InvalidInputError, match="settle"):
        res.rms_m(settle=2.0)
    with pytest.raises(InvalidInputError, match="stimulus"):
        _result(error).transfer_factor()


def test_limits_count_each_actuator_against_its_own():
    """Peak force and speed against per-actuator limits (one number when all share it, a
    list else), the stroke margin, and the violated ones by name."""
    n = 10
    force = np.zeros((n, N_A))
    force[3] = [1.0, -2.6, 0.5]  # the second actuator past its 2.5 N
    qd = np.zeros((n, N_A))
    qd[5, 0] = -0.4  # below every speed limit
    limits = {
        "force_N": [3.0, 2.5, 3.0],
        "speed_m_s": 0.5,
        "stroke_min_m": [-0.01] * 3,
        "stroke_max_m": [0.01, None, 0.01],
    }
    lim = _result(np.zeros((n, 6)), force, qd, actuator_limits=limits).limits()
    neutral = {
        "max_force": 2.6,
        "force_limit": [3.0, 2.5, 3.0],
        "max_speed": 0.4,
        "speed_limit": 0.5,
        "position_margin": 0.01,
    }
    assert lim == {
        "max_force_N": 2.6,
        "force_limit_N": [3.0, 2.5, 3.0],
        "max_speed_m_s": 0.4,
        "speed_limit_m_s": 0.5,
        "stroke_margin_m": 0.01,
        "violated": ["force"],
        **neutral,
    }
    # the old names first, in their order (the JSON a script or a notebook reads)
    assert list(lim)[:6] == [*LIMIT_ALIASES, "violated"]


def test_the_saturated_share_counts_the_clipped_samples():
    """With saturate on, a sample counts as clipped where PD + FF differs from the force
    applied; without it, none does."""
    n = 8
    applied = np.ones((n, N_A))
    applied[[1, 4], 2] = 0.5  # the clip took half of the feed-forward's 1 N there
    res = _result(np.zeros((n, 6)), applied, saturate=True)
    object.__setattr__(res, "force_pd", np.zeros((n, N_A)))
    object.__setattr__(res, "force_ff", np.ones((n, N_A)))
    assert res.saturated_fraction() == 2 / 8
    res.settings["saturate"] = False
    assert res.saturated_fraction() == 0.0


def test_save_and_load(robot, tmp_path):
    res = simulate(
        robot, motion.sine("x", 20e-3, 1.0), motion.StaticPose(robot.params.tool_home_in_base),
        ControllerConfig(feedforward="closed_form"), duration=0.05,
    )  # fmt: skip
    path = res.save_npz(tmp_path / "run.npz")
    back = SimulationResult.load_npz(path)
    np.testing.assert_array_equal(back.tool_error, res.tool_error)
    assert back.settings == res.settings
    assert set(back.ff_components) == set(res.ff_components)
    csv = res.save_csv(tmp_path / "run.csv").read_text().splitlines()
    assert csv[0].startswith("t,err_x") and len(csv) == res.time.size + 1
    columns = SimulationResult.read_csv(tmp_path / "run.csv")
    np.testing.assert_allclose(columns["err_x"], res.tool_error[:, 0], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(columns["F0"], res.force[:, 0], rtol=1e-9)
    with pytest.raises(InvalidInputError, match="not a saved simulation"):
        SimulationResult.load_npz(tmp_path / "run.csv")


# ----------------------------------------------------------------- bad input


@pytest.mark.filterwarnings("ignore::itd_pin.exceptions.ActuatorLimitWarning")
def test_saved_runs_keep_their_file_keys(robot, tmp_path):
    """``actuator_q``/``actuator_qd`` are saved under the format's keys ``slider_q`` and
    ``slider_qd`` and read back; the old attribute names still read the fields."""

    res = simulate(
        robot, motion.sine("x", 1e-3, 12.0), motion.StaticPose(robot.params.tool_home_in_base),
        plant=PlantConfig(step=1e-3), duration=0.02,
    )  # fmt: skip
    path = res.save_npz(tmp_path / "run.npz")
    with np.load(path) as data:
        assert {"slider_q", "slider_qd"} <= set(data.files)
        assert not {"actuator_q", "actuator_qd"} & set(data.files)
    back = SimulationResult.load_npz(path)
    assert np.array_equal(back.actuator_q, res.actuator_q)
    assert np.array_equal(back.actuator_qd, res.actuator_qd)
    assert res.slider_q is res.actuator_q and res.slider_qd is res.actuator_qd
