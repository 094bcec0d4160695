"""Meshcat view of any closed chain through Pinocchio's ``MeshcatVisualizer``.

:class:`Viewer` shows a :class:`~itd_pin.model.chain.ClosedChain` (the visual
primitives of its own URDF, or its MJCF's geoms, as a ``pin.GeometryModel``),
its loop closures (a marker at each closure anchor), the world frame, chosen
frames as triads and the tool's target; it replays a simulation (a
:class:`~itd_pin.simulation.loop.SimulationResult` of the ITD II or any chain:
its configurations ``q``, or its tool and base poses) at real time
or slowed down, with the tool's deviation from its target magnified (the
mechanism reassembled around the magnified tool by the chain's closed-loop
inverse kinematics) and optional force arrows along the actuated joints'
axes; it shows an under-actuated chain moving along each of its passive (then idle)
directions, the actuators held (:meth:`Viewer.animate_passive`); it exports a
self-contained static HTML page (:meth:`Viewer.static_html`).

Nothing here names a robot. A robot layer hands the viewer an object with a
``chain(**options)`` method (the keyword arguments of :class:`Viewer` it does
not know go there) and, optionally, ``view_extras()`` returning a mapping with
``frames`` (names of frames drawn as triads), ``camera_target`` and
``camera_offset``: ``Viewer(Robot.itd2())`` shows the ITD II with its housing
(a URDF visual), the paper's frames and the drill tip.

The meshcat server (:mod:`itd_pin._meshcat_server`: meshcat's own, with its web
server bound to 127.0.0.1 as well as its ZMQ socket) listens on 127.0.0.1 only
and is stopped by :meth:`Viewer.close` (or the ``with`` statement): no stray
server process.
"""

from __future__ import annotations

import subprocess
import sys
import weakref
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol
from urllib.parse import urlparse

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import AssemblyError, InvalidInputError, ItdError
from itd_pin.model.chain import ClosedChain
from itd_pin.model.chain_mjcf import joint_axis, visual_geometry

if TYPE_CHECKING:
    from itd_pin.simulation.result import SimulationResult

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


class ViewSource(Protocol):
    """What a robot layer passes instead of a chain (``view_extras`` is optional)."""

    def chain(self, **options: Any) -> ClosedChain:  # pragma: no cover - a protocol
        """The robot as a closed chain."""

    def view_extras(self) -> dict:  # pragma: no cover - a protocol
        """``frames``, ``camera_target``, ``camera_offset`` (any of them)."""


def _start_server() -> tuple[subprocess.Popen, str]:
    """Start :mod:`itd_pin._meshcat_server` (every socket on 127.0.0.1); its process and ZMQ URL.

    Raises:
        ItdError: The server exited before saying where it listens.
    """
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "itd_pin._meshcat_server", "--exit-with-parent"],
        stdin=subprocess.PIPE,  # the server exits when it closes: when this process ends
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # Ctrl-C in a notebook cell does not take the server down
    )
    urls = {}
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8", "replace")
        if not line:
            status = proc.wait()
            raise ItdError(f"the meshcat server exited with status {status} before starting")
        key, _, value = line.strip().partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    proc.stdout.close()
    return proc, urls["zmq_url"]


def _stop(proc: subprocess.Popen | None) -> None:
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait(timeout=10)
    if proc is not None and proc.stdin is not None:
        proc.stdin.close()


@dataclass(frozen=True)
class Replay:
    """The frames of a run a viewer replays (rows = recorded instants).

    Attributes:
        time: (n,) [s].
        q: (n, nq) configurations, or ``None`` (then rebuilt from the tool poses).
        tool_in_world: (n, 4, 4) tool poses, or ``None``.
        tool_target: (n, 4, 4) desired tool poses, or ``None``.
        root_in_world: (n, 4, 4) hand-held root poses, or ``None`` (from ``q``, or fixed).
        forces: (n, n_a) actuator forces [N] or [N m], or ``None``.
    """

    time: np.ndarray
    q: np.ndarray | None = None
    tool_in_world: np.ndarray | None = None
    tool_target: np.ndarray | None = None
    root_in_world: np.ndarray | None = None
    forces: np.ndarray | None = None

    @classmethod
    def of(cls, result: SimulationResult | Replay) -> Replay:
        """The frames of a :class:`~itd_pin.simulation.loop.SimulationResult` (or anything
        with its fields: ``time``, and ``q`` or ``tool_in_world``; optionally
        ``tool_desired``, ``base_in_world``, ``force``).

        Raises:
            InvalidInputError: No ``time``, or neither configurations nor tool poses.
        """
        if isinstance(result, Replay):
            return result

        def field(name):
            value = getattr(result, name, None)
            return None if value is None else np.asarray(value, dtype=float)

        time = field("time")
        replay = cls(
            time=time,
            q=field("q"),
            tool_in_world=field("tool_in_world"),
            tool_target=field("tool_desired"),
            root_in_world=field("base_in_world"),
            forces=field("force"),
        )
        if time is None or time.ndim != 1 or time.size < 1:
            raise InvalidInputError("result", "expected a simulation result with a time series")
        if replay.q is None and replay.tool_in_world is None:
            raise InvalidInputError(
                "result", "expected configurations (q) or tool poses (tool_in_world) to replay"
            )
        return replay


class Viewer:
    """A meshcat scene of a closed chain.

    Args:
        source: A :class:`~itd_pin.model.chain.ClosedChain`, or a robot object with a
            ``chain(**options)`` method (and optionally ``view_extras()``; see the module).
        camera_target: (3,) [m] point the camera looks at, world frame (default: the robot
            layer's, else the tool at the reference assembly).
        camera_offset: (3,) [m] camera position relative to the target, world frame
            (default: the robot layer's, else scaled to the robot's size).
        frames: Names of frames drawn as triads (default: the robot layer's, else none).
        **options: Passed to ``source.chain`` (e.g. the ITD's ``strut_model``).

    Raises:
        InvalidInputError: Not a chain or a robot, an unknown frame, or a bad option.
        ItdError: The server would not bind to a loopback address.
    """

    def __init__(
        self,
        source: ClosedChain | ViewSource,
        camera_target: np.ndarray | None = None,
        camera_offset: np.ndarray | None = None,
        frames: Iterable[str] | None = None,
        **options: Any,
    ) -> None:
        self.vis = None
        self.server_proc = None
        if isinstance(source, ClosedChain):
            if options:
                raise InvalidInputError(
                    "options", f"a ClosedChain takes no chain options, got {sorted(options)}"
                )
            chain, extras = source, {}
        elif callable(getattr(source, "chain", None)):
            chain = source.chain(**options)
            extras = dict(source.view_extras()) if hasattr(source, "view_extras") else {}
        else:
            raise InvalidInputError(
                "source", f"expected a ClosedChain or a robot with chain(), got {type(source)}"
            )
        self.chain = chain
        self.model = chain.model
        self.data = self.model.createData()
        q = chain.q_reference
        pin.framesForwardKinematics(self.model, self.data, q)
        points = np.array([f.translation for f in self.data.oMf])
        self.size = float(np.ptp(points, axis=0).max()) or 0.1  # [m] the robot's extent
        frames = extras.get("frames", ()) if frames is None else frames
        self.frames = {}
        for name in frames:
            if not self.model.existFrame(name):
                raise InvalidInputError("frames", f"{chain.source}: no frame {name!r}")
            self.frames[name] = self.model.getFrameId(name)
        if camera_target is None:
            camera_target = extras.get("camera_target")
        if camera_target is None:
            has_tool = chain.tool_frame is not None
            camera_target = chain.tool_pose(q)[:3, 3] if has_tool else points.mean(axis=0)
        if camera_offset is None:
            camera_offset = extras.get("camera_offset")
        if camera_offset is None:
            camera_offset = np.array([1.2, -1.5, 0.8]) * self.size
        self.visual_model = visual_geometry(chain)
        self.collision_model = visual_geometry(chain, pin.GeometryType.COLLISION)
        self._open(self.model.name or "chain", camera_target, camera_offset, q)

    def _open(self, root_name, target, offset, q) -> None:
        """Start the loopback server, load the scene, point the camera, show ``q``;
        no stray server if any of it fails."""
        import meshcat

        self.server_proc, zmq_url = _start_server()
        self._finalizer = weakref.finalize(self, _stop, self.server_proc)
        try:
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
            host = urlparse(self.vis.url()).hostname
            if host not in LOOPBACK_HOSTS:
                raise ItdError(f"meshcat server bound to {host!r}, not to a loopback address")
            from pinocchio.visualize import MeshcatVisualizer

            self.root_name = root_name
            self.viz = MeshcatVisualizer(self.model, self.collision_model, self.visual_model)
            self.viz.initViewer(viewer=self.vis)
            self.viz.loadViewerModel(rootNodeName=root_name)
            self._add_markers()
            self.set_camera(target, np.asarray(offset, dtype=float))
            self.show(q)
        except BaseException:
            self.close()  # no stray server when the scene cannot be built
            raise

    # --------------------------------------------------------------- scene
    def _add_markers(self) -> None:
        import meshcat.geometry as g

        s = self.size
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)
        self.vis["world_frame"].set_object(g.triad(scale=0.15 * s))
        self.vis["tool_target"].set_object(
            g.Sphere(0.02 * s), g.MeshLambertMaterial(color=0x22AA22, opacity=0.6, transparent=True)
        )
        for name in self.frames:
            self.vis[f"{self.root_name}/frames/{name}"].set_object(g.triad(scale=0.12 * s))
        for loop in self.chain.clm.loops:
            self.vis[f"{self.root_name}/loops/{loop.name}"].set_object(
                g.Sphere(0.012 * s), g.MeshLambertMaterial(color=0x2255CC)
            )

    def marker_poses(self, data: pin.Data) -> dict[str, np.ndarray]:
        """Poses of the frame triads and closure markers at the kinematics in ``data``."""
        pin.updateFramePlacements(self.model, data)
        poses = {
            f"{self.root_name}/frames/{name}": data.oMf[fid].homogeneous
            for name, fid in self.frames.items()
        }
        for loop in self.chain.clm.loops:
            pose = np.eye(4)
            pose[:3, 3] = data.oMf[loop.frame1].translation
            poses[f"{self.root_name}/loops/{loop.name}"] = pose
        return poses

    def set_camera(self, target: np.ndarray, offset: np.ndarray) -> None:
        """Point the default camera at ``target`` [m] from ``target + offset`` (world, z up)."""
        import meshcat.transformations as tf

        target = np.asarray(target, dtype=float)
        offset = np.asarray(offset, dtype=float)
        self.vis["/Cameras/default"].set_transform(tf.translation_matrix(target))
        # meshcat's camera frame is y-up: (x, y, z)_world -> (x, z, -y)
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )

    def display(self, q: np.ndarray, tool_target: np.ndarray | None = None) -> None:
        """Show configuration ``q`` (nq,); optionally move the target marker to a (4, 4) pose."""
        self.q = np.asarray(q, dtype=float)
        if self.q.shape != (self.model.nq,) or not np.all(np.isfinite(self.q)):
            raise InvalidInputError("q", f"expected {self.model.nq} finite numbers")
        self.viz.display(self.q)
        for name, pose in self.marker_poses(self.viz.data).items():
            self.vis[name].set_transform(pose)
        if tool_target is not None:
            self.vis["tool_target"].set_transform(np.asarray(tool_target, dtype=float))

    def show(self, q: np.ndarray | None = None) -> None:
        """Show ``q`` (default: the reference assembly), the tool target on the tool."""
        q = self.chain.q_reference if q is None else q
        has_tool = self.chain.tool_frame is not None
        self.display(q, self.chain.tool_pose(q) if has_tool else None)

    def show_state(
        self, tool_in_world: np.ndarray, base_in_world: np.ndarray | None = None
    ) -> np.ndarray:
        """Show the chain with its tool (and hand-held root) at world poses; returns ``q``
        (closed-loop inverse kinematics of the chain).

        Raises:
            AssemblyError: The pose is out of reach.
        """
        q = self._configuration(np.asarray(tool_in_world, dtype=float), base_in_world, None)
        self.display(q, tool_in_world)
        return q

    def _configuration(self, tool_in_world, root_in_world, q_guess) -> np.ndarray:
        root = np.eye(4) if root_in_world is None else np.asarray(root_in_world, dtype=float)
        held = root_in_world if self.chain.root == "free" else None
        return self.chain.inverse_kinematics(
            np.linalg.inv(root) @ tool_in_world, q_guess=q_guess, root_in_world=held
        )

    # ------------------------------------------------------------ animation
    def animate(
        self,
        result: SimulationResult | Replay,
        speed: float = 1.0,
        fps: float = 30.0,
        magnify: float = 1.0,
        forces: bool = False,
        force_scale: float = 0.01,
    ) -> int:
        """Load a run as a meshcat animation (played in the browser, kept in the static HTML).

        Args:
            result: A simulation result (see :meth:`Replay.of`) or a :class:`Replay`.
            speed: Playback speed (1 = real time, 0.1 = ten times slower).
            fps: Frames per second of the browser animation (30–60 is what a browser shows).
            magnify: The tool is shown at ``target + magnify · deviation`` (the task
                components, position and rotation), the mechanism reassembled around it;
                needs the tool poses and targets.
            forces: Draw an arrow per actuator along its joint axis, ``force_scale`` [m/N]
                (or [m/(N m)] for a revolute actuator); needs the forces.

        Returns:
            The number of frames.

        Raises:
            InvalidInputError: Bad settings, or the run lacks what they need.
        """
        import meshcat.animation as ma
        import meshcat.geometry as g

        if not force_scale > 0:
            raise InvalidInputError("force_scale", f"must be > 0 m/N, got {force_scale}")
        run = Replay.of(result)
        if forces and run.forces is None:
            raise InvalidInputError("forces", "the run has no actuator forces to draw")
        idx, configurations = self.replay_configurations(run, speed, fps, magnify)
        anim = ma.Animation(default_framerate=fps)
        data = self.model.createData()
        vdata = self.visual_model.createData()
        if forces:
            for name in self.chain.actuated:
                self.vis[f"forces/{name}"].set_object(
                    g.Cylinder(1.0, 0.007 * self.size), g.MeshLambertMaterial(color=0xCC2222)
                )
        for frame, (k, q) in enumerate(zip(idx, configurations, strict=True)):
            with anim.at_frame(self.vis, frame) as f:
                self._pose_frame(f, data, vdata, q)
                if run.tool_target is not None:
                    f["tool_target"].set_transform(run.tool_target[k])
                if forces:
                    for name, pose in self.arrow_poses(data, run.forces[k], force_scale).items():
                        f[name].set_transform(pose)
        self.vis.set_animation(anim, play=True, repetitions=0)
        return len(idx)

    def replay_configurations(
        self,
        result: SimulationResult | Replay,
        speed: float = 1.0,
        fps: float = 30.0,
        magnify: float = 1.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The frames :meth:`animate` shows: the rows of the run sampled at ``fps · speed``
        per simulated second and the configuration shown at each, (m,) and (m, nq).

        The run's own ``q`` when it has them and ``magnify`` is 1; otherwise the chain's
        closed-loop inverse kinematics of the (magnified) tool pose, the root where the run
        had it, each frame started from the previous one.
        """
        if not (speed > 0 and 1.0 <= fps <= 120.0 and magnify > 0):
            raise InvalidInputError(
                "speed/fps/magnify",
                f"need speed > 0, 1 <= fps <= 120, magnify > 0; got {speed}, {fps}, {magnify}",
            )
        run = Replay.of(result)
        rebuild = run.q is None or magnify != 1.0
        if rebuild and (run.tool_in_world is None or run.tool_target is None):
            raise InvalidInputError(
                "magnify", "a magnified replay needs the run's tool poses and targets"
            )
        t = run.time
        n = max(2, int(np.floor((t[-1] - t[0]) * fps / speed)) + 1)
        idx = np.searchsorted(t, np.linspace(t[0], t[-1], n)).clip(0, t.size - 1)
        if not rebuild:
            return idx, run.q[idx]
        shown, q = [], None
        for k in idx:
            q = self._magnified(run, k, magnify, q if run.q is None else run.q[k])
            shown.append(q)
        return idx, np.array(shown)

    def _magnified(self, run: Replay, k: int, magnify: float, q_guess) -> np.ndarray:
        desired, actual = run.tool_target[k], run.tool_in_world[k]
        shown = desired.copy()
        shown[:3, 3] = desired[:3, 3] + magnify * (actual[:3, 3] - desired[:3, 3])
        rot_err = pin.log3(actual[:3, :3] @ desired[:3, :3].T)
        shown[:3, :3] = pin.exp3(magnify * rot_err) @ desired[:3, :3]
        root = None
        if self.chain.root == "free":
            if run.root_in_world is not None:
                root = run.root_in_world[k]
            elif run.q is not None:
                root = pin.XYZQUATToSE3(run.q[k][self.chain.root_q]).homogeneous
        try:
            return self._configuration(shown, root, q_guess)
        except AssemblyError as exc:
            raise InvalidInputError(
                "magnify",
                f"the tool magnified {magnify:g}x is out of reach at t = {run.time[k]:.4g} s "
                f"(residual {exc.residual:.3g}); use a smaller magnification",
            ) from None

    def passive_configurations(
        self, q: np.ndarray | None = None, amplitude: float = 0.3, frames: int = 30
    ) -> tuple[list[str], np.ndarray]:
        """The frames of :meth:`animate_passive`: for each passive direction ``d`` of an
        under-actuated chain at ``q`` (default its reference assembly; the moving ones
        first, then the idle ones: the chain's ``split_passive_directions``), one period
        of ``q ⊕ amplitude sin(2π k / frames) d``, each frame projected back onto the
        closures with the actuators and the root held (the direction is tangent to them:
        the projection only removes the curvature's second-order gap).

        Args:
            q: (nq,) an assembled configuration.
            amplitude: [rad or m per unit of the orthonormal direction] > 0.
            frames: Frames per direction (>= 4).

        Returns:
            ``(labels, configurations)``: ``"moving 1"``, ..., ``"idle 1"``, ... one per
            direction, and (n_directions * frames, nq).

        Raises:
            InvalidInputError: Bad settings, or a chain with no passive direction (fully
                actuated).
        """
        from itd_pin.model import closures

        chain = self.chain
        if not (amplitude > 0 and np.isfinite(amplitude) and int(frames) >= 4):
            raise InvalidInputError(
                "amplitude/frames", f"need amplitude > 0 and frames >= 4, got {amplitude}, {frames}"
            )
        q = chain.q_reference if q is None else np.asarray(q, dtype=float)
        moving, idle = chain.split_passive_directions(q)
        if moving.shape[1] + idle.shape[1] == 0:
            raise InvalidInputError(
                "chain", f"{chain.source} is fully actuated: it has no passive direction to show"
            )
        labels = [f"moving {k + 1}" for k in range(moving.shape[1])]
        labels += [f"idle {k + 1}" for k in range(idle.shape[1])]
        data = self.model.createData()
        shown = []
        for d in np.hstack([moving, idle]).T:
            for k in range(int(frames)):
                step = amplitude * np.sin(2.0 * np.pi * k / int(frames)) * d
                start = pin.integrate(self.model, q, step)
                qk, _ = closures.project_with_residual(
                    chain.clm, data, start, chain.known_v, 1e-12, 50
                )
                shown.append(qk)
        return labels, np.array(shown)

    def animate_passive(
        self,
        q: np.ndarray | None = None,
        amplitude: float = 0.3,
        seconds: float = 2.0,
        fps: float = 30.0,
    ) -> list[str]:
        """Load an animation of an under-actuated chain moving along each of its passive
        directions in turn (:meth:`passive_configurations`; ``seconds`` per direction),
        the actuators held; returns the directions' labels (moving, then idle).

        Raises:
            InvalidInputError: Bad settings, or a fully actuated chain.
        """
        import meshcat.animation as ma

        if not (seconds > 0 and 1.0 <= fps <= 120.0):
            raise InvalidInputError(
                "seconds/fps", f"need seconds > 0 and 1 <= fps <= 120, got {seconds}, {fps}"
            )
        frames = max(4, round(seconds * fps))
        labels, configurations = self.passive_configurations(q, amplitude, frames)
        anim = ma.Animation(default_framerate=fps)
        data = self.model.createData()
        vdata = self.visual_model.createData()
        for frame, qk in enumerate(configurations):
            with anim.at_frame(self.vis, frame) as f:
                self._pose_frame(f, data, vdata, qk)
        self.vis.set_animation(anim, play=True, repetitions=0)
        return labels

    def _pose_frame(self, f, data: pin.Data, vdata: pin.GeometryData, q: np.ndarray) -> None:
        """Pose every visual geometry and marker of one animation frame ``f`` (a meshcat
        ``AnimationFrameVisualizer``) at configuration ``q``; ``data``/``vdata`` hold the
        kinematics afterwards (the caller's further poses read them)."""
        pin.forwardKinematics(self.model, data, q)
        pin.updateGeometryPlacements(self.model, data, self.visual_model, vdata)
        for gid, geom in enumerate(self.visual_model.geometryObjects):
            name = self.viz.getViewerNodeName(geom, pin.GeometryType.VISUAL)
            f[name].set_transform(vdata.oMg[gid].homogeneous)
        for name, pose in self.marker_poses(data).items():
            f[name].set_transform(pose)

    def arrow_poses(self, data: pin.Data, force: np.ndarray, scale: float) -> dict[str, np.ndarray]:
        """Poses of the force arrows (meshcat cylinders, unit length along their local y) at
        the kinematics in ``data``: along each actuated joint's axis from its origin, length
        ``|force| · scale`` [m], pointing the way the force acts."""
        poses = {}
        for name, value in zip(self.chain.actuated, force, strict=True):
            jid = self.model.getJointId(name)
            placement = data.oMi[jid]
            axis = placement.rotation @ joint_axis(self.model.joints[jid])[1]
            length = max(abs(float(value)) * scale, 1e-6)
            direction = np.sign(value) or 1.0
            # meshcat's cylinder runs along its local y: turn y onto the joint axis
            rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), axis).matrix()
            pose = np.eye(4)
            pose[:3, :3] = rot @ np.diag([1.0, length, 1.0])
            pose[:3, 3] = placement.translation + axis * direction * 0.5 * length
            poses[f"forces/{name}"] = pose
        return poses

    # --------------------------------------------------------------- output
    def url(self) -> str:
        """The viewer's URL (always on a loopback address)."""
        return self.vis.url()

    def static_html(self) -> str:
        """A self-contained HTML page of the current scene (and animation, if any)."""
        return self.vis.static_html()

    def close(self) -> None:
        """Stop the meshcat server process and release the connection."""
        _stop(self.server_proc)
        window = getattr(self.vis, "window", None)
        sock = getattr(window, "zmq_socket", None)
        if sock is not None:
            sock.close(linger=0)

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
