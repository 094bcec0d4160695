"""Actuator forces and speeds over the design load: the tool held still in the world while the
hand moves the handle, through the compiled core's batched closed-loop inverse dynamics.

Every family's tool is the child of a free-flyer joint on the root (the URDFs' ``tool_free`` /
``platform_free``), so the tool's motion relative to the handle is a set of known
coordinates: with the root's (the hand's motion) and the tool joint's (its inverse, the tool
still in the world) fixed, each sample's configuration is the projection onto the closures
of the polynomial through the last :data:`EXTRAPOLATION_POINTS` samples, every sample in one
call (:meth:`CompiledClosedLoop.project_sequence`, ``src/design_load.cpp``): one chord step
with the closure Jacobian last factorised reaches :data:`PROJECT_TOL` on nearly every sample
(the guess is ~1e-8 off, the Jacobian ~1e-5 from the one factorised), the Gauss-Newton of
:meth:`CompiledClosedLoop.project_free` where it does not, at whose result the Jacobian is
factorised again; the configurations equal the Gauss-Newton's sample by sample (Python's loop,
``load_forces(..., compiled=False)``) to the tolerance. The passive rates, accelerations and
the forces of every sample come from one call,
:meth:`CompiledClosedLoop.complete_and_solve_batch_into` (``src/closed_loop.cpp``), the tool
joint's rates held where the actuators command the tool's rotation (the ITD II, the
Gough–Stewart), its translation's alone where they do not (the Delta: its mechanism keeps the
tool's orientation, whose rates, zero to rounding, are solved with the passive ones: a square
system, one LU a sample, where holding them too over-determines it and took an orthogonal
decomposition a sample, 3x the cost).

The design load translates the handle only (:mod:`itd_pin.design.load`): the root's
coordinates are the translation itself, and the tool's motion relative to the handle is the
translation reversed, rotated into the tool joint's frame (no rotation, so spatial and
classical accelerations agree).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.compiled.closed_loop import CompiledClosedLoop, check_residual
from itd_pin.design.load import DesignLoad
from itd_pin.exceptions import ConvergenceError, InvalidInputError
from itd_pin.model.chain import ClosedChain

ID_TOL = 1e-8
"""Relative residual of the batched solve accepted (the toolkit's inverse-dynamics default)."""
PROJECT_TOL = 1e-12
"""Largest closure residual of a sample's projection ([m], [rad])."""
PROJECT_MAX_ITER = 50
"""Gauss-Newton iterations of a sample's projection."""
EXTRAPOLATION_POINTS = 6
"""Past samples the guess of a sample's projection is extrapolated from (a polynomial of
degree one less through them): from 5 on the guess of the design load's smooth motion at
250 Hz is close enough that one Gauss-Newton step reaches ``PROJECT_TOL`` (two from a
linear extrapolation); fewer at the load's start."""


def _extrapolation_weights(m: int) -> np.ndarray:
    """(m,) weights of samples ``k - m .. k - 1`` (oldest first) giving the degree ``m - 1``
    polynomial through them at ``k``: ``-(-1)^j C(m, j)`` for the sample ``j`` back."""
    j = np.arange(m, 0, -1)
    return np.array([(-1.0) ** (i + 1) * math.comb(m, i) for i in j])


_EXTRAPOLATION = {m: _extrapolation_weights(m) for m in range(1, EXTRAPOLATION_POINTS + 1)}


@dataclass(frozen=True, eq=False)
class LoadForces:
    """Actuator forces and speeds at the design load's samples.

    Attributes:
        q, v, a: (N, nq), (N, nv), (N, nv) the chain's states (root: the hand's motion).
        force: (N, n_a) [N or N m] actuator forces (gravity included).
        speed: (N, n_a) [m/s or rad/s] actuator rates.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    force: np.ndarray
    speed: np.ndarray

    @property
    def peak_force(self) -> np.ndarray:
        """(n_a,) [N or N m] the largest |force| of each actuator."""
        return np.abs(self.force).max(axis=0)

    @property
    def peak_speed(self) -> np.ndarray:
        """(n_a,) [m/s or rad/s] the largest |rate| of each actuator."""
        return np.abs(self.speed).max(axis=0)


def tool_joint(chain: ClosedChain) -> int:
    """The joint id of the tool's free-flyer joint on the root.

    Raises:
        InvalidInputError: the chain's tool is not the child of a free-flyer on its root.
    """
    model = chain.model
    jid = model.frames[chain.tool_frame].parentJoint
    if (
        chain.root != "free"
        or model.joints[jid].shortname() != "JointModelFreeFlyer"
        or model.parents[jid] != 1
    ):
        raise InvalidInputError(
            "robot",
            f"{chain.source}: the tool must hang from a free-flyer joint on the hand-held root "
            "for the design load's inverse dynamics",
        )
    return jid


_VECTOR_JOINTS = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelPX", "JointModelPY",
     "JointModelPZ", "JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"}
)  # fmt: skip
"""The one-DOF joints whose configuration integrates by addition (``q += v``)."""


def _free_q(model: pin.Model, free: np.ndarray) -> np.ndarray | None:
    """The q index of each ``free`` velocity index where every one is a one-DOF
    vector-space joint's (:data:`_VECTOR_JOINTS`), else ``None``."""
    q_of_v = {
        j.idx_v: j.idx_q for j in model.joints[1:] if j.shortname() in _VECTOR_JOINTS
    }  # v index -> q index of the one-DOF vector-space joints
    if not all(int(i) in q_of_v for i in free):
        return None
    return np.array([q_of_v[int(i)] for i in free], dtype=np.int64)


def _configurations(core, chain, held, held_q, free, q, compiled: bool) -> int:
    """Fill ``q`` (n, nq) with the load's configurations (module docstring); the first sample
    not closed, or -1. ``compiled``: in one call of the core (chord steps with the last
    Jacobian factorised, Gauss-Newton where one does not close; where the free coordinates
    integrate by addition and the extension has it), else sample by sample here (Gauss-Newton
    each): the same configurations to the projection's tolerance."""
    free_q = _free_q(chain.model, free) if compiled and core.has_project_sequence else None
    if free_q is not None:
        weights = np.zeros((EXTRAPOLATION_POINTS, EXTRAPOLATION_POINTS))
        for m, w in _EXTRAPOLATION.items():
            weights[m - 1, :m] = w
        return core.project_sequence(
            chain.q_reference, held_q, held.astype(np.int64), free, free_q, weights,
            PROJECT_TOL, PROJECT_MAX_ITER, q,
        )  # fmt: skip
    guess = chain.q_reference.copy()
    for k in range(len(q)):
        if k >= 1:  # the passive joints' next value, extrapolated from the last samples
            m = k if k < EXTRAPOLATION_POINTS else EXTRAPOLATION_POINTS
            guess = _EXTRAPOLATION[m] @ q[k - m : k]
        guess[held] = held_q[k]
        q[k], ok = core.project_free(guess, free, PROJECT_TOL, PROJECT_MAX_ITER)
        if not ok:
            return k
    return -1


def load_forces(chain: ClosedChain, load: DesignLoad, *, compiled: bool = True) -> LoadForces:
    """The actuator forces and speeds holding the tool still at the chain's workspace home
    while the handle follows ``load`` (module docstring).

    Args:
        chain: the member's chain.
        load: the design load.
        compiled: the configurations in one call of the compiled core (chord steps), else
            sample by sample in Python (Gauss-Newton each; the check of the former).

    Raises:
        InvalidInputError: a chain whose tool does not hang from a free-flyer on its root.
        ConvergenceError: a sample's configuration cannot be closed.
        SingularityError: a sample is singular or its forces are not solved to ``ID_TOL``.
    """
    model = chain.model
    jid = tool_joint(chain)
    joint = model.joints[jid]
    tq, tv = slice(joint.idx_q, joint.idx_q + 7), np.arange(joint.idx_v, joint.idx_v + 6)
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    n = load.times.size
    p, pd, pdd = load.positions, load.velocities, load.accelerations  # the handle, world
    # the root: translated by p, no rotation (Pinocchio's free-flyer: body twist, spatial
    # acceleration in the body frame = world axes here, and classical = spatial: no rotation)
    root_q = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (n, 1))
    root_q[:, :3] = p
    root_v = np.hstack([pd, np.zeros((n, 3))])
    root_a = np.hstack([pdd, np.zeros((n, 3))])
    # the tool's pose relative to its joint frame: tool_in_base = M_j M(q_j) F, with
    # tool_in_base = Trans(-p) tool_in_world: M(q_j) = M_j^-1 Trans(-p) tool_in_world F^-1
    placement = model.jointPlacements[jid]
    frame = model.frames[chain.tool_frame].placement
    joint_at_home = placement.inverse() * pin.SE3(chain.workspace.home) * frame.inverse()
    r_j = placement.rotation.T  # base axes -> the joint's parent frame
    child_q = np.tile(pin.SE3ToXYZQUAT(joint_at_home), (n, 1))
    child_q[:, :3] -= p @ r_j.T
    rot = (placement * joint_at_home).rotation.T  # base axes -> the tool joint's frame
    q = np.empty((n, model.nq))
    v = np.zeros((n, model.nv))
    a = np.zeros((n, model.nv))
    v[:, tv[:3]] = -pd @ rot.T
    a[:, tv[:3]] = -pdd @ rot.T
    # the configurations hold the tool's whole pose; the rates its translation and, where
    # the actuators command it, its rotation: else (the Delta) the mechanism keeps the tool's
    # orientation and its rates are solved with the passive ones (a square system where
    # holding them too over-determines it: one LU a sample, not an orthogonal decomposition)
    free = core.free_coordinates(np.r_[chain.root_v, tv].astype(np.int64))
    known_tool = tv if any(k >= 3 for k in chain.task_axes) else tv[:3]
    free_rates = core.free_coordinates(np.r_[chain.root_v, known_tool].astype(np.int64))
    # the coordinates held at each sample (the root's, the tool joint's)
    held = np.r_[np.arange(model.nq)[chain.root_q], np.arange(model.nq)[tq]]
    held_q = np.hstack([root_q, child_q])
    failed = _configurations(core, chain, held, held_q, free, q, compiled)
    if failed >= 0:
        # the compiled sequence leaves the failed row unwritten: its residual is the
        # Gauss-Newton's from the held coordinates on the reference (a real configuration)
        start = chain.q_reference.copy()
        start[held] = held_q[failed]
        last, _ = core.project_free(start, free, PROJECT_TOL, PROJECT_MAX_ITER)
        raise ConvergenceError(
            "projection onto the loop closures did not converge",
            float(np.abs(core.closure_residual(last)).max()),
            PROJECT_MAX_ITER,
        )
    v[:, chain.root_v], a[:, chain.root_v] = root_v, root_a
    n_a = chain.n_actuated
    force = np.empty((n, n_a))
    closure = np.empty((n, core.n_constraints))
    wrench = np.empty((n, 6))
    tau = np.empty((n, model.nv))
    residual = np.empty(n)
    singular, unsolved = core.complete_and_solve_batch_into(
        q, v, a, free_rates, chain.actuated_v.astype(np.int64), chain.root_v.astype(np.int64),
        force, closure, wrench, tau, residual, ID_TOL,
    )  # fmt: skip
    if singular >= 0:
        raise core.singularity_error(q[singular], free_rates)
    if unsolved >= 0:
        check_residual(residual[unsolved : unsolved + 1], tau[unsolved : unsolved + 1], ID_TOL)
    return LoadForces(q, v, a, force, v[:, chain.actuated_v].copy())


__all__ = ["EXTRAPOLATION_POINTS", "ID_TOL", "LoadForces", "load_forces", "tool_joint"]
