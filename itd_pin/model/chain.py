r"""A closed kinematic chain: any parallel robot, from a URDF with loops, an extended URDF or MJCF.

:class:`ClosedChain` wraps a Pinocchio tree with its loop closures
(:class:`~itd_pin.model.loader.ClosedLoopModel`), names the actuated joints,
says whether the root is fixed in the world or hand-held (a free-flyer whose
motion is prescribed), and offers every step of the loop on top of Pinocchio:

* assembly and completion (``assemble``, ``complete``, ``state``):
  :mod:`itd_pin.model.assembly`;
* the tool's pose and inverse kinematics (``inverse_kinematics``, ``tool_state``):
  :mod:`itd_pin.model.tool`;
* inverse and constrained forward dynamics (``inverse_dynamics``, ``forward_dynamics``):
  :mod:`itd_pin.model.dynamics`;
* the actuators' limits and the tool's workspace: :mod:`itd_pin.model.limits`,
  :mod:`itd_pin.model.workspace`.

This module holds the class, its construction (loaders, mobility and actuation checks),
its small queries and the hooks a plant calls (overridable by a robot's own chain); over
500 lines because the construction's checks and loaders are one class's (the mixins hold
the rest).

**Mobility** is :math:`n_{int} - \operatorname{rank} J` at the assembled
reference configuration, :math:`n_{int}` the tree's degrees of freedom with
the root held; it may exceed the number of actuated joints (an **under-actuated**
chain: :attr:`~ClosedChain.fully_actuated` false, its :meth:`~ClosedChain.passive_directions`
the motions left with the actuators held, the *idle* ones among them moving no body's
centre of mass and no tool), never fall below it; as many actuators as the mobility must
leave no passive direction free (a planar loop closed by a 3-D constraint has a redundant
row: ranks, not row counts, are compared).

Frames and units follow ``docs/CONVENTIONS.md``: root and tool motions as
:class:`~itd_pin.state.BodyState` (world axes, classical accelerations);
``v``/``a`` in Pinocchio's convention (free-flyer twists in the body frame,
spatial accelerations).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, check_homogeneous
from itd_pin.description.examples import example_spec
from itd_pin.exceptions import (
    ActuationError,
    ConvergenceError,
    InertialError,
    InvalidInputError,
    StrokeLimitError,
    UrdfLoopError,
)
from itd_pin.model import closures
from itd_pin.model.actuation import RANK_RTOL as RANK_RTOL
from itd_pin.model.actuation import ActuationMixin
from itd_pin.model.actuation import rank as _rank
from itd_pin.model.assembly import AssemblyMixin
from itd_pin.model.dynamics import FD_MAX_ITER as FD_MAX_ITER
from itd_pin.model.dynamics import FD_MU as FD_MU
from itd_pin.model.dynamics import LWA as LWA
from itd_pin.model.dynamics import DynamicsMixin, perturbed_inertias
from itd_pin.model.dynamics import world_aligned as world_aligned
from itd_pin.model.formats import detect_format
from itd_pin.model.limits import NO_LIMIT as NO_LIMIT
from itd_pin.model.limits import ActuatorLimits
from itd_pin.model.loader import ClosedLoopModel, find_frame, load_closed_loop_model
from itd_pin.model.robust_assembly import assemble_robustly
from itd_pin.model.tool import ToolKinematicsMixin
from itd_pin.model.workspace import Workspace
from itd_pin.state import BodyState

ROOTS = ("fixed", "free")
AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Task components: tool position (world axes) and rotation vector (world axes)."""


class ClosedChain(AssemblyMixin, ActuationMixin, ToolKinematicsMixin, DynamicsMixin):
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
            neutral configuration), projected onto the closures (Gauss-Newton; where it
            stalls, Levenberg-Marquardt with restarts, the assembly nearest the start:
            :mod:`itd_pin.model.robust_assembly`).
        source: Where the chain came from (a path), for messages.
        workspace: Optional :class:`Workspace` of the tool in the root.
        limits: :class:`ActuatorLimits` (default: the description's joint limits,
            :meth:`ActuatorLimits.from_model`).
        owner: The higher-level object this chain belongs to (e.g. the ITD II's
            ``Robot``), or ``None``; kept for callers that built the chain from it.

    Raises:
        InvalidInputError: Unknown or multi-DOF actuated joint, bad root or tool.
        ActuationError: Over-actuated (the message gives the mobility found and the
            number of actuators), or as many actuators as the mobility that leave passive
            coordinates free.
        AssemblyError: The reference configuration cannot be closed (the message names
            the best residual and the loop that stays open).
    """

    def __init__(
        self,
        clm: ClosedLoopModel,
        actuated: Sequence[str],
        root: str = "fixed",
        tool: str | None = None,
        task_axes: Sequence[str] | None = None,
        q_guess: np.ndarray | None = None,
        source: str = "<model>",
        workspace: Workspace | None = None,
        limits: ActuatorLimits | None = None,
        owner: object | None = None,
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
        except ConvergenceError:  # Gauss-Newton stalled: damped least squares and restarts
            self.q_reference = assemble_robustly(
                clm,
                self.data,
                q0,
                self.root_v,
                1e-12,
                self.source,
                start_name="the reference configuration" if q_guess is None else "q_guess",
            )
        self._check_mobility()
        self.task_axes = self._task_axes(task_axes)
        self.limits = ActuatorLimits.from_model(model, self.actuated) if limits is None else limits
        if not isinstance(self.limits, ActuatorLimits) or self.limits.force.size != len(
            self.actuated
        ):
            raise InvalidInputError(
                "limits", f"expected ActuatorLimits for {len(self.actuated)} actuators"
            )
        self._check_reference_limits()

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
        if n_a > self.mobility:
            raise ActuationError(
                f"{self.source}: over-actuated: the chain has mobility {self.mobility} "
                f"(rank of the closure Jacobian {self.closure_rank} at the assembled "
                f"configuration, {internal.size} joint coordinates with the root held) but "
                f"{n_a} actuated joints were given: {list(self.actuated)}",
                self.mobility,
                n_a,
            )
        passive_rank = _rank(jac[:, self.passive_v])
        # with the actuators held, the closures leave this many passive directions free:
        # mobility - n_a when the actuators are independent (none for a fully actuated
        # chain); more where some actuators are locked to others by the loops, refused for
        # a chain with as many actuators as its mobility (a poor choice of joints), kept
        # for an under-actuated one (Gepetto's disney_robot as written)
        self._n_passive_free = int(self.passive_v.size - passive_rank)
        if n_a == self.mobility and self._n_passive_free:
            raise ActuationError(
                f"{self.source}: holding the actuated joints {list(self.actuated)} leaves "
                f"{self._n_passive_free} passive coordinate(s) free (the closures do not "
                f"determine them) in a chain of mobility {self.mobility}: actuate other "
                "joints",
                self.mobility,
                n_a,
            )

    def joint_kind(self, name: str) -> str:
        """``"prismatic"`` or ``"revolute"`` (a one-DOF joint of :attr:`model`), else
        Pinocchio's short name of the joint (``"JointModelSpherical"``)."""
        joint = self.model.joints[self.model.getJointId(name)]
        short = joint.shortname()
        if joint.nv != 1:
            return short
        return "prismatic" if short.startswith("JointModelP") else "revolute"

    def _check_reference_limits(self) -> None:
        """The reference assembly inside the actuators' position limits, or the error a run
        would raise one step in, now (naming the joint, its kind, the position and range)."""
        position = self.actuator_positions(self.q_reference)
        stroke = self.limits.position
        outside = (position < stroke[:, 0]) | (position > stroke[:, 1])
        if outside.any():
            i = int(np.argmax(outside))
            name, kind = self.actuated[i], self.joint_kind(self.actuated[i])
            raise StrokeLimitError(
                i,
                float(position[i]),
                tuple(stroke[i]),
                hint=f"{self.source}: the reference assembly lies outside this joint's "
                "limits; pass q_guess inside them (or limits=)",
                actuator=name,
                unit="m" if kind == "prismatic" else "rad",
                part=f"{kind} joint `{name}`",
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
        **kwargs: Any,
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
        except InertialError:
            raise  # names the file already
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
        spherical_named: str | None = None,
        **kwargs: Any,
    ) -> ClosedChain:
        """A chain from an extended-URDF folder (``robot.urdf`` + ``robot.yaml``, Gepetto's
        convention; :mod:`itd_pin.model.extended_urdf`). ``actuated`` defaults to ``name_mot``;
        ``spherical_named`` (e.g. ``"spherical"``) re-types the revolute joints whose names
        contain it as spherical joints, the convention's naming rule, where the yaml does
        not (:func:`~itd_pin.model.extended_urdf.spherical_by_name`)."""
        from itd_pin.model.extended_urdf import load_extended_urdf

        clm, motors = load_extended_urdf(
            path, root_joint=cls._root_joint(root), spherical_named=spherical_named
        )
        actuated = cls._default_actuators(actuated, motors, path, "robot.yaml has no name_mot")
        return cls(clm, actuated, root, tool, source=str(path), **kwargs)

    @classmethod
    def from_mjcf(
        cls,
        path: str | os.PathLike,
        actuated: Sequence[str] | None = None,
        root: str = "fixed",
        tool: str | None = None,
        **kwargs: Any,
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
    def load(
        cls,
        path: str | os.PathLike,
        actuated: Sequence[str] | None = None,
        root: str = "fixed",
        **kwargs: Any,
    ) -> ClosedChain:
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
    def root_joint_id(self) -> int | None:
        """The root's free-flyer joint in :attr:`model` (``root="free"``), else ``None``."""
        return getattr(self, "_root_joint_id", None)

    @property
    def constraint_models(self) -> pin.StdVec_RigidConstraintModel:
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
    def actuator_positions(self, q: np.ndarray) -> np.ndarray:
        """(n_a,) actuated joint positions [m] or [rad] of a configuration."""
        q = as_float_array(q, "q", (self.nq,))
        out = np.empty(self.n_actuated)
        for k, (iq, nq) in enumerate(self._actuated_q):
            out[k] = q[iq] if nq == 1 else np.arctan2(q[iq + 1], q[iq])
        return out

    def root_configuration(self, root_in_world: np.ndarray) -> np.ndarray:
        """(7,) free-flyer coordinates of a root pose (4, 4)."""
        pose = as_float_array(root_in_world, "root_in_world", (4, 4))
        check_homogeneous(pose, "root_in_world")
        return pin.SE3ToXYZQUAT(pin.SE3(pose))

    def closure_residual(self, q: np.ndarray) -> np.ndarray:
        """Stacked closure residuals (3 per spherical loop [m], 6 per fixed loop)."""
        return closures.closure_residual(self.clm, self.data, q)

    def closure_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(n_c, nv) closure Jacobian with respect to ``v``."""
        return closures.closure_jacobian(self.clm, self.data, q)

    # --------------------------------------------- hooks of the plant (overridable)
    def initial_state(
        self, tool: BodyState, base: BodyState | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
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

        clm = copy.copy(self.clm)  # the closures index joints and frames, not the model
        clm.model = perturbed_inertias(self.model, mass_rel, inertia_rel, com_abs, seed)
        return ClosedChain(
            clm, self.actuated, self.root, self.tool, [AXES[i] for i in self.task_axes],
            q_guess=self.q_reference, source=f"{self.source} (perturbed, seed {seed})",
            workspace=self.workspace, limits=self.limits,
        )  # fmt: skip

    def check_states(self, qs: np.ndarray, times: np.ndarray) -> None:
        """Refuse plant states ``qs`` (k, nq) at ``times`` [s] that the real mechanism cannot
        reach (e.g. another assembly mode); the generic chain accepts every state the
        closures hold. A robot-specific chain overrides it (raising a typed error)."""

    def passive_conditioning(self, q: np.ndarray) -> float:
        """Smallest singular value of the passive closure Jacobian at ``q`` (0: singular)."""
        jac = self.closure_jacobian(q)[:, self.passive_v]
        return float(np.linalg.svd(jac, compute_uv=False)[-1]) if jac.size else np.inf
