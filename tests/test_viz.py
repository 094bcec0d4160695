"""Visualisation: meshcat on loopback, clean shutdown, a real browser renders the robot, and
the one generic viewer replays any chain's run (the ITD's extras from its own layer)."""

from __future__ import annotations

import contextlib
import ipaddress
import os
import shutil
import subprocess
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ClosedChain, motion
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig
from itd_pin.viz import LOOPBACK_HOSTS, Viewer

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--virtual-time-budget=5000",
    "--window-size=800,600",
]


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:  # make test installs it: a missing browser is a failure, not a skip
        pytest.fail(
            "Debian's chromium is missing: make test installs it (apt-get install chromium)"
        )
    return exe


def _screenshot(html: str, tmp_path, name: str) -> np.ndarray:
    from matplotlib.image import imread

    page = tmp_path / f"{name}.html"
    page.write_text(html, encoding="utf-8")
    png = tmp_path / f"{name}.png"
    profile = tmp_path / f"profile_{name}"
    cmd = [
        _chromium(),
        *CHROMIUM_FLAGS,
        f"--user-data-dir={profile}",
        f"--screenshot={png}",
        page.as_uri(),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    return imread(png)[..., :3]


def _foreground_fraction(img: np.ndarray) -> float:
    """Share of pixels in the middle of the frame that differ from their row's background.

    meshcat's background is a vertical gradient: every row is one colour, so the row's
    median is the background there.
    """
    h, w, _ = img.shape
    mid = img[h // 5 : 4 * h // 5, w // 4 : 3 * w // 4]
    background = np.median(img[h // 5 : 4 * h // 5], axis=1, keepdims=True)
    diff = np.abs(mid - background).max(axis=2)
    return float(np.mean(diff > 0.08))


def _listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket process ``pid`` listens on, from /proc: the socket
    inodes among its file descriptors, looked up in /proc/net/tcp and tcp6 (state 0A: LISTEN)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        with contextlib.suppress(OSError):
            link = os.readlink(fd)
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
    found = []
    for table, width in (("tcp", 4), ("tcp6", 16)):
        lines = Path(f"/proc/net/{table}").read_text().splitlines()[1:]
        for line in lines:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A" or inode not in inodes:
                continue
            hex_addr, hex_port = local.split(":")
            raw = bytes.fromhex(hex_addr)  # 32-bit words in host (little-endian) order
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, width, 4))
            found.append((str(ipaddress.ip_address(raw)), int(hex_port, 16)))
    return found


def test_every_listening_socket_of_the_server_is_on_loopback(robot):
    with Viewer(robot) as viewer:
        assert urlparse(viewer.url()).hostname in LOOPBACK_HOSTS
        proc = viewer.server_proc
        assert proc.poll() is None
        sockets = _listening_sockets(proc.pid)
        web_port = urlparse(viewer.url()).port
        zmq_port = int(viewer.vis.window.zmq_url.rsplit(":", 1)[1])
        assert {port for _, port in sockets} == {web_port, zmq_port}  # both found, no other
        assert all(ipaddress.ip_address(addr).is_loopback for addr, _ in sockets), sockets
    assert proc.poll() is not None  # no stray server process


@pytest.mark.slow
def test_a_real_browser_renders_the_robot(robot, tmp_path):
    with Viewer(robot) as viewer:
        scene = viewer.static_html()
        viewer.vis["itd2"].delete()
        viewer.vis["world_frame"].delete()
        viewer.vis["tool_target"].delete()
        empty = viewer.static_html()
    with_robot = _foreground_fraction(_screenshot(scene, tmp_path, "robot"))
    without = _foreground_fraction(_screenshot(empty, tmp_path, "empty"))
    assert with_robot > 0.05, with_robot  # the robot fills a good part of the middle
    assert without < 0.005, without  # and the check sees nothing without it


@pytest.fixture(scope="module")
def itd_run():
    from itd_pin import Robot

    robot = Robot.itd2()
    return simulate(
        robot,
        motion.sine("x", 1e-3, 12.0),
        motion.StaticPose(robot.params.tool_home_in_base),
        plant=PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3),
        duration=0.1,
    )


@pytest.mark.slow
def test_animation_of_a_simulation(robot, itd_run):
    res = itd_run
    with Viewer(robot) as viewer:
        frames = viewer.animate(res, speed=0.5, fps=30, magnify=20.0, forces=True)
        html = viewer.static_html()
    assert frames == int(0.1 * 30 / 0.5) + 1
    assert "animation" in html.lower() and len(html) > 100_000
    with Viewer(robot) as viewer, pytest.raises(Exception, match="fps"):
        viewer.animate(res, fps=500)


def _our_servers() -> set[int]:
    """PIDs of the meshcat servers this test process started (other processes on the machine
    may run their own)."""
    out = subprocess.run(
        ["pgrep", "-P", str(os.getpid()), "-f", "itd_pin._meshcat_server"],
        capture_output=True,
        text=True,
    )
    return {int(pid) for pid in out.stdout.split()}


def test_a_failed_viewer_leaves_no_server(robot):
    before = _our_servers()
    with pytest.raises(InvalidInputError, match="strut_model"):
        Viewer(robot, strut_model="rubber")
    with pytest.raises(InvalidInputError, match="frames"):
        Viewer(robot, frames=["no_such_frame"])
    with pytest.raises(InvalidInputError, match="source"):
        Viewer(object())
    with pytest.raises(InvalidInputError, match="options"):
        Viewer(ClosedChain.example("five-bar"), strut_model="lumped")
    assert _our_servers() == before
    with Viewer(robot) as viewer:
        assert _our_servers() == before | {viewer.server_proc.pid}  # the pattern sees it
    assert _our_servers() == before


def test_the_itd_replay_rebuilds_the_mechanism_around_the_magnified_tool(robot, itd_run):
    """The ITD's result has no configurations: each frame is the chain's closed-loop IK of the
    magnified tool pose under the recorded base pose; the shown tool is exactly
    target + 20 · deviation (position and rotation), the base where it was, the loops closed."""
    res, magnify = itd_run, 20.0
    chain = robot.chain()
    with Viewer(robot) as viewer:
        idx, qs = viewer.replay_configurations(res, speed=0.5, fps=30, magnify=magnify)
        assert viewer.root_name == "itd2" and set(viewer.frames) == {"base", "tool", "drill_tip"}
        _, qs_true = viewer.replay_configurations(res, speed=0.5, fps=30)
    assert len(idx) == 7 and np.ptp(res.tool_error[idx, 0]) > 1e-6  # the tool moves
    for k, q, q_true in zip(idx, qs, qs_true, strict=True):
        desired, actual = res.tool_desired[k], res.tool_in_world[k]
        shown = chain.tool_pose(q)
        np.testing.assert_allclose(
            shown[:3, 3], desired[:3, 3] + magnify * (actual[:3, 3] - desired[:3, 3]), atol=1e-11
        )
        rot = pin.log3(shown[:3, :3] @ desired[:3, :3].T)
        np.testing.assert_allclose(
            rot, magnify * pin.log3(actual[:3, :3] @ desired[:3, :3].T), atol=1e-10
        )
        base = pin.XYZQUATToSE3(q[chain.root_q]).homogeneous
        np.testing.assert_allclose(base, res.base_in_world[k], atol=1e-12)
        assert np.abs(chain.closure_residual(q)).max() < 1e-10
        np.testing.assert_allclose(chain.tool_pose(q_true), actual, atol=1e-11)


def _five_bar_run():
    """The five-bar example and 50 ms of its tool shaken 3 mm at 8 Hz along x about home."""
    chain = ClosedChain.example("five-bar")
    run = simulate(
        chain,
        None,
        motion.sine("x", 0.003, 8.0, center=chain.workspace.home),
        duration=0.05,
        plant=PlantConfig(step=1e-3),
    )
    return chain, run


def test_a_generic_run_replays_its_own_configurations_and_draws_the_loops():
    """A five-bar's run: unmagnified, the frames are the run's own q; magnified 5x, the tool's
    task components (x, z) sit at target + 5 · deviation. The loop marker sits on both
    closure anchors; a force arrow runs along its motor's axis with length |F| · scale."""
    chain, run = _five_bar_run()
    axes = list(chain.task_axes)
    with Viewer(chain) as viewer:
        idx, qs = viewer.replay_configurations(run, speed=0.25, fps=30)
        np.testing.assert_array_equal(qs, run.q[idx])
        idx5, qs5 = viewer.replay_configurations(run, speed=0.25, fps=30, magnify=5.0)
        data = chain.model.createData()
        pin.framesForwardKinematics(chain.model, data, run.q[-1])
        markers = viewer.marker_poses(data)
        arrows = viewer.arrow_poses(data, run.force[-1], 0.5)
    deviation = run.tool_in_world[idx5, :3, 3] - run.tool_target[idx5, :3, 3]
    assert np.abs(deviation[:, axes[0]]).max() > 1e-6  # something to magnify
    for k, q in zip(idx5, qs5, strict=True):
        want = run.tool_target[k, :3, 3] + 5.0 * (
            run.tool_in_world[k, :3, 3] - run.tool_target[k, :3, 3]
        )
        np.testing.assert_allclose(chain.tool_pose(q)[axes[0], 3], want[axes[0]], atol=1e-11)
    (loop,) = chain.clm.loops
    marker = markers[f"{viewer.root_name}/loops/{loop.name}"][:3, 3]
    np.testing.assert_allclose(marker, data.oMf[loop.frame2].translation, atol=1e-10)
    for name, force in zip(chain.actuated, run.force[-1], strict=True):
        pose, placement = arrows[f"forces/{name}"], data.oMi[chain.model.getJointId(name)]
        along = pose[:3, 1]  # the cylinder's axis, scaled by its length
        np.testing.assert_allclose(np.linalg.norm(along), abs(force) * 0.5, rtol=1e-12)
        np.testing.assert_allclose(
            np.cross(along, placement.rotation[:, 1]), 0.0, atol=1e-12
        )  # the motors turn about their y axis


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


def test_the_server_dies_with_its_parent(tmp_path):
    """Issue 26: a parent killed with SIGKILL (no ``with``, no atexit) left the meshcat
    server serving on 127.0.0.1; its standard input closes then, and it exits."""
    import signal
    import sys
    import time

    code = (
        "import sys, time\nfrom itd_pin.viz import _start_server\n"
        "proc, url = _start_server()\nprint(proc.pid, flush=True)\ntime.sleep(600)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    server = int(parent.stdout.readline())
    assert _alive(server)
    parent.send_signal(signal.SIGKILL)
    parent.wait(timeout=10)
    deadline = time.monotonic() + 10
    while _alive(server) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = _alive(server)
    if alive:  # leave no server behind, whatever the outcome
        os.kill(server, signal.SIGKILL)
    assert not alive


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, exited and not yet reaped by init, does not)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_the_passive_directions_of_an_under_actuated_chain_are_shown():
    """Gepetto's 5bar_linkage (mobility 3, two motors): one passive direction. Each frame of
    its animation closes the loops (1e-9 m), holds the motors where they were (1e-12) and
    lies along the direction (its offset from the assembly is ``amplitude sin`` times the
    direction to second order); a fully actuated chain has none to show."""
    pytest.importorskip("meshcat")
    zoo = Path(__file__).resolve().parent / "data" / "example-parallel-robots"
    chain = ClosedChain.load(zoo / "5bar_linkage")
    moving, idle = chain.split_passive_directions()
    assert moving.shape[1] + idle.shape[1] == chain.mobility - chain.n_actuated == 1
    direction = np.hstack([moving, idle])[:, 0]
    with Viewer(chain) as viewer:
        labels, shown = viewer.passive_configurations(amplitude=0.05, frames=8)
        assert labels == ["moving 1"] if moving.shape[1] else ["idle 1"]
        assert shown.shape == (8, chain.nq)
        q0 = chain.q_reference
        for k, q in enumerate(shown):
            assert np.abs(chain.closure_residual(q)).max() <= 1e-9
            np.testing.assert_allclose(
                chain.actuator_positions(q), chain.actuator_positions(q0), atol=1e-12
            )
            offset = pin.difference(chain.model, q0, q)
            want = 0.05 * np.sin(2 * np.pi * k / 8) * direction
            assert np.abs(offset - want).max() <= 0.05**2, (k, offset, want)
        assert np.linalg.norm(pin.difference(chain.model, q0, shown[2])) > 0.045  # it moves
        assert viewer.animate_passive(seconds=0.2, fps=20) == labels
    with Viewer(ClosedChain.example("five-bar")) as viewer:
        with pytest.raises(InvalidInputError, match="fully actuated"):
            viewer.animate_passive()


def _recorded_pose(anim, path: str, frame: int) -> np.ndarray:
    """The (4, 4) pose an animation holds for node ``path`` at ``frame`` (meshcat stores a
    position and an x, y, z, w quaternion per key)."""
    (clip,) = [c for p, c in anim.clips.items() if p.lower() == path]
    pos, quat = clip.tracks["position"], clip.tracks["quaternion"]
    i = pos.frames.index(frame)
    x, y, z, w = quat.values[i]
    pose = np.eye(4)
    pose[:3, :3] = pin.Quaternion(w, x, y, z).toRotationMatrix()
    pose[:3, 3] = pos.values[i]
    return pose


def test_every_frame_of_an_animation_poses_the_visuals_at_its_configuration(monkeypatch):
    """The five-bar's replay and the passive animation of the five-bar with one motor: at every
    frame, each visual geometry sits where the forward kinematics of that frame's configuration
    puts it, and the loop marker on its closure anchor (1e-12 m, the quaternion round trip's
    rounding); the links move between frames, so a frame posed at the wrong q is seen."""
    pytest.importorskip("meshcat")
    import meshcat

    captured = []
    monkeypatch.setattr(
        meshcat.Visualizer, "set_animation", lambda self, anim, **kw: captured.append(anim)
    )
    chain, run = _five_bar_run()
    one_motor = ClosedChain(
        chain.clm, chain.actuated[:1], root=chain.root, q_guess=chain.q_reference,
        source=chain.source,
    )  # fmt: skip
    for c in (chain, one_motor):
        captured.clear()
        with Viewer(c) as viewer:
            if c is chain:
                _, qs = viewer.replay_configurations(run, speed=0.25, fps=30)
                assert viewer.animate(run, speed=0.25, fps=30) == len(qs)
            else:
                _, qs = viewer.passive_configurations(amplitude=0.05, frames=8)
                viewer.animate_passive(amplitude=0.05, seconds=8 / 20, fps=20)
            (anim,) = captured
            model, vmodel = viewer.model, viewer.visual_model
            data, vdata = model.createData(), vmodel.createData()
            nodes = {
                gid: viewer.vis[viewer.viz.getViewerNodeName(geom, pin.GeometryType.VISUAL)]
                for gid, geom in enumerate(vmodel.geometryObjects)
            }
            (loop,) = c.clm.loops
            marker = viewer.vis[f"{viewer.root_name}/loops/{loop.name}"].path.lower()
            moved = 0.0
            for frame, q in enumerate(qs):
                pin.framesForwardKinematics(model, data, q)
                pin.updateGeometryPlacements(model, data, vmodel, vdata)
                for gid, node in nodes.items():
                    got = _recorded_pose(anim, node.path.lower(), frame)
                    np.testing.assert_allclose(got, vdata.oMg[gid].homogeneous, atol=1e-12)
                    first = _recorded_pose(anim, node.path.lower(), 0)
                    moved = max(moved, np.abs(got - first).max())
                got = _recorded_pose(anim, marker, frame)[:3, 3]
                np.testing.assert_allclose(got, data.oMf[loop.frame1].translation, atol=1e-12)
            assert len(nodes) >= 4 and moved > 1e-4  # the links move: the check sees it
