"""The ITD II's workspace: the box of tool poses it must reach (:func:`workspace_poses`) and
the check that it does (:func:`check_workspace`, :class:`WorkspaceReport`), all in closed form
(eqs. 1-5 and the actuator Jacobian)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import UnreachablePoseError
from itd_pin.robots.itd2 import kinematics as closed_form
from itd_pin.robots.itd2.params import RobotParams


@dataclass(frozen=True)
class WorkspaceReport:
    """Result of :func:`check_workspace` (and :meth:`Robot.check_workspace
    <itd_pin.robots.itd2.robot.Robot.check_workspace>`).

    Attributes:
        n_poses: Number of poses checked (corners + interior samples).
        n_corners: Of which corners of the workspace box.
        seed: Seed of the interior sample.
        reachable: Every strut assembles at every pose.
        q_min, q_max: (6,) [m] extreme actuator positions met.
        stroke_margin: [m] smallest distance of any slider to its stroke end
            (negative: outside the stroke).
        min_strut_z_ratio: smallest ``|r_st,z| / l`` met (0 = strut across its guide).
        max_condition: worst condition number of the scaled actuator Jacobian.
        condition_length: [m] the length scaling its angular columns.
        max_universal_angle: [rad] largest universal-joint angle met.
        worst_pose: (4, 4) ``tool_in_base`` with the worst condition number.
    """

    n_poses: int
    n_corners: int
    seed: int
    reachable: bool
    q_min: np.ndarray
    q_max: np.ndarray
    stroke_margin: float
    min_strut_z_ratio: float
    max_condition: float
    condition_length: float
    max_universal_angle: float
    worst_pose: np.ndarray

    @property
    def ok(self) -> bool:
        """Reachable, inside the strokes, and the Jacobian well conditioned (< 100)."""
        return self.reachable and self.stroke_margin >= 0 and self.max_condition < 100.0


def workspace_poses(params: RobotParams, n_interior: int = 1000, seed: int = 0) -> np.ndarray:
    """Tool poses in the base: the 64 corners of the workspace box, then a seeded sample.

    The box is ``±workspace_translation`` [m] about the home position and
    ``±workspace_rotation`` [rad] in fixed zyx Euler angles about the home
    orientation (``tool = home * (t, Rz(yaw) Ry(pitch) Rx(roll))``, ``t``
    in base axes).

    Returns:
        (64 + n_interior, 4, 4).
    """
    p = params
    rng = np.random.default_rng(seed)
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T
    interior = rng.uniform(-1.0, 1.0, size=(int(n_interior), 6))
    unit = np.vstack([corners, interior])
    scale = np.r_[p.workspace_translation, p.workspace_rotation]
    out = np.empty((unit.shape[0], 4, 4))
    home = p.tool_home_in_base
    for k, u in enumerate(unit * scale):
        pose = np.eye(4)
        pose[:3, :3] = home[:3, :3] @ pin.rpy.rpyToMatrix(u[3], u[4], u[5])
        pose[:3, 3] = home[:3, 3] + u[:3]
        out[k] = pose
    return out


def check_workspace(
    params: RobotParams,
    universal_rotations: np.ndarray,
    n_interior: int = 1000,
    seed: int = 0,
) -> WorkspaceReport:
    """Check the whole workspace: assembly, strokes, conditioning, universal-joint angles.

    The condition number is that of the actuator Jacobian with its angular
    columns divided by a characteristic length ``L`` = the mean tool-joint
    radius, so that both column blocks are in [m/m].

    Args:
        params: The mechanism.
        universal_rotations: (6, 3, 3) each universal joint's orientation in its slider
            frame (:attr:`RobotIndices.universal_rotations
            <itd_pin.robots.itd2.indices.RobotIndices.universal_rotations>`).
        n_interior: Number of seeded interior poses besides the 64 corners.
        seed: Seed of the interior sample.
    """
    p = params
    poses = workspace_poses(p, n_interior, seed)
    try:
        ik = closed_form.slider_poses(p, poses)
    except UnreachablePoseError:
        reachable = False
        ik = None
    else:
        reachable = True
    length = float(np.mean(np.linalg.norm(p.tool_joints, axis=1)))
    if ik is None:
        nan6 = np.full(6, np.nan)
        return WorkspaceReport(
            len(poses),
            64,
            seed,
            False,
            nan6,
            nan6,
            -np.inf,
            0.0,
            np.inf,
            length,
            np.nan,
            poses[0],
        )
    jac = closed_form.actuator_jacobian(p, poses)
    jac[..., 3:] /= length
    cond = np.linalg.cond(jac)
    angles = closed_form.strut_universal_angles(p, ik, universal_rotations)
    margin = np.minimum(ik.q - p.stroke_min[None], p.stroke_max[None] - ik.q)
    return WorkspaceReport(
        n_poses=len(poses),
        n_corners=64,
        seed=seed,
        reachable=reachable,
        q_min=ik.q.min(axis=0),
        q_max=ik.q.max(axis=0),
        stroke_margin=float(margin.min()),
        min_strut_z_ratio=float(np.min(np.abs(ik.r_st[..., 2]) / p.strut_lengths[None])),
        max_condition=float(cond.max()),
        condition_length=length,
        max_universal_angle=float(np.abs(angles).max()),
        worst_pose=poses[int(np.argmax(cond))],
    )
