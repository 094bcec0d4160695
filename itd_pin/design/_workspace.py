"""The workspace samples of a target volume and what the chain does there: closed-loop
inverse kinematics, stroke margins, the closure-reduced Jacobian's conditioning, the
envelope (used by :func:`itd_pin.design.criteria.evaluate`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.compiled.closed_loop import CompiledClosedLoop
from itd_pin.design._clearance import clearances, strut_geometry
from itd_pin.design._load_forces import tool_joint
from itd_pin.design.space import Member
from itd_pin.design.target import Target
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.model.dynamics import LWA

N_RIM = 8
"""Azimuths sampled on each rim of the target cylinder (the workspace samples)."""
IK_TOL = 1e-12
"""[m, rad] largest closure residual of a workspace sample's assembly (the chain's IK's)."""
IK_MAX_ITER = 100
"""Gauss-Newton iterations of a workspace sample's assembly (the chain's IK's)."""


# ------------------------------------------------------------------ samples
def tip_offsets(target: Target) -> tuple[np.ndarray, np.ndarray]:
    """The workspace samples of the target volume about the tip's home.

    Returns:
        ``(offsets, tilt_axes)``: (N, 3) [m] tip offsets in root axes (the centre, then the
        cylinder's two rims at :data:`N_RIM` azimuths each; or the box's centre and eight
        corners), and (N, 3) unit axes (root axes) about which the tool tilts by
        ``target.tilt_rad`` at each sample (zero at the centre: no tilt).
    """
    if target.workspace_box_m is not None:
        half = np.asarray(target.workspace_box_m)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        offsets = np.vstack([np.zeros(3), signs * half])
        radial = offsets.copy()
        radial[:, 2] = 0.0
    else:
        phi = 2.0 * np.pi * np.arange(N_RIM) / N_RIM
        rim = target.workspace_radius_m * np.column_stack([np.cos(phi), np.sin(phi)])
        h = 0.5 * target.workspace_height_m
        offsets = np.vstack(
            [np.zeros(3), np.column_stack([rim, np.full(N_RIM, -h)]),
             np.column_stack([rim, np.full(N_RIM, h)])]
        )  # fmt: skip
        radial = np.column_stack([offsets[:, :2], np.zeros(len(offsets))])
    axes = np.cross([0.0, 0.0, 1.0], radial)  # the tangent: tilting outward
    norm = np.linalg.norm(axes, axis=1, keepdims=True)
    axes = np.divide(axes, norm, out=np.zeros_like(axes), where=norm > 0)
    return offsets, axes


def controls_rotation(chain: ClosedChain) -> bool:
    """Whether the chain's actuators command the tool's rotation (a task axis rx, ry or rz)."""
    return any(k >= 3 for k in chain.task_axes)


def workspace_poses(member: Member, target: Target) -> np.ndarray:
    """(N, 4, 4) ``tool_in_root`` poses putting the tip at each sample of the target volume.

    The tip's home is the chain's workspace home (``Workspace.home``) times
    ``member.tip_in_tool``; at each sample the tool is tilted by ``target.tilt_rad`` about
    the sample's axis (:func:`tip_offsets`) and placed so its tip is at the sample.

    Raises:
        InvalidInputError: a tilt asked of a chain that controls no tool rotation (the
            volume is one the family can never reach).
    """
    chain = member.chain
    if target.tilt_rad > 0 and not controls_rotation(chain):
        raise InvalidInputError(
            "tilt_rad",
            f"{chain.source} controls no tool rotation (task axes "
            f"{[('x', 'y', 'z', 'rx', 'ry', 'rz')[k] for k in chain.task_axes]}): a tilt of "
            f"{target.tilt_rad:.6g} rad is out of its reach; set tilt_rad = 0",
        )
    home = chain.workspace.home
    tip_home = home[:3, 3] + home[:3, :3] @ member.tip_in_tool
    offsets, axes = tip_offsets(target)
    poses = np.tile(np.eye(4), (len(offsets), 1, 1))
    for k, (offset, axis) in enumerate(zip(offsets, axes, strict=True)):
        rot = pin.exp3(axis * target.tilt_rad) @ home[:3, :3]
        poses[k, :3, :3] = rot
        poses[k, :3, 3] = tip_home + offset - rot @ member.tip_in_tool
    return poses


# ---------------------------------------------------------------- kinematics
def reduced_jacobian(chain: ClosedChain, q: np.ndarray, length_scale_m: float) -> np.ndarray:
    """(n_task, n_a) the closure-reduced Jacobian at an assembled ``q``: actuator velocities
    [m/s or rad/s] -> the tool's task twist (world axes, translation [m/s], rotation
    [rad/s] times ``length_scale_m`` [m]), the root held.

    The passive velocities follow from the closures, ``J_c,p v_p = -J_c,a qd_a`` (least
    squares: redundant closure rows, e.g. a planar loop's, are consistent). The closure
    Jacobian is the compiled core's (:func:`~itd_pin.model.closures.closure_jacobian`'s, bit
    for bit at every workspace sample of the three families), the tool's
    ``pin.computeFrameJacobian``.
    """
    jc = CompiledClosedLoop.from_closed_loop_model(chain.clm).closure_jacobian(q)
    v_p = -np.linalg.lstsq(jc[:, chain.passive_v], jc[:, chain.actuated_v], rcond=None)[0]
    jt = pin.computeFrameJacobian(chain.model, chain.data, q, chain.tool_frame, LWA)
    jac = jt[:, chain.actuated_v] + jt[:, chain.passive_v] @ v_p
    jac[3:] *= length_scale_m
    return jac[list(chain.task_axes)]


def reduced_jacobians(chain: ClosedChain, qs: np.ndarray, length_scale_m: float) -> np.ndarray:
    """(k, n_task, n_a) :func:`reduced_jacobian` at each assembled configuration of ``qs``
    (k, nq), equal to it to rounding (~1e-15 relative): the passive velocities by one stacked
    exact solve where ``J_c,p`` is square and regular (closures._solve's guard), by least
    squares otherwise."""
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    jc = np.array([core.closure_jacobian(q) for q in qs])  # (k, n_c, nv)
    jp, ja = jc[:, :, chain.passive_v], jc[:, :, chain.actuated_v]
    v_p = np.empty((len(qs), chain.passive_v.size, chain.n_actuated))
    solved = np.zeros(len(qs), dtype=bool)
    if jp.shape[1] == jp.shape[2]:
        try:
            v_p = -np.linalg.solve(jp, ja)
            # a regular system (closures._solve's guard): else the least squares below
            amplification = (
                np.abs(jp).max(axis=(1, 2))
                * np.abs(v_p).max(axis=(1, 2))
                / np.maximum(np.abs(ja).max(axis=(1, 2)), 1e-300)
            )
            solved = np.isfinite(v_p).all(axis=(1, 2)) & (amplification <= 1e10)
        except np.linalg.LinAlgError:  # an exactly singular one: every sample below
            v_p = np.empty((len(qs), chain.passive_v.size, chain.n_actuated))
    for k in np.flatnonzero(~solved):
        v_p[k] = -np.linalg.lstsq(jp[k], ja[k], rcond=None)[0]
    out = np.empty((len(qs), len(chain.task_axes), chain.n_actuated))
    axes = list(chain.task_axes)
    for k, q in enumerate(qs):
        jt = pin.computeFrameJacobian(chain.model, chain.data, q, chain.tool_frame, LWA)
        jac = jt[:, chain.actuated_v] + jt[:, chain.passive_v] @ v_p[k]
        jac[3:] *= length_scale_m
        out[k] = jac[axes]
    return out


def inverse_condition(jac: np.ndarray) -> float:
    """``σ_min / σ_max`` of a matrix (0 when it is rank-deficient or zero)."""
    return float(inverse_conditions(jac[None])[0])


def inverse_conditions(jacs: np.ndarray) -> np.ndarray:
    """(k,) :func:`inverse_condition` of each matrix of ``jacs`` (k, m, n), one stacked SVD
    (each matrix's own, as one call of it gives)."""
    s = np.linalg.svd(jacs, compute_uv=False)
    top = s[:, 0]
    return np.where(top > 0, s[:, -1] / np.where(top > 0, top, 1.0), 0.0)


def moving_mass(chain: ClosedChain) -> float:
    """[kg] the mass of every body below the root (the handle's body excluded for a
    hand-held root; everything but the world's for a fixed one)."""
    first = 2 if chain.root == "free" else 1
    return float(sum(chain.model.inertias[j].mass for j in range(first, chain.model.njoints)))


def _frame_positions(chain: ClosedChain, qs: np.ndarray) -> np.ndarray:
    """(k, n_frames, 3) [m] every frame's origin in the root frame (the root at identity) at
    each configuration of ``qs`` (k, nq): the compiled core's batched forward kinematics,
    ``pin.framesForwardKinematics``' placements bit for bit."""
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    return core.frame_poses(qs, np.arange(chain.model.nframes))[:, :, :3, 3]


@dataclass
class _Samples:
    """The workspace samples: assembled configurations and what they measured."""

    qs: list
    n_samples: int
    stroke_excess: float = 0.0
    stroke_use: float = 0.0
    conditioning: float = np.inf
    radial_m: float = 0.0
    z_range: tuple = (np.inf, -np.inf)
    strut_clearance_m: float = np.inf
    housing_clearance_m: float = np.inf


def _stroke_excess(chain: ClosedChain, q_a: np.ndarray, margin: float) -> tuple[float, float]:
    """``(excess, use)``: how far past the margin-shrunk stroke the actuators are, as a
    fraction of each stroke (0 inside), and the largest fraction of a half-stroke used."""
    lo, hi = chain.limits.position[:, 0], chain.limits.position[:, 1]
    finite = np.isfinite(lo) & np.isfinite(hi)
    if not finite.any():
        return 0.0, 0.0
    lo, hi, q = lo[finite], hi[finite], q_a[finite]
    span = hi - lo
    excess = np.maximum(lo + margin * span - q, q - (hi - margin * span)) / span
    mid = 0.5 * (lo + hi)
    use = np.abs(q - mid) / (0.5 * span)
    return float(max(0.0, excess.max())), float(use.max())


class ToolIK:
    """The chain's closed-loop inverse kinematics of tool poses through the compiled core.

    Every family's tool hangs from a free-flyer joint on the root
    (:func:`~itd_pin.design._load_forces.tool_joint`) and its frame is that joint's frame, so
    a tool pose is a value of the joint's coordinates: set to it (its translation alone for
    a chain that commands no rotation, the Delta: the chain's own IK imposes the task axes
    only), held with the root, and the rest projected onto the closures from the reference
    assembly (:meth:`~itd_pin.compiled.CompiledClosedLoop.project_free`: minimum-norm
    Gauss-Newton with backtracking, the algorithm of :meth:`ClosedChain.inverse_kinematics`,
    whose solution it equals to ~1e-11 in ``q`` at the workspace samples; about 12x faster).

    Raises:
        InvalidInputError: a chain whose tool frame is not its free-flyer joint's frame.
    """

    def __init__(self, chain: ClosedChain) -> None:
        model = chain.model
        jid = tool_joint(chain)
        if not model.frames[chain.tool_frame].placement.isIdentity():
            raise InvalidInputError(
                "robot", f"{chain.source}: the tool frame is not its free-flyer joint's frame"
            )
        joint = model.joints[jid]
        self.core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
        self.n_held = 7 if controls_rotation(chain) else 3  # coordinates set (XYZQUAT)
        held_v = range(6 if self.n_held == 7 else 3)
        known = np.r_[chain.root_v, [joint.idx_v + k for k in held_v]].astype(np.int64)
        self.free = self.core.free_coordinates(known)
        self.tool_q = joint.idx_q
        self.placement_inv = model.jointPlacements[jid].inverse()
        self.q_reference = chain.q_reference

    def __call__(self, tool_in_root: np.ndarray) -> np.ndarray | None:
        """(nq,) the assembly with the tool at ``tool_in_root`` (4, 4) (the root at its
        reference coordinates), or ``None`` where it is out of reach or singular."""
        q = self.q_reference.copy()
        coords = pin.SE3ToXYZQUAT(self.placement_inv * pin.SE3(tool_in_root))
        q[self.tool_q : self.tool_q + self.n_held] = coords[: self.n_held]
        q, ok = self.core.project_free(q, self.free, IK_TOL, IK_MAX_ITER)
        return q if ok else None


def sample_workspace(member: Member, target: Target) -> _Samples:
    """Each sample of :func:`workspace_poses` solved by the chain's closed-loop inverse
    kinematics (:class:`ToolIK`, from the reference assembly; an unreached one is skipped),
    with the largest stroke excess and use, the smallest conditioning, the envelope and the
    struts' smallest clearances (:mod:`itd_pin.design._clearance`) over them."""
    chain = member.chain
    poses = workspace_poses(member, target)
    out = _Samples([], len(poses))
    geometry = strut_geometry(member)
    ik = ToolIK(chain)
    for pose in poses:
        q = ik(pose)
        if q is None:  # out of reach or singular
            continue
        out.qs.append(q)
        q_a = chain.actuator_positions(q)
        excess, use = _stroke_excess(chain, q_a, target.stroke_margin)
        out.stroke_excess = max(out.stroke_excess, excess)
        out.stroke_use = max(out.stroke_use, use)
        strut, housing = clearances(geometry, member, q)
        out.strut_clearance_m = min(out.strut_clearance_m, strut)
        out.housing_clearance_m = min(out.housing_clearance_m, housing)
    if out.qs:  # every frame at every sample, one compiled call (bit for bit FK's)
        qs = np.array(out.qs)
        jacs = reduced_jacobians(chain, qs, member.length_scale_m)
        out.conditioning = float(inverse_conditions(jacs).min())
        pos = _frame_positions(chain, qs).reshape(-1, 3)
        out.radial_m = float(np.hypot(pos[:, 0], pos[:, 1]).max())
        out.z_range = (pos[:, 2].min(), pos[:, 2].max())
    return out


__all__ = [
    "IK_MAX_ITER",
    "IK_TOL",
    "N_RIM",
    "ToolIK",
    "controls_rotation",
    "inverse_condition",
    "inverse_conditions",
    "moving_mass",
    "reduced_jacobian",
    "reduced_jacobians",
    "sample_workspace",
    "tip_offsets",
    "workspace_poses",
]
