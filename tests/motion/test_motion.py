"""Prescribed motions: analytic twists and accelerations equal the derivatives of the poses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.simulation.loop import simulate


def _fd_twist(m, t, h=1e-5):
    """World-aligned twist by central differences of the pose (log of the rotation increment)."""
    p_m, p_p = m.state(t - h).pose, m.state(t + h).pose
    v = (p_p[:3, 3] - p_m[:3, 3]) / (2 * h)
    w = pin.log3(p_p[:3, :3] @ p_m[:3, :3].T) / (2 * h)
    return np.r_[v, w]


@pytest.mark.parametrize("seed", [0, 1])
def test_multisine_derivatives(seed):
    rng = np.random.default_rng(seed)
    center = np.eye(4)
    center[:3, :3] = pin.exp3(rng.normal(size=3))
    center[:3, 3] = rng.normal(size=3)
    m = motion.MultiSine(
        amplitudes=np.r_[rng.uniform(0, 0.02, 3), rng.uniform(0, 0.1, 3)],
        frequencies=rng.uniform(0.5, 12, 6),
        phases=rng.uniform(0, 2 * np.pi, 6),
        center=center,
    )
    for t in rng.uniform(0, 1, 5):
        s = m.state(t)
        np.testing.assert_allclose(
            s.twist, _fd_twist(m, t), rtol=0, atol=1e-7 * np.abs(s.twist).max()
        )
        h = 1e-5
        acc_fd = (m.state(t + h).twist - m.state(t - h).twist) / (2 * h)
        np.testing.assert_allclose(s.acceleration, acc_fd, atol=1e-5 * np.abs(s.acceleration).max())


def test_sine_axis_and_frequency():
    m = motion.sine("x", 0.001, 12.0)
    assert m.max_frequency == 12.0
    assert m.state(1.0 / 48).pose[0, 3] == pytest.approx(0.001)  # quarter period: peak
    r = motion.sine("rx", np.deg2rad(2), 1.0)
    assert pin.log3(r.state(0.25).pose[:3, :3])[0] == pytest.approx(np.deg2rad(2))
    with pytest.raises(InvalidInputError, match="axis"):
        motion.sine("w", 1.0, 1.0)
    with pytest.raises(InvalidInputError, match="frequencies"):
        motion.MultiSine(np.ones(6), -np.ones(6))


def test_static_pose_is_at_rest():
    pose = np.eye(4)
    pose[:3, 3] = [1, 2, 3]
    s = motion.StaticPose(pose).state(5.0)
    np.testing.assert_array_equal(s.pose, pose)
    assert not s.twist.any() and not s.acceleration.any()


@pytest.mark.slow
def test_tremor_has_the_requested_rms_and_band():
    rms = np.array([1e-4, 2e-4, 3e-5, 1e-3, 2e-3, 5e-4])
    m = motion.tremor(rms, band=(6.0, 12.0), components=16, seed=2)
    assert 6.0 <= m.frequencies.min() and m.frequencies.max() <= 12.0
    t = np.arange(0, 20.0, 1e-3)
    x = np.array([m.offsets(tk)[0] for tk in t])
    np.testing.assert_allclose(np.sqrt(np.mean(x**2, axis=0)), rms, rtol=0.15)
    assert not np.array_equal(motion.tremor(seed=1).phases, motion.tremor(seed=2).phases)
    both = m + motion.drift()
    assert both.amplitudes.shape[0] == 16 + 4


@pytest.mark.parametrize("path", ["circle", "line"])
def test_tool_paths_derivatives(path):
    start = np.eye(4)
    start[:3, 3] = [0.1, 0.2, 0.3]
    m = (
        motion.CirclePath(start, radius=0.01, speed=0.1, ramp=0.1)
        if path == "circle"
        else motion.LinePath(start, [1.0, 1.0, 0.0], 0.02, 0.5)
    )
    np.testing.assert_array_equal(m.state(0.0).pose, start)
    assert not m.state(0.0).twist.any()
    h = 1e-6
    for t in (0.03, 0.07, 0.2, 0.45):
        s = m.state(t)
        v_fd = (m.state(t + h).pose[:3, 3] - m.state(t - h).pose[:3, 3]) / (2 * h)
        a_fd = (m.state(t + h).twist[:3] - m.state(t - h).twist[:3]) / (2 * h)
        np.testing.assert_allclose(s.twist[:3], v_fd, atol=1e-7)
        np.testing.assert_allclose(s.acceleration[:3], a_fd, atol=1e-4)
    if path == "circle":
        assert np.linalg.norm(m.state(0.5).twist[:3]) == pytest.approx(0.1)  # full feed speed
        pts = np.array([m.state(t).pose[:3, 3] for t in np.linspace(0, 1, 50)])
        np.testing.assert_allclose(m.radial_error(pts), 0.0, atol=1e-15)
    else:
        np.testing.assert_allclose(
            m.state(0.5).pose[:3, 3] - start[:3, 3], 0.02 * np.r_[1, 1, 0] / np.sqrt(2)
        )


def test_recorded_motion_replays_a_csv(tmp_path):
    src = motion.MultiSine(
        np.r_[1e-3, 5e-4, 2e-4, 0.01, 0.02, 0.005], np.r_[1.0, 1.5, 2.0, 0.5, 1.0, 1.2]
    )
    t = np.arange(0.0, 2.0, 2e-3)
    rows = []
    for tk in t:
        pose = src.state(tk).pose
        q = pin.Quaternion(pose[:3, :3])
        rows.append([tk, *pose[:3, 3], q.x, q.y, q.z, q.w])
    path = tmp_path / "hand.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,z,qx,qy,qz,qw", comments="")
    rec = motion.RecordedMotion.from_csv(path)
    for tk in (0.3, 1.0, 1.7):
        a, b = rec.state(tk), src.state(tk)
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-10)
        np.testing.assert_allclose(a.twist, b.twist, atol=1e-7)
        np.testing.assert_allclose(a.acceleration, b.acceleration, atol=1e-4)
    with pytest.raises(InvalidInputError, match="outside the recording"):
        rec.state(3.0)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("t,x,y\n0,1,2\n", "header must be"),
        ("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0,0,0,0,0,0\n", "expected 8 values"),
        ("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,one\n", "non-numeric"),
        (
            "t,x,y,z,qx,qy,qz,qw\n" + "".join(f"{k % 3},0,0,0,0,0,0,1\n" for k in range(8)),
            "increase strictly",
        ),
        ("t,x,y,z,qx,qy,qz,qw\n" + "".join(f"{k},0,0,0,0,0,0,1\n" for k in range(3)), "at least 6"),
        (
            "t,x,y,z,qx,qy,qz,qw\n" + "".join(f"{k},nan,0,0,0,0,0,1\n" for k in range(8)),
            "non-finite",
        ),
    ],
)
def test_malformed_csv_is_refused(tmp_path, text, fragment):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InvalidInputError) as err:
        motion.RecordedMotion.from_csv(path)
    assert fragment in str(err.value)


def test_circle_path_needs_a_speed():
    with pytest.raises(InvalidInputError, match="speed"):
        motion.CirclePath(np.eye(4), speed=0.0)


def test_csv_reader_refuses_binary_and_short_recordings(robot, tmp_path):
    binary = tmp_path / "hand.csv"
    binary.write_bytes(b"t,x,y,z,qx,qy,qz,qw\n\xff\xfe\x00\x01")
    with pytest.raises(InvalidInputError, match="not a text CSV"):
        motion.RecordedMotion.from_csv(binary)
    with pytest.raises(InvalidInputError, match="is a folder"):
        motion.RecordedMotion.from_csv(tmp_path)
    rows = [[t, 0, 0, 0, 0, 0, 0, 1] for t in np.arange(0, 0.1, 1e-3)]
    short = tmp_path / "short.csv"
    np.savetxt(short, rows, delimiter=",", header="t,x,y,z,qx,qy,qz,qw", comments="")
    rec = motion.RecordedMotion.from_csv(short)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    with pytest.raises(InvalidInputError, match=r"ends at 0\.099 s") as err:
        simulate(robot, rec, tool, None, None, None, 0.5)
    assert err.value.argument == "duration"
