r"""A closed kinematic chain: any parallel robot, from a URDF with loops, an extended URDF or MJCF.

:class:`ClosedChain` wraps a Pinocchio tree with its loop closures
(:class:`~itd_pin.model.loader.ClosedLoopModel`), names the actuated joints,
says whether the root is fixed in the world or hand-held (a free-flyer whose
motion is prescribed), and offers every step of the loop on top of Pinocchio:

* ``assemble``: closed-loop forward kinematics, actuator positions → full
  ``q`` (Gauss–Newton on the closures, actuators and root held);
* ``complete``: actuator rates and accelerations → full ``v, a`` satisfying
  :math:`J v = 0` and :math:`J a + \gamma = 0`;
* ``inverse_dynamics``: RNEA on the tree, then actuator, closure and root
  forces together (:func:`~itd_pin.dynamics.closed_loop.closed_loop_inverse_dynamics`);
* ``forward_dynamics``: Pinocchio's ``constraintDynamics`` with the closures
  (and a 6-D root constraint when the root's acceleration is prescribed);
* ``inverse_kinematics`` / ``tool_state``: the tool pose (and motion) →
  full ``(q, v, a)``, numerically with Pinocchio's frame Jacobians and the closures.

**Mobility** is :math:`n_{int} - \operatorname{rank} J` at the assembled
reference configuration, :math:`n_{int}` the tree's degrees of freedom with
the root held; it must equal the number of actuated joints, and the
closures must determine every passive coordinate once the actuators are held
(a planar loop closed by a 3-D constraint has a redundant row: ranks, not row
counts, are compared).

Frames and units follow ``docs/CONVENTIONS.md``: root and tool motions as
:class:`~itd_pin.state.BodyState` (world axes, classical accelerations);
``v``/``a`` in Pinocchio's convention (free-flyer twists in the body frame,
spatial accelerations).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, check_homogeneous
from itd_pin.description.examples import example_spec
from itd_pin.dynamics.closed_loop import closed_loop_inverse_dynamics
from itd_pin.dynamics.forces import ClosedLoopForces
from itd_pin.exceptions import (
    ActuationError,
    AssemblyError,
    ConvergenceError,
    InvalidInputError,
    UrdfLoopError,
)
from itd_pin.model import closures
from itd_pin.model.formats import detect_format
from itd_pin.model.loader import ClosedLoopModel, find_frame, load_closed_loop_model
from itd_pin.state import BodyState, local_motion

ROOTS = ("fixed", "free")
AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Task components: tool position (world axes) and rotation vector (world axes)."""
RANK_RTOL = 1e-9
"""Singular values below ``RANK_RTOL`` times the largest count as zero (rank, mobility)."""
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
FD_MU = 1e-10
"""Proximal regularisation of constraintDynamics: lets redundant closure rows through."""
FD_MAX_ITER = 50


def world_aligned(model: pin.Model, cm: pin.RigidConstraintModel) -> pin.RigidConstraintModel:
    """The same closure with its rows in world-aligned axes (``LOCAL_WORLD_ALIGNED``).

    constraintDynamics returns the same acceleration (to 1e-12 relative, tested in
    tests/test_constraint_frames.py) in less time than with the loader's ``LOCAL`` rows (the
    ITD II: ~8 % of a compiled plant step); the dynamics' constraint sets use it, the
    kinematics keep ``LOCAL``.
    """
    out = pin.RigidConstraintModel(
        cm.type, model, cm.joint1_id, cm.joint1_placement, cm.joint2_id, cm.joint2_placement, LWA
    )
    out.name = cm.name
    return out


def _rank(matrix: np.ndarray) -> int:
    if matrix.size == 0:
        return 0
    s = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(s > RANK_RTOL * max(s[0], 1e-300)))


@dataclass(frozen=True)
class Workspace:
    """A box of tool poses about a home pose, for checks and examples.

    ``tool_in_root = home · (t, Rz(yaw) Ry(pitch) Rx(roll))`` with ``t`` added in
    root axes, each component within ``±half_range`` (see docs/CONVENTIONS.md).

    Attributes:
        home: (4, 4) ``tool_in_root`` at the centre.
        half_range: (6,) [m, m, m, rad, rad, rad] half-widths for x y z roll pitch yaw;
            zero for the components the chain cannot move.
    """

    home: np.ndarray
    half_range: np.ndarray

    def __post_init__(self) -> None:
        home = as_float_array(self.home, "home", (4, 4))
        check_homogeneous(home, "home")
        half = as_float_array(self.half_range, "half_range", (6,))
        if np.any(half < 0):
            raise InvalidInputError("half_range", f"half-widths must be >= 0, got {half}")
        object.__setattr__(self, "home", home)
        object.__setattr__(self, "half_range", half)

    def sample(self, n: int, seed: int = 0) -> np.ndarray:
        """(n, 4, 4) tool poses, uniform in the box, seeded."""
        unit = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(int(n), 6))
        out = np.empty((len(unit), 4, 4))
        for k, u in enumerate(unit * self.half_range):
            out[k] = np.eye(4)
            out[k, :3, :3] = self.home[:3, :3] @ pin.rpy.rpyToMatrix(u[3], u[4], u[5])
            out[k, :3, 3] = self.home[:3, 3] + u[:3]
        return out


NO_LIMIT = 1e300
"""A URDF/Pinocchio limit at or above this magnitude (Pinocchio's default is the largest
double), or an effort or velocity limit <= 0 (URDF's "unset"), counts as no limit (inf)."""


@dataclass(frozen=True, eq=False)
class ActuatorLimits:
    """What the actuators can do, in actuator order; ``inf`` where there is no limit.

    Units per actuator: [N] and [m/s] and [m] for a prismatic joint, [N m] and [rad/s]
    and [rad] for a revolute one.

    Attributes:
        force: (n_a,) peak force or torque (> 0).
        velocity: (n_a,) peak joint speed (> 0).
        position: (n_a, 2) lower and upper joint position (lower <= upper).
    """

    force: np.ndarray
    velocity: np.ndarray
    position: np.ndarray

    def __post_init__(self) -> None:
        force = np.array(self.force, dtype=float).reshape(-1)
        n = force.size
        velocity = np.array(self.velocity, dtype=float).reshape(-1)
        if velocity.size != n:
            raise InvalidInputError("velocity", f"expected {n} limits, got {velocity.size}")
        position = np.array(self.position, dtype=float)
        if position.shape != (n, 2) or np.isnan(position).any():
            raise InvalidInputError(
                "position", f"expected ({n}, 2) lower/upper limits, got shape {position.shape}"
            )
        for name, arr in (("force", force), ("velocity", velocity)):
            if np.isnan(arr).any() or np.any(arr <= 0):
                raise InvalidInputError(name, f"limits must be > 0 (inf: none), got {arr}")
        if np.any(position[:, 0] > position[:, 1]):
            raise InvalidInputError("position", f"lower limit above upper: {position.tolist()}")
        object.__setattr__(self, "force", force)
        object.__setattr__(self, "velocity", velocity)
        object.__setattr__(self, "position", position)

    @classmethod
    def from_model(cls, model: pin.Model, joint_names: Sequence[str]) -> ActuatorLimits:
        """The limits Pinocchio read from the description (URDF ``<limit effort velocity
        lower upper>``, MJCF ranges) for one-DOF joints; unset ones are ``inf``."""
        force, velocity, position = [], [], []
        for name in joint_names:
            joint = model.joints[model.getJointId(name)]
            f, w = model.effortLimit[joint.idx_v], model.velocityLimit[joint.idx_v]
            force.append(f if 0 < f < NO_LIMIT else np.inf)
            velocity.append(w if 0 < w < NO_LIMIT else np.inf)
            lo, hi = -np.inf, np.inf
            if joint.nq == 1:  # an unbounded revolute (cos, sin) has no position limit
                lo = model.lowerPositionLimit[joint.idx_q]
                hi = model.upperPositionLimit[joint.idx_q]
                lo = lo if lo > -NO_LIMIT else -np.inf
                hi = hi if hi < NO_LIMIT else np.inf
            position.append((lo, hi))
        return cls(np.array(force), np.array(velocity), np.array(position).reshape(-1, 2))


class ClosedChain:
    """A closed kinematic chain with named actuators on a fixed or hand-held root.

    Prefer the constructors :meth:`from_urdf`, :meth:`from_extended_urdf`,
    :meth:`from_mjcf`, :meth:`load` (any of the three by path) and :meth:`example`.

    Args:
        clm: The tree model and its loop closures.
        actuated: Names of the actuated joints (one degree of freedom each), in the
            order of the actuator vector.
        root: ``"fixed"`` (root link fixed in the world) or ``"free"`` (``clm`` has a
            free-flyer root joint whose motion is prescribed: a hand-held base).
        tool: Name of the frame whose pose :meth:`inverse_kinematics` targets
            (``None``: no tool; IK unavailable).
        task_axes: Tool components the actuators control, from :data:`AXES`
            (default: all six when the mobility is 6, the position when it is 3).
        q_guess: (nq,) a configuration near the reference assembly (default: the
            neutral configuration), projected onto the closures.
        source: Where the chain came from (a path), for messages.
        workspace: Optional :class:`Workspace` of the tool in the root.
        limits: :class:`ActuatorLimits` (default: the description's joint limits,
            :meth:`ActuatorLimits.from_model`).
        owner: The higher-level object this chain belongs to (e.g. the ITD II's
            ``Robot``), or ``None``; kept for callers that built the chain from it.

    Raises:
        InvalidInputError: Unknown or multi-DOF actuated joint, bad root or tool.
        ActuationError: Under- or over-actuated (the message gives the mobility found and
            the number of actuators), or actuators that leave passive coordinates free.
        AssemblyError: The reference configuration cannot be closed.
    """

    def __init__(
        self,
        clm: ClosedLoopModel,
        actuated: Sequence[str],
        root: str = "fixed",
        tool: str | None = None,
        task_axes: Sequence[str] | None = None,
        q_guess=None,
        source: str = "<model>",
        workspace: Workspace | None = None,
        limits: ActuatorLimits | None = None,
        owner=None,
    ) -> None:
        if root not in ROOTS:
            raise InvalidInputError("root", f"expected one of {ROOTS}, got {root!r}")
        self.clm = clm
        self.source = str(source)
        self.root = root
        self.workspace = workspace
        self.owner = owner
        model = clm.model
        self.data = model.createData()
        if root == "free":
            first = model.joints[1] if model.njoints > 1 else None
            if first is None or first.shortname() != "JointModelFreeFlyer":
                raise InvalidInputError(
                    "root", f"{source}: root='free' needs a free-flyer root joint in the model"
                )
            self._root_joint_id = 1
            self.root_frame = next(
                i
                for i, f in enumerate(model.frames)
                if f.parentJoint == 1 and f.type == pin.FrameType.BODY
            )
            self.root_v = np.arange(first.idx_v, first.idx_v + 6)
            self.root_q = slice(first.idx_q, first.idx_q + 7)
        else:
            self.root_frame = None
            self.root_v = np.zeros(0, dtype=int)
            self.root_q = slice(0, 0)
        self.actuated = tuple(str(a) for a in actuated)
        self._set_actuators(model)
        self.tool = tool
        self.tool_frame = None
        if tool is not None:
            self.tool_frame = find_frame(model, tool)
            if self.tool_frame is None:
                raise InvalidInputError(
                    "tool", f"{source}: no frame {tool!r}; links: {self._link_names()}"
                )
        q0 = (
            pin.neutral(model)
            if q_guess is None
            else as_float_array(q_guess, "q_guess", (model.nq,))
        )
        try:
            self.q_reference, _ = closures._project(clm, self.data, q0, self.root_v, 1e-12, 200)
        except ConvergenceError as exc:
            raise AssemblyError(
                f"{source}: the loops do not close from the reference configuration; pass "
                "q_guess near an assembly",
                exc.residual,
                exc.iterations,
            ) from None
        self._check_mobility()
        self.task_axes = self._task_axes(task_axes)
        self.limits = ActuatorLimits.from_model(model, self.actuated) if limits is None else limits
        if not isinstance(self.limits, ActuatorLimits) or self.limits.force.size != len(
            self.actuated
        ):
            raise InvalidInputError(
                "limits", f"expected ActuatorLimits for {len(self.actuated)} actuators"
            )

    # ------------------------------------------------------------ construction
    def _link_names(self) -> list[str]:
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def _set_actuators(self, model: pin.Model) -> None:
        if len(set(self.actuated)) != len(self.actuated):
            raise InvalidInputError("actuated", f"joint named twice in {list(self.actuated)}")
        v_idx, q_idx = [], []
        for name in self.actuated:
            if not model.existJointName(name):
                raise InvalidInputError(
                    "actuated",
                    f"{self.source}: no joint {name!r}; joints: {list(model.names)[1:]}",
                )
            joint = model.joints[model.getJointId(name)]
            if joint.nv != 1:
                raise InvalidInputError(
                    "actuated",
                    f"{self.source}: joint {name!r} has {joint.nv} degrees of freedom; an "
                    "actuated joint must have one (revolute or prismatic)",
                )
            if self.root_v.size and joint.idx_v in self.root_v:
                raise InvalidInputError("actuated", f"joint {name!r} is the free root")
            v_idx.append(joint.idx_v)
            q_idx.append((joint.idx_q, joint.nq))
        self.actuated_v = np.array(v_idx, dtype=int)
        self._actuated_q = q_idx
        # q indices of the actuators when each has one coordinate (else None: use
        # actuator_positions, which reads an unbounded revolute's (cos, sin))
        self.actuated_q = (
            np.array([iq for iq, nq in q_idx], dtype=int)
            if all(nq == 1 for _, nq in q_idx)
            else None
        )
        internal = np.setdiff1d(np.arange(model.nv), self.root_v)
        self.passive_v = np.setdiff1d(internal, self.actuated_v)
        self.known_v = np.r_[self.root_v, self.actuated_v].astype(int)

    def _check_mobility(self) -> None:
        jac = closures.closure_jacobian(self.clm, self.data, self.q_reference)
        internal = np.setdiff1d(np.arange(self.nv), self.root_v)
        self.closure_rank = _rank(jac[:, internal])
        self.mobility = int(internal.size - self.closure_rank)
        n_a = len(self.actuated)
        if self.mobility != n_a:
            kind = "under" if n_a < self.mobility else "over"
            raise ActuationError(
                f"{self.source}: {kind}-actuated: the chain has mobility {self.mobility} "
                f"(rank of the closure Jacobian {self.closure_rank} at the assembled "
                f"configuration, {internal.size} joint coordinates with the root held) but "
                f"{n_a} actuated joints were given: {list(self.actuated)}",
                self.mobility,
                n_a,
            )
        passive_rank = _rank(jac[:, self.passive_v])
        if passive_rank != self.passive_v.size:
            raise ActuationError(
                f"{self.source}: holding the actuated joints {list(self.actuated)} leaves "
                f"{self.passive_v.size - passive_rank} passive coordinate(s) free (the "
                "closures do not determine them): actuate other joints",
                self.mobility,
                n_a,
            )

    def _task_axes(self, task_axes) -> tuple[int, ...]:
        if task_axes is None:
            if self.mobility == 6:
                return tuple(range(6))
            if self.mobility == 3:
                return (0, 1, 2)
            return ()
        names = list(task_axes)
        bad = [a for a in names if a not in AXES]
        if bad or len(set(names)) != len(names):
            raise InvalidInputError(
                "task_axes", f"expected distinct names from {AXES}, got {names}"
            )
        if len(names) != self.mobility:
            raise InvalidInputError(
                "task_axes",
                f"{len(names)} task components {names} for a chain of mobility {self.mobility}",
            )
        return tuple(AXES.index(a) for a in names)

    @staticmethod
    def _root_joint(root: str) -> str | None:
        if root not in ROOTS:
            raise InvalidInputError("root", f"expected one of {ROOTS}, got {root!r}")
        return "free_flyer" if root == "free" else None

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        actuated: Sequence[str],
        root: str = "fixed",
        tool: str | None = None,
        **kwargs,
    ) -> ClosedChain:
        """A chain from a URDF with ``<loop>`` elements (docs/LOOPS.md), path or XML text.

        Args:
            path: ``.urdf`` file or URDF XML text.
            actuated: Actuated joint names.
            root: ``"fixed"`` or ``"free"`` (hand-held: a free-flyer is added at the root link).
            tool: Frame targeted by inverse kinematics.
            **kwargs: ``task_axes``, ``q_guess``, ``workspace`` (see :class:`ClosedChain`).

        Raises:
            UrdfLoopError: A ``<loop>`` names a missing link or is malformed (names the file).
        """
        source = kwargs.pop("source", None) or (
            str(path)
            if isinstance(path, os.PathLike) or "<robot" not in str(path)
            else "<urdf string>"
        )
        try:
            clm = load_closed_loop_model(path, root_joint=cls._root_joint(root))
        except UrdfLoopError as exc:
            raise UrdfLoopError(f"{source}: {exc}") from None
        except (RuntimeError, ValueError) as exc:  # Pinocchio's URDF parser
            if isinstance(exc, InvalidInputError):
                raise
            raise UrdfLoopError(f"{source}: Pinocchio cannot read this URDF ({exc})") from None
        return cls(clm, actuated, root, tool, source=source, **kwargs)

    @classmethod
    def from_extended_urdf(
        cls,
        path: str | os.PathLike,
        actuated: Sequence[str] | None = None,
        root: str = "fixed",
        tool: str | None = None,
        **kwargs,
    ) -> ClosedChain:
        """A chain from an extended-URDF folder (``robot.urdf`` + ``robot.yaml``, Gepetto's
        convention; :mod:`itd_pin.model.extended_urdf`). ``actuated`` defaults to ``name_mot``."""
        from itd_pin.model.extended_urdf import load_extended_urdf

        clm, motors = load_extended_urdf(path, root_joint=cls._root_joint(root))
        actuated = cls._default_actuators(actuated, motors, path, "robot.yaml has no name_mot")
        return cls(clm, actuated, root, tool, source=str(path), **kwargs)

    @classmethod
    def from_mjcf(
        cls,
        path: str | os.PathLike,
        actuated: Sequence[str] | None = None,
        root: str = "fixed",
        tool: str | None = None,
        **kwargs,
    ) -> ClosedChain:
        """A chain from MJCF with ``<equality><connect>/<weld>`` (:mod:`itd_pin.model.mjcf_reader`).
        ``actuated`` defaults to the joints of the file's ``<actuator>`` elements."""
        from itd_pin.model.mjcf_reader import load_mjcf

        clm, motors = load_mjcf(path, root_joint=cls._root_joint(root))
        actuated = cls._default_actuators(actuated, motors, path, "no <actuator> with a joint")
        return cls(clm, actuated, root, tool, source=str(path), **kwargs)

    @staticmethod
    def _default_actuators(actuated, motors, path, missing: str):
        """``actuated`` as given, else the file's own motor joints."""
        if actuated is not None:
            return actuated
        if not motors:
            raise InvalidInputError("actuated", f"{path}: {missing}; give the actuated joints")
        return motors

    @classmethod
    def load(cls, path: str | os.PathLike, actuated=None, root: str = "fixed", **kwargs):
        """A chain from a file or folder of any registered format
        (:mod:`itd_pin.model.formats`): shipped, a folder or ``.yaml`` (extended URDF), an
        MJCF ``.xml`` (``<mujoco>``), a ``.urdf`` (with ``<loop>``; ``actuated`` required).

        Raises:
            InvalidInputError: No such path, a file of no registered format, or a URDF
                without ``actuated``.
        """
        fmt, p = detect_format(path), Path(path)
        if fmt.needs_actuated and actuated is None:
            raise InvalidInputError(
                "actuated", f"{p}: {fmt.description} needs the actuated joint names"
            )
        load = getattr(cls, fmt.load) if isinstance(fmt.load, str) else fmt.load
        return load(p, actuated, root, **kwargs)

    @classmethod
    def example(cls, name: str) -> ClosedChain:
        """A shipped example robot by name (:data:`itd_pin.description.examples.EXAMPLES`),
        with its workspace.

        Raises:
            InvalidInputError: No example robot ``name``.
        """
        spec = example_spec(name)
        kwargs = {} if spec.task_axes is None else {"task_axes": spec.task_axes}
        return cls.from_urdf(
            spec.urdf,
            list(spec.actuated),
            spec.root,
            spec.tool,
            **kwargs,
            workspace=Workspace(spec.home, spec.half_range),
            source=f"example {name!r}",
        )

    # ------------------------------------------------------------- properties
    @property
    def model(self) -> pin.Model:
        """The Pinocchio tree model (with the loop anchor frames)."""
        return self.clm.model

    @property
    def constraint_models(self):
        """The loop closures as Pinocchio ``RigidConstraintModel`` s."""
        return self.clm.constraint_models

    @property
    def nq(self) -> int:
        """Configuration size of the tree."""
        return self.clm.model.nq

    @property
    def nv(self) -> int:
        """Velocity size of the tree."""
        return self.clm.model.nv

    @property
    def n_actuated(self) -> int:
        """Number of actuators."""
        return len(self.actuated)

    def __repr__(self) -> str:
        return (
            f"ClosedChain({self.source!r}, root={self.root!r}, nq={self.nq}, nv={self.nv}, "
            f"loops={len(self.clm.loops)}, mobility={self.mobility}, "
            f"actuated={list(self.actuated)})"
        )

    # ------------------------------------------------------------- kinematics
    def actuator_positions(self, q) -> np.ndarray:
        """(n_a,) actuated joint positions [m] or [rad] of a configuration."""
        q = as_float_array(q, "q", (self.nq,))
        out = np.empty(self.n_actuated)
        for k, (iq, nq) in enumerate(self._actuated_q):
            out[k] = q[iq] if nq == 1 else np.arctan2(q[iq + 1], q[iq])
        return out

    def _set_actuated(self, q: np.ndarray, q_actuated: np.ndarray) -> None:
        for (iq, nq), x in zip(self._actuated_q, q_actuated, strict=True):
            if nq == 1:
                q[iq] = x
            else:  # unbounded revolute: (cos, sin)
                q[iq], q[iq + 1] = np.cos(x), np.sin(x)

    def root_configuration(self, root_in_world) -> np.ndarray:
        """(7,) free-flyer coordinates of a root pose (4, 4)."""
        pose = as_float_array(root_in_world, "root_in_world", (4, 4))
        check_homogeneous(pose, "root_in_world")
        return pin.SE3ToXYZQUAT(pin.SE3(pose))

    def closure_residual(self, q) -> np.ndarray:
        """Stacked closure residuals (3 per spherical loop [m], 6 per fixed loop)."""
        return closures.closure_residual(self.clm, self.data, q)

    def closure_jacobian(self, q) -> np.ndarray:
        """(n_c, nv) closure Jacobian with respect to ``v``."""
        return closures.closure_jacobian(self.clm, self.data, q)

    def assemble(self, q_actuated, q_guess=None, root_in_world=None, tol: float = 1e-12):
        """Closed-loop forward kinematics: the full configuration for actuator positions.

        Args:
            q_actuated: (n_a,) actuated joint positions [m] or [rad].
            q_guess: (nq,) start (selects the assembly mode); default the reference.
            root_in_world: (4, 4) root pose for a hand-held root (identity if omitted).
            tol: Largest closure residual accepted [m].

        Returns:
            (nq,) configuration whose closures hold to ``tol``.

        Raises:
            AssemblyError: The loops cannot be closed (out of reach, singular); carries the
                residual reached. The chain is never returned open.
        """
        q_actuated = as_float_array(q_actuated, "q_actuated", (self.n_actuated,))
        q = (
            self.q_reference.copy()
            if q_guess is None
            else as_float_array(q_guess, "q_guess", (self.nq,)).copy()
        )
        self._set_actuated(q, q_actuated)
        if self.root == "free" and root_in_world is not None:
            q[self.root_q] = self.root_configuration(root_in_world)
        try:
            q, _ = closures._project(self.clm, self.data, q, self.known_v, tol, 100)
        except ConvergenceError as exc:
            raise AssemblyError(
                f"{self.source}: cannot close the loops at actuator positions "
                f"{np.array2string(q_actuated, precision=6)} (out of reach or singular)",
                exc.residual,
                exc.iterations,
                q_actuated,
            ) from None
        return q

    def root_motion(self, base: BodyState | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Root ``(q (7,), v (6,), a (6,))`` in Pinocchio's convention from a :class:`BodyState`."""
        if self.root != "free":
            raise InvalidInputError("base", "a fixed-root chain takes no base motion")
        if not isinstance(base, BodyState) or base.batched:
            raise InvalidInputError("base", "expected one unbatched BodyState")
        nu, acc = local_motion(base)
        return pin.SE3ToXYZQUAT(pin.SE3(base.pose)), nu.vector, acc.vector

    def _known_motion(self, base: BodyState | None, root_v=None, root_a=None):
        if base is not None:
            _, rv, ra = self.root_motion(base)
            return rv, ra
        n = self.root_v.size
        rv = np.zeros(n) if root_v is None else as_float_array(root_v, "root_v", (n,))
        ra = np.zeros(n) if root_a is None else as_float_array(root_a, "root_a", (n,))
        return rv, ra

    def complete(self, q, qd_actuated, qdd_actuated, base: BodyState | None = None):
        """Full ``v, a`` from the actuator rates: the passive ones from the closures.

        Args:
            q: (nq,) an assembled configuration.
            qd_actuated, qdd_actuated: (n_a,) actuator velocities and accelerations.
            base: The hand-held root's motion (world convention); ``None``: at rest.

        Returns:
            ``v`` (nv,), ``a`` (nv,) with ``J v = 0`` and ``J a + drift = 0``.

        Raises:
            SingularityError: The passive coordinates are not determined (singular configuration).
        """
        q = as_float_array(q, "q", (self.nq,))
        qd = as_float_array(qd_actuated, "qd_actuated", (self.n_actuated,))
        qdd = as_float_array(qdd_actuated, "qdd_actuated", (self.n_actuated,))
        rv, ra = self._known_motion(base)
        v = np.zeros(self.nv)
        a = np.zeros(self.nv)
        v[self.actuated_v], a[self.actuated_v] = qd, qdd
        v[self.root_v], a[self.root_v] = rv, ra
        jac = closures.closure_jacobian(self.clm, self.data, q)
        v = closures.complete_velocity(self.clm, self.data, q, v, self.known_v, jac)
        a = closures.complete_acceleration(self.clm, self.data, q, v, a, self.known_v, jac)
        return v, a

    def state(self, q_actuated, qd_actuated, qdd_actuated, base=None, q_guess=None):
        """``(q, v, a)`` from actuator positions, rates and accelerations (and the base motion)."""
        root_pose = None if base is None else base.pose
        if base is not None and self.root != "free":
            raise InvalidInputError("base", "a fixed-root chain takes no base motion")
        q = self.assemble(q_actuated, q_guess, root_pose)
        v, a = self.complete(q, qd_actuated, qdd_actuated, base)
        return q, v, a

    # ------------------------------------------------------------- tool
    def _require_tool(self) -> int:
        if self.tool_frame is None or not self.task_axes:
            raise InvalidInputError(
                "tool",
                f"{self.source}: this chain has no tool frame and task axes; pass tool= "
                "and task_axes= when building it",
            )
        return self.tool_frame

    def tool_pose(self, q) -> np.ndarray:
        """(4, 4) ``tool_in_world`` of a configuration."""
        fid = self._require_tool()
        q = as_float_array(q, "q", (self.nq,))
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def task_error(self, q, tool_in_root) -> np.ndarray:
        """Task components of (tool pose at ``q``) minus ``tool_in_root``: position [m] and
        rotation vector [rad], world axes (root axes for a hand-held root at identity)."""
        self._require_tool()
        q = as_float_array(q, "q", (self.nq,))
        target = as_float_array(tool_in_root, "tool_in_root", (4, 4))
        root = pin.XYZQUATToSE3(q[self.root_q]) if self.root == "free" else pin.SE3.Identity()
        pin.forwardKinematics(self.model, self.data, q)
        return self._task_residual(q, root * pin.SE3(target))

    def _task_residual(self, q, target: pin.SE3) -> np.ndarray:
        pose = pin.updateFramePlacement(self.model, self.data, self.tool_frame)
        err = np.r_[
            pose.translation - target.translation, pin.log3(pose.rotation @ target.rotation.T)
        ]
        return err[list(self.task_axes)]

    def _task_jacobian(self, target: pin.SE3) -> np.ndarray:
        pose = self.data.oMf[self.tool_frame]
        jac = pin.getFrameJacobian(self.model, self.data, self.tool_frame, LWA)
        rel = pose.rotation @ target.rotation.T  # rotation error, world axes (left perturbation)
        rows = np.vstack([jac[:3], pin.Jlog3(rel) @ rel.T @ jac[3:]])
        return rows[list(self.task_axes)]

    def inverse_kinematics(
        self, tool_in_root, q_guess=None, root_in_world=None, tol: float = 1e-12, max_iter=100
    ) -> np.ndarray:
        """Configuration putting the tool at ``tool_in_root`` with the loops closed.

        Gauss–Newton on the closure residuals stacked with the tool error (the task
        components only), Pinocchio frame Jacobians, minimum-norm steps with backtracking;
        the root held.

        Args:
            tool_in_root: (4, 4) target tool pose in the root frame (the world for a fixed root).
            q_guess: (nq,) start; default the reference assembly.
            root_in_world: (4, 4) root pose (hand-held root).
            tol: Largest residual accepted ([m], [rad]).

        Raises:
            AssemblyError: Not reached (outside the workspace or singular), with the residual.
        """
        self._require_tool()
        target_root = as_float_array(tool_in_root, "tool_in_root", (4, 4))
        check_homogeneous(target_root, "tool_in_root")
        q = (
            self.q_reference.copy()
            if q_guess is None
            else as_float_array(q_guess, "q_guess", (self.nq,)).copy()
        )
        root = pin.SE3.Identity()
        if self.root == "free":
            if root_in_world is not None:
                q[self.root_q] = self.root_configuration(root_in_world)
            root = pin.XYZQUATToSE3(q[self.root_q])
        target = root * pin.SE3(target_root)
        free = np.setdiff1d(np.arange(self.nv), self.root_v)
        model, clm = self.model, self.clm

        def residual(q):
            r = closures.closure_residual(clm, self.data, q)  # runs the kinematics
            return np.r_[r, self._task_residual(q, target)]

        res = residual(q)
        for _ in range(max_iter):
            if np.abs(res).max() <= tol:
                return q
            jc = closures.closure_jacobian(clm, self.data, q)
            jac = np.vstack([jc, self._task_jacobian(target)])
            dv = np.zeros(self.nv)
            dv[free] = -np.linalg.lstsq(jac[:, free], res, rcond=None)[0]
            norm = np.linalg.norm(res)
            for _ in range(30):
                q_new = pin.integrate(model, q, dv)
                res_new = residual(q_new)
                if np.linalg.norm(res_new) < norm:
                    break
                dv *= 0.5
            else:
                break
            q, res = q_new, res_new
        if np.abs(res).max() <= tol:
            return q
        raise AssemblyError(
            f"{self.source}: inverse kinematics did not reach the tool pose with the loops "
            "closed (outside the workspace or singular)",
            float(np.abs(res).max()),
            max_iter,
        )

    def tool_state(self, tool: BodyState, base: BodyState | None = None, q_guess=None):
        """``(q, v, a)`` for a tool motion (and the hand-held root's motion), world convention.

        Only the task components of the tool motion are imposed (a Delta's tool
        orientation, for instance, follows from the mechanism).

        Raises:
            AssemblyError: Pose out of reach. SingularityError: singular configuration.
        """
        fid = self._require_tool()
        if not isinstance(tool, BodyState) or tool.batched:
            raise InvalidInputError("tool", "expected one unbatched BodyState")
        root_pose = np.eye(4)
        if self.root == "free":
            if base is None:
                raise InvalidInputError("base", "a hand-held chain needs the base motion")
            root_pose = base.pose
        elif base is not None:
            raise InvalidInputError("base", "a fixed-root chain takes no base motion")
        tool_in_root = np.linalg.inv(root_pose) @ tool.pose
        q = self.inverse_kinematics(tool_in_root, q_guess, root_pose if base else None)
        rv, ra = self._known_motion(base)
        axes = list(self.task_axes)
        model, data = self.model, self.data
        jc = closures.closure_jacobian(self.clm, data, q)  # also the frame Jacobians
        jt = pin.getFrameJacobian(model, data, fid, LWA)[axes]
        system = np.vstack([jc, jt])
        free = np.setdiff1d(np.arange(self.nv), self.root_v)
        v = np.zeros(self.nv)
        v[self.root_v] = rv
        rhs = np.r_[np.zeros(jc.shape[0]), tool.twist[axes]] - system @ v
        v[free] = closures._solve(system[:, free], rhs)
        drift_c = closures.closure_drift(self.clm, data, q, v)  # kinematics at a = 0
        acc0 = pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector[axes]
        a = np.zeros(self.nv)
        a[self.root_v] = ra
        rhs = np.r_[-drift_c, tool.acceleration[axes] - acc0] - system @ a
        a[free] = closures._solve(system[:, free], rhs)
        return q, v, a

    # ------------------------------------------------------------- dynamics
    def inverse_dynamics(self, q, v, a, tol: float = 1e-8) -> ClosedLoopForces:
        """Actuator, closure and root forces producing ``(q, v, a)`` (closures satisfied).

        Returns:
            :class:`~itd_pin.dynamics.forces.ClosedLoopForces`: ``.actuator`` (n_a,)
            [N] or [N m] in actuator order, ``.closure``, ``.root_wrench`` (6,) the wrench
            the hand applies to the root (root frame; zeros for a fixed root).
        """
        q = as_float_array(q, "q", (self.nq,))
        v = as_float_array(v, "v", (self.nv,))
        a = as_float_array(a, "a", (self.nv,))
        return closed_loop_inverse_dynamics(
            self.clm,
            self.data,
            q,
            v,
            a,
            actuated_v=self.actuated_v,
            root_v=self.root_v if self.root_v.size else None,
            tol=tol,
        )

    def generalized_force(self, actuator, root_wrench=None) -> np.ndarray:
        """(nv,) ``S_aᵀ F + S_rᵀ w``: the actuator forces and a root wrench as a joint torque."""
        tau = np.zeros(self.nv)
        tau[self.actuated_v] = as_float_array(actuator, "actuator", (self.n_actuated,))
        if root_wrench is not None:
            if not self.root_v.size:
                raise InvalidInputError("root_wrench", "a fixed-root chain takes no root wrench")
            tau[self.root_v] = as_float_array(root_wrench, "root_wrench", (6,))
        return tau

    def forward_dynamics(
        self, q, v, actuator, root_wrench=None, root_acceleration=None, accuracy=1e-12
    ) -> np.ndarray:
        """Constrained forward dynamics (Pinocchio ``constraintDynamics``) with the closures.

        Args:
            q, v: State (closures satisfied).
            actuator: (n_a,) actuator forces.
            root_wrench: (6,) wrench on a free root (root frame), e.g. the hand's; or
            root_acceleration: (6,) the free root's prescribed spatial acceleration (root
                frame), imposed by a 6-D root constraint (hand-held base).
            accuracy: Proximal solver accuracy (redundant closure rows need its iterations).

        Returns:
            (nv,) ``a``.
        """
        q = as_float_array(q, "q", (self.nq,))
        v = as_float_array(v, "v", (self.nv,))
        tau = self.generalized_force(actuator, root_wrench)
        prescribed = root_acceleration is not None
        if prescribed and not self.root_v.size:
            raise InvalidInputError("root_acceleration", "a fixed-root chain has no root")
        data, cms, cds = self._fd_setup(prescribed)
        if prescribed:
            # honoured on the constraint data, not on the model (pin 4.1)
            cds[len(cms) - 1].contact_acceleration_desired = pin.Motion(
                as_float_array(root_acceleration, "root_acceleration", (6,))
            )
        settings = pin.ProximalSettings(accuracy, FD_MU, FD_MAX_ITER)
        return pin.constraintDynamics(self.model, data, q, v, tau, cms, cds, settings).copy()

    def constraint_set(self, prescribed_root: bool = False):
        """Fresh ``(constraint models, constraint datas)`` for ``constraintDynamics``: the
        closures and, with ``prescribed_root``, a 6-D root-world constraint
        (``"root_motion"``, last) whose desired acceleration the caller sets on its *data*
        (pin 4.1 ignores it on the model)."""
        cms = pin.StdVec_RigidConstraintModel()
        for cm in self.constraint_models:
            cms.append(world_aligned(self.model, cm))
        if prescribed_root:
            root = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D,
                self.model,
                self._root_joint_id,
                pin.SE3.Identity(),
                0,
                pin.SE3.Identity(),
                pin.ReferenceFrame.LOCAL,
            )
            root.name = "root_motion"
            cms.append(root)
        cds = pin.StdVec_RigidConstraintData()
        for cm in cms:
            cds.append(cm.createData())
        return cms, cds

    def _fd_setup(self, prescribed_root: bool):
        """``(data, constraint models, constraint datas)`` for constraintDynamics (cached)."""
        cache = self.__dict__.setdefault("_fd_cache", {})
        if prescribed_root not in cache:
            cms, cds = self.constraint_set(prescribed_root)
            data = self.model.createData()
            pin.initConstraintDynamics(self.model, data, cms, cds)
            cache[prescribed_root] = (data, cms, cds)
        return cache[prescribed_root]

    def actuator_mass_matrix(self, q) -> np.ndarray:
        """(n_a, n_a) mass matrix in actuator space, root held: ``Gᵀ M G``, ``v = G q̇_a``."""
        q = as_float_array(q, "q", (self.nq,))
        jac = self.closure_jacobian(q)
        basis = np.zeros((self.nv, self.n_actuated))
        basis[self.actuated_v, np.arange(self.n_actuated)] = 1.0
        for k in range(self.n_actuated):
            basis[:, k] = closures.complete_velocity(
                self.clm, self.data, q, basis[:, k], self.known_v, jac
            )
        mass = pin.crba(self.model, self.data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        return basis.T @ mass @ basis

    # --------------------------------------------- hooks of the plant (overridable)
    def initial_state(self, tool: BodyState, base: BodyState | None = None):
        """``(q, v)`` on the closures where a simulation starts, for a tool and root motion.

        The generic chain solves it numerically (:meth:`tool_state`); a robot with a
        closed form (the ITD II) overrides it.
        """
        q, v, _ = self.tool_state(tool, base)
        return q, v

    def perturbed(
        self, mass_rel: float = 0.0, inertia_rel: float = 0.0, com_abs: float = 0.0, seed: int = 0
    ) -> ClosedChain:
        """A copy with its inertial parameters perturbed: a plant that is not its model.

        Every body's mass is scaled by ``1 + mass_rel u``, its rotational inertia about
        the centre of mass by ``1 + inertia_rel u'`` (one factor per body: it stays
        physical), and its centre of mass moved by ``com_abs u''`` per axis; ``u`` uniform
        in [-1, 1], seeded. Geometry, closures, actuators, tool and limits are kept.

        Args:
            mass_rel: relative mass error (in [0, 1)).
            inertia_rel: relative inertia error (in [0, 1)).
            com_abs: [m] centre-of-mass error per axis (>= 0).
            seed: seed of the draws.

        Raises:
            InvalidInputError: an error out of range.
        """
        import copy

        for name, value, top in (("mass_rel", mass_rel, 1.0), ("inertia_rel", inertia_rel, 1.0),
                                 ("com_abs", com_abs, np.inf)):  # fmt: skip
            if not (np.isfinite(value) and 0.0 <= value < top):
                raise InvalidInputError(name, f"must lie in [0, {top:g}), got {value!r}")
        rng = np.random.default_rng(seed)
        model = pin.Model(self.model)
        for i in range(1, model.njoints):
            body = model.inertias[i]
            u = rng.uniform(-1.0, 1.0, 5)
            if body.mass <= 0.0:
                continue
            model.inertias[i] = pin.Inertia(
                body.mass * (1.0 + mass_rel * u[0]),
                body.lever + com_abs * u[2:],
                body.inertia * (1.0 + inertia_rel * u[1]),
            )
        clm = copy.copy(self.clm)  # the closures index joints and frames, not the model
        clm.model = model
        return ClosedChain(
            clm, self.actuated, self.root, self.tool, [AXES[i] for i in self.task_axes],
            q_guess=self.q_reference, source=f"{self.source} (perturbed, seed {seed})",
            workspace=self.workspace, limits=self.limits,
        )  # fmt: skip

    def check_states(self, qs: np.ndarray, times: np.ndarray) -> None:
        """Refuse plant states ``qs`` (k, nq) at ``times`` [s] that the real mechanism cannot
        reach (e.g. another assembly mode); the generic chain accepts every state the
        closures hold. A robot-specific chain overrides it (raising a typed error)."""

    def passive_conditioning(self, q) -> float:
        """Smallest singular value of the passive closure Jacobian at ``q`` (0: singular)."""
        jac = self.closure_jacobian(q)[:, self.passive_v]
        return float(np.linalg.svd(jac, compute_uv=False)[-1]) if jac.size else np.inf
