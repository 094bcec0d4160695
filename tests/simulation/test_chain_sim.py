"""The generic plant and loop on every shipped example robot: energy, closures, and the
disturbance feed-forward beating PD alone (the MuJoCo cross-check of every example:
tests/test_mujoco.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ClosedChain, motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.description.chain_mjcf import chain_mjcf
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import Plant, PlantConfig


def test_plant_conserves_energy_to_fourth_order_and_keeps_the_closures():
    """A Delta swinging under gravity, no actuator force, 0.1 s: the energy error is tiny
    and falls ~16x when the step halves (RKMK-4); closures hold to 1e-10 every step."""
    chain = ClosedChain.example("delta")
    drift = {}
    for h in (1e-3, 5e-4):
        plant = Plant(chain, PlantConfig(step=h))
        q, v = chain.state([0.1, -0.1, 0.05], [1.0, 0.0, -1.0], [0.0, 0.0, 0.0])[:2]
        e0 = plant.energy(q, v)
        for k in range(round(0.1 / h)):
            q, v, _ = plant.step(q, v, k * h, np.zeros(3))
            assert np.abs(chain.closure_residual(q)).max() <= 1e-10
            assert np.abs(chain.closure_jacobian(q) @ v).max() <= 1e-10
        drift[h] = abs(plant.energy(q, v) - e0)
    assert drift[1e-3] <= 1e-9 * abs(e0)
    assert drift[1e-3] / drift[5e-4] > 10.0


@pytest.mark.parametrize(
    "name, tool_motion, factor",
    [("gough-stewart", "still", 100), ("delta", "circle", 50)],
)
def test_feedforward_beats_pd(name, tool_motion, factor):
    """The paper's result for any robot: the Pinocchio feed-forward of the base motion and
    the tool path removes most of what PD (with gravity compensation) leaves (base measured
    without delay; measured: 620x on the Gough-Stewart, 77x on the Delta's circle)."""
    chain = ClosedChain.example(name)
    home = chain.workspace.home
    base = motion.sine("x", 1e-3, 5.0) if chain.root == "free" else None
    tool = (
        motion.StaticPose(home)
        if tool_motion == "still"
        else motion.CirclePath(home, radius=0.01, speed=0.1)
    )
    plant = PlantConfig(step=5e-4)
    ideal = Sensors(BaseSensor(delay=0.0))
    runs = {
        ff: simulate(chain, base, tool, ControllerConfig(feedforward=ff), ideal, plant, 0.1)
        for ff in ("none", "pinocchio")
    }
    pd, pdff = runs["none"].rms_m(0.02), runs["pinocchio"].rms_m(0.02)
    assert pdff < pd / factor, (pd, pdff)
    assert runs["pinocchio"].closure_residual.max() <= 1e-10


def test_loop_arguments():
    chain = ClosedChain.example("five-bar")
    tool = motion.StaticPose(chain.workspace.home)
    with pytest.raises(InvalidInputError, match="base"):
        simulate(chain, motion.sine("x", 1e-3, 5.0), tool, duration=0.01)
    with pytest.raises(InvalidInputError, match="omega"):
        ControllerConfig(omega=-1.0)
    with pytest.raises(InvalidInputError, match="sample_time"):
        simulate(
            chain,
            None,
            tool,
            ControllerConfig(feedforward=None, sample_time=3e-4),
            None,
            PlantConfig(step=2e-4),
        )
    with pytest.raises(InvalidInputError, match="feedforward"):
        simulate(chain, None, tool, ControllerConfig(feedforward="closed_form"), duration=0.01)


# ------------------------------------------------------------------ command line
def test_cli_simulate_and_summary_any_robot(tmp_path, capsys):
    from itd_pin.cli import main

    js = tmp_path / "m.json"
    assert (
        main(
            [
                "simulate",
                "--robot",
                "delta",
                "--tool",
                "circle",
                "--duration",
                "0.05",
                "--json",
                str(js),
            ]
        )
        == 0
    )
    metrics = json.loads(js.read_text())
    assert metrics["task_axes"] == ["x", "y", "z"] and metrics["rms_m"] < 1e-5
    assert main(["summary", "--robot", "five-bar", "--samples", "10"]) == 0
    assert "mobility = 2" in capsys.readouterr().out
    mjcf = tmp_path / "robot.xml"
    from itd_pin.description.chain_mjcf import chain_mjcf

    mjcf.write_text(chain_mjcf(ClosedChain.example("five-bar")))
    assert (
        main(["summary", "--robot", str(mjcf), "--tool-frame", "elbow_0", "--task-axes", "x,z"])
        == 0
    )
    assert "actuated: motor_0, motor_1" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["simulate", "--robot", "delta", "--stimulus", "sine"], "--stimulus"),
        (["simulate", "--robot", "delta", "--noise", "paper"], "--noise"),
        (["simulate", "--robot", "delta", "--ff", "closed_form"], "--ff"),
        (["simulate", "--robot", "no/such/robot.urdf"], "--robot"),
        (["summary", "--actuated", "a,b"], "--actuated"),
        (["summary", "--robot", "urdf/five-bar.urdf"], "actuated"),
    ],
)
def test_cli_bad_robot_arguments(argv, flag, capsys, monkeypatch):
    from itd_pin.cli import main

    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error:") and flag in err and err.count("\n") == 1


def test_mjcf_export_reads_back_as_the_same_chain(tmp_path):
    """URDF <loop> → our MJCF export → Pinocchio's MJCF reader: the same five-bar (inverse
    dynamics to 1e-8 relative). The Delta and the Gough–Stewart do not round-trip: their
    platform's free joint must be a top-level MuJoCo body, and Pinocchio 4.1 reads one."""
    chain = ClosedChain.example("five-bar")
    path = tmp_path / "robot.xml"
    path.write_text(chain_mjcf(chain))
    back = ClosedChain.from_mjcf(path)
    assert (back.nv, back.mobility, back.actuated) == (chain.nv, chain.mobility, chain.actuated)
    rng = np.random.default_rng(7)
    qa, qd, qdd = (rng.normal(size=chain.n_actuated) * s for s in (0.1, 0.5, 2.0))
    f1 = chain.inverse_dynamics(*chain.state(qa, qd, qdd)).actuator
    f2 = back.inverse_dynamics(*back.state(qa, qd, qdd)).actuator
    np.testing.assert_allclose(f2, f1, rtol=0, atol=1e-8 * np.abs(f1).max())


@pytest.mark.slow
def test_chain_viewer_shows_and_animates(tmp_path):
    """Any chain in meshcat: visuals from its URDF or its MJCF, an animation of a run."""
    pytest.importorskip("meshcat")
    from itd_pin.viz import Viewer

    chain = ClosedChain.example("five-bar")
    run = simulate(
        chain,
        None,
        motion.StaticPose(chain.workspace.home),
        duration=0.02,
        plant=PlantConfig(step=1e-3),
    )
    with Viewer(chain) as viewer:
        assert len(viewer.visual_model.geometryObjects) >= 4
        viewer.show(run.q[-1])
        assert viewer.animate(run, speed=0.1) >= 2
        assert "meshcat" in viewer.static_html().lower()
    from tests.model.test_chain import FOUR_BAR_MJCF  # a hand-written MJCF with geoms

    path = tmp_path / "four_bar.xml"
    path.write_text(FOUR_BAR_MJCF)
    with Viewer(ClosedChain.from_mjcf(path)) as viewer:
        assert len(viewer.visual_model.geometryObjects) == 3


@pytest.mark.parametrize("source", ["mjcf", "extended"])
def test_test_robots_match_mujoco(source, tmp_path):
    """The two robots written in tests/test_chain.py through MuJoCo too: the MJCF four-bar
    as written (its connect made stiff), the extended-URDF one through our export (a weld)."""
    mujoco = pytest.importorskip("mujoco")
    from tests.model.test_chain import FOUR_BAR_MJCF, four_bar_extended

    if source == "mjcf":
        path = tmp_path / "four_bar.xml"
        text = FOUR_BAR_MJCF.replace(
            'anchor="0.09 0 0.02"/>',
            'anchor="0.09 0 0.02" solref="2e-4 1" solimp="0.9999 0.9999 0.001 0.5 2"/>',
        ).replace("<worldbody>", '<option timestep="1e-4" integrator="RK4"/><worldbody>')
        path.write_text(text)
        chain = ClosedChain.from_mjcf(path, tool="rocker", task_axes=("ry",))
        xml = text
    else:
        chain = ClosedChain.from_extended_urdf(
            four_bar_extended(tmp_path / "fb"), tool="rocker", task_axes=("ry",)
        )
        xml = chain_mjcf(chain, timestep=1e-4)
    q, v = pin.neutral(chain.model), np.zeros(chain.nv)
    torque = chain.inverse_dynamics(q, v, np.zeros(chain.nv)).actuator + 0.002
    plant = Plant(chain, PlantConfig(step=1e-3))
    rocker = chain.model.joints[
        chain.model.getJointId("rocker_hinge" if source == "mjcf" else "free_rocker")
    ].idx_q
    ours = []
    for k in range(200):
        q, v, _ = plant.step(q, v, k * 1e-3, torque)
        ours.append(q[rocker])
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    jid = mujoco.mj_name2id(
        m, mujoco.mjtObj.mjOBJ_JOINT, "rocker_hinge" if source == "mjcf" else "free_rocker"
    )
    d.ctrl[:] = torque
    theirs = []
    for k in range(2000):
        mujoco.mj_step(m, d)
        if k % 10 == 9:
            theirs.append(d.qpos[m.jnt_qposadr[jid]])
    ours, theirs = np.array(ours), np.array(theirs)
    assert np.abs(ours[-1]) > 0.05  # [rad] the rocker swings
    assert np.abs(ours - theirs).max() < 1e-6
