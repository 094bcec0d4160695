r"""The paper's closed-form inverse kinematics, eqs. (1)–(17), vectorised over a batch.

Everything is written in the instantaneously coincident base frame ``{B'}``:
world-fixed, aligned with the base frame ``{B}`` and with its origin at the
base frame's origin at this instant. Positions are relative to that origin,
in base axes; velocities and accelerations are *absolute* (world) quantities
expressed in base axes, so inertial forces computed from them are right.
``docs/MODEL.md`` derives every equation with the signs the paper's
extraction lost.

Notation (per strut ``i``, all (N, 6, 3) or (N, 6) arrays):

* ``rho``  = ``R ᵀr_t,i``: tool joint relative to the tool origin, base axes.
* ``r_t``  = ``r_T + rho``: tool joint position.
* ``r_s``  = ``(r_s0,x, r_s0,y, r_s0,z + q)``: slider joint position.
* ``r_st`` = ``r_s - r_t``: strut vector, tool joint → slider joint, ``|r_st| = l``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin._validation import as_batched, check_homogeneous
from itd_pin.robots.itd2.errors import StrutSingularityError, StrutUnreachableError
from itd_pin.robots.itd2.params import RobotParams
from itd_pin.state import BodyState, batch_pair

SINGULAR_STRUT_Z_RATIO = 1e-6
"""``|r_st,z| / l`` below which a strut is declared singular (it lies across its guide)."""

COMPONENTS: tuple[str, ...] = ("inertial", "centripetal", "coriolis", "normal")
"""Parts of the slider acceleration kept separate (the paper's force decomposition)."""


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (broadcasting); ``np.cross`` is slow on small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _unbatch(x: np.ndarray, batched: bool) -> np.ndarray:
    return x if batched else x[0]


@dataclass(frozen=True, eq=False)
class SliderPoses:
    """Result of the pose inverse kinematics, eqs. (1)–(5); arrays with a batch axis.

    Attributes:
        q: (N, 6) [m] actuator positions relative to home (eq. 5).
        r_t: (N, 6, 3) [m] tool joint positions in ``{B}``.
        rho: (N, 6, 3) [m] tool joints relative to the tool origin, base axes.
        r_s: (N, 6, 3) [m] slider joint positions in ``{B}`` (eq. 4 for z).
        r_st: (N, 6, 3) [m] strut vectors ``r_s - r_t`` (eqs. 1–3).
        tool_in_base: (N, 4, 4) the pose the kinematics was computed for.
    """

    q: np.ndarray
    r_t: np.ndarray
    rho: np.ndarray
    r_s: np.ndarray
    r_st: np.ndarray
    tool_in_base: np.ndarray


def slider_poses(params: RobotParams, tool_in_base: np.ndarray) -> SliderPoses:
    """Pose inverse kinematics, eqs. (1)–(5), batched.

    Args:
        params: The mechanism.
        tool_in_base: (4, 4) or (N, 4, 4) pose of ``{T}`` in ``{B}``.

    Returns:
        :class:`SliderPoses` (always with a batch axis).

    Raises:
        InvalidInputError: Wrong shape, NaN/inf, or not a rigid transform.
        UnreachablePoseError: A strut cannot reach (eq. 3 has no real root).
        SingularityError: A strut lies (numerically) across its guide.
    """
    pose, _ = as_batched(tool_in_base, "tool_in_base", (4, 4))
    pose = check_homogeneous(pose, "tool_in_base")
    return _slider_poses(params, pose)


def _slider_poses(params: RobotParams, pose: np.ndarray) -> SliderPoses:
    """:func:`slider_poses` on a validated (N, 4, 4) array."""
    rot = pose[:, :3, :3]
    r_tool = pose[:, :3, 3]
    rho = np.einsum("nab,ib->nia", rot, params.tool_joints)
    r_t = r_tool[:, None, :] + rho
    r_st_xy = params.slider_guides_xy[None] - r_t[..., :2]  # eqs. (1)-(2)
    lengths = params.strut_lengths[None]
    rz2 = lengths**2 - np.sum(r_st_xy**2, axis=-1)
    if np.any(rz2 < 0):
        n, i = np.argwhere(rz2 < 0)[0]
        excess = float(np.linalg.norm(r_st_xy[n, i]) - lengths[0, i])
        raise StrutUnreachableError(int(i), excess, int(n) if pose.shape[0] > 1 else None)
    rz = params.assembly_mode[None] * np.sqrt(rz2)  # eq. (3), sign = assembly mode
    if np.any(np.abs(rz) < SINGULAR_STRUT_Z_RATIO * lengths):
        n, i = np.argwhere(np.abs(rz) < SINGULAR_STRUT_Z_RATIO * lengths)[0]
        raise StrutSingularityError(
            f"strut {i} lies across its guide (|r_st,z| = {abs(rz[n, i]):.3e} m < "
            f"{SINGULAR_STRUT_Z_RATIO:g} l): the slider cannot move the tool along it",
            strut=int(i),
            value=float(abs(rz[n, i])),
            threshold=float(SINGULAR_STRUT_Z_RATIO * lengths[0, i]),
        )
    r_st = np.concatenate([r_st_xy, rz[..., None]], axis=-1)
    r_s_z = r_t[..., 2] + rz  # eq. (4)
    q = r_s_z - params.slider_home_z[None]  # eq. (5)
    r_s = np.concatenate(
        [np.broadcast_to(params.slider_guides_xy[None], r_st_xy.shape), r_s_z[..., None]], axis=-1
    )
    return SliderPoses(q=q, r_t=r_t, rho=rho, r_s=r_s, r_st=r_st, tool_in_base=pose)


def actuator_jacobian(params: RobotParams, tool_in_base: np.ndarray) -> np.ndarray:
    r"""Jacobian ``J`` with :math:`\dot q = J\,[v_T;\ \omega_T]` for a fixed base.

    ``v_T`` [m/s] is the velocity of the tool origin and ``omega_T`` [rad/s] the
    tool's angular velocity, both in base axes. Row ``i`` is
    :math:`[r_{st,i}^T,\ (\rho_i \times r_{st,i})^T] / r_{st,i,z}` (eqs. 6–7
    with a fixed base).

    Args:
        params: The mechanism.
        tool_in_base: (4, 4) or (N, 4, 4).

    Returns:
        (6, 6) or (N, 6, 6); columns 0–2 in [m/m], 3–5 in [m/rad].
    """
    _, batched = as_batched(tool_in_base, "tool_in_base", (4, 4))
    ik = slider_poses(params, tool_in_base)
    rz = ik.r_st[..., 2:3]
    jac = np.concatenate([ik.r_st / rz, _cross(ik.rho, ik.r_st) / rz], axis=-1)
    return _unbatch(jac, batched)


@dataclass(frozen=True, eq=False)
class SliderKinematics:
    """Slider positions, velocities and accelerations with their parts, batched.

    All arrays carry a leading batch axis N. Components of ``qdd`` and of
    ``slider_com_acc_z`` add up to the totals exactly (up to rounding).

    Attributes:
        poses: The pose kinematics (eqs. 1–5).
        qd: (N, 6) [m/s] actuator velocities relative to the base (eq. 7).
        qdd: (N, 6) [m/s^2] actuator accelerations relative to the base.
        qdd_parts: dict of (N, 6) [m/s^2], keys :data:`COMPONENTS`.
        slider_joint_acc: (N, 6, 3) [m/s^2] absolute acceleration of each
            slider joint (eqs. 12, 13, 16), base axes.
        slider_joint_acc_z_parts: dict of (N, 6) [m/s^2]: the parts of its
            z component (eq. 16), keys :data:`COMPONENTS`.
        slider_com_acc_z: (N, 6) [m/s^2] base-z component of the absolute
            acceleration of each slider's centre of gravity (eq. 17).
        slider_com_acc_z_parts: dict of (N, 6) [m/s^2], keys :data:`COMPONENTS`.
        v_st: (N, 6, 3) [m/s] strut velocity ``v_s - v_t`` (eq. 6 for z).
        a_st: (N, 6, 3) [m/s^2] strut acceleration ``a_s - a_t`` (eq. 14 for z).
        tool_joint_vel: (N, 6, 3) [m/s] absolute velocity of each tool joint.
        tool_joint_acc: (N, 6, 3) [m/s^2] absolute acceleration of each tool joint.
        tool_twist: (N, 6) tool twist in ``{B'}`` (origin velocity, angular).
        tool_acc: (N, 6) tool acceleration in ``{B'}``.
        base_twist: (N, 6) base twist in ``{B'}``.
        base_acc: (N, 6) base acceleration in ``{B'}``.
        base_rotation: (N, 3, 3) ``base_in_world`` rotation (to map results to the world).
    """

    poses: SliderPoses
    qd: np.ndarray
    qdd: np.ndarray
    qdd_parts: dict
    slider_joint_acc: np.ndarray
    slider_joint_acc_z_parts: dict
    slider_com_acc_z: np.ndarray
    slider_com_acc_z_parts: dict
    v_st: np.ndarray
    a_st: np.ndarray
    tool_joint_vel: np.ndarray
    tool_joint_acc: np.ndarray
    tool_twist: np.ndarray
    tool_acc: np.ndarray
    base_twist: np.ndarray
    base_acc: np.ndarray
    base_rotation: np.ndarray

    @property
    def q(self) -> np.ndarray:
        """(N, 6) [m] actuator positions (eq. 5)."""
        return self.poses.q


def _to_base_frame(tool: BodyState, base: BodyState):
    """Relative pose and the {B'} twists/accelerations of tool and base (batched)."""
    tool, base = batch_pair(tool, base)
    rot_b = base.pose[:, :3, :3]
    rot_bt = np.swapaxes(rot_b, 1, 2)
    tool_in_base = np.zeros_like(tool.pose)
    tool_in_base[:, :3, :3] = rot_bt @ tool.pose[:, :3, :3]
    tool_in_base[:, :3, 3] = np.einsum(
        "nab,nb->na", rot_bt, tool.pose[:, :3, 3] - base.pose[:, :3, 3]
    )
    tool_in_base[:, 3, 3] = 1.0

    def rotate(x: np.ndarray) -> np.ndarray:
        lin = np.einsum("nab,nb->na", rot_bt, x[:, :3])
        ang = np.einsum("nab,nb->na", rot_bt, x[:, 3:])
        return np.concatenate([lin, ang], axis=1)

    return (
        tool_in_base,
        rotate(tool.twist),
        rotate(tool.acceleration),
        rotate(base.twist),
        rotate(base.acceleration),
        rot_b,
    )


def _velocities(ik: SliderPoses, tw_t: np.ndarray, tw_b: np.ndarray):
    """Eqs. (6)-(7) from the pose kinematics and the {B'} twists of tool and base:
    ``(w_tool, w_base, v_t, qd, v_st)``, the angular velocities broadcast to the struts."""
    r_s, r_st, rho = ik.r_s, ik.r_st, ik.rho
    rz = r_st[..., 2]
    w_tool_b = np.broadcast_to(tw_t[:, None, 3:], rho.shape)
    w_base_b = np.broadcast_to(tw_b[:, None, 3:], r_s.shape)
    v_t = tw_t[:, None, :3] + _cross(w_tool_b, rho)  # tool joint velocity
    v_s0 = tw_b[:, None, :3] + _cross(w_base_b, r_s)  # base-fixed point at the slider joint
    v_st_xy = v_s0[..., :2] - v_t[..., :2]  # the slider moves with the base in x, y
    v_st_z = -(r_st[..., 0] * v_st_xy[..., 0] + r_st[..., 1] * v_st_xy[..., 1]) / rz  # eq. (6)
    qd = v_st_z + v_t[..., 2] - v_s0[..., 2]  # eq. (7)
    v_st = np.concatenate([v_st_xy, v_st_z[..., None]], axis=-1)
    return w_tool_b, w_base_b, v_t, qd, v_st


def slider_rates(
    params: RobotParams, tool: BodyState, base: BodyState
) -> tuple[SliderPoses, np.ndarray]:
    """The pose kinematics and the slider velocities alone, eqs. (1)–(7): ``(poses, qd)``
    with ``qd`` (N, 6) [m/s] (what a controller's references need; bit for bit the
    :func:`slider_kinematics` values, without its accelerations).

    Raises:
        See :func:`slider_kinematics`.
    """
    tool_in_base, tw_t, _, tw_b, _, _ = _to_base_frame(tool, base)
    ik = _slider_poses(params, tool_in_base)  # both states were validated on construction
    return ik, _velocities(ik, tw_t, tw_b)[3]


def slider_kinematics(params: RobotParams, tool: BodyState, base: BodyState) -> SliderKinematics:
    """Closed-form slider positions, velocities, accelerations: eqs. (1)–(17).

    One piece on purpose: eqs. (8)–(17) in the paper's order, one equation a line.

    Args:
        params: The mechanism.
        tool: Tool motion in the world (:class:`BodyState`, single or batched).
        base: Base motion in the world, same batch size as ``tool``.

    Returns:
        :class:`SliderKinematics` with a leading batch axis.

    Raises:
        InvalidInputError: Mismatched batch sizes or invalid states.
        UnreachablePoseError, SingularityError: See :func:`slider_poses`.
    """
    tool_in_base, tw_t, acc_t, tw_b, acc_b, rot_b = _to_base_frame(tool, base)
    ik = _slider_poses(params, tool_in_base)  # both states were validated on construction
    r_s, r_st, rho = ik.r_s, ik.r_st, ik.rho
    rz = r_st[..., 2]
    w_tool_b, w_base_b, v_t, qd, v_st = _velocities(ik, tw_t, tw_b)
    a_tool, al_tool = acc_t[:, None, :3], acc_t[:, None, 3:]
    a_base, al_base = acc_b[:, None, :3], acc_b[:, None, 3:]

    # --- acceleration, eqs. (8)-(17)
    acc_inertial = a_base + _cross(np.broadcast_to(al_base, r_s.shape), r_s)  # eq. (8)
    acc_centripetal = _cross(w_base_b, _cross(w_base_b, r_s))  # eq. (9)
    acc_coriolis = np.stack(  # eqs. (10)-(11): 2 w_B x (qd e_z); z part is zero
        [
            2.0 * w_base_b[..., 1] * qd,
            -2.0 * w_base_b[..., 0] * qd,
            np.zeros_like(qd),
        ],
        axis=-1,
    )
    at_inertial = a_tool + _cross(np.broadcast_to(al_tool, rho.shape), rho)
    at_centripetal = _cross(w_tool_b, _cross(w_tool_b, rho))
    a_t = at_inertial + at_centripetal  # tool joint acceleration
    a_s_xy = (acc_inertial + acc_centripetal + acc_coriolis)[..., :2]  # eqs. (12)-(13)
    a_st_xy = a_s_xy - a_t[..., :2]
    l2 = np.sum(r_st**2, axis=-1)
    v2 = np.sum(v_st**2, axis=-1)
    a_n = r_st * (v2 / l2)[..., None]  # eq. (15): -((r x v) x v)/|r|^2 = r |v|^2/|r|^2
    a_st_z = (  # eq. (14)
        -(r_st[..., 0] / rz) * (a_st_xy[..., 0] + a_n[..., 0])
        - (r_st[..., 1] / rz) * (a_st_xy[..., 1] + a_n[..., 1])
        - a_n[..., 2]
    )
    a_s_z = a_st_z + a_t[..., 2]  # eq. (16)
    base_point_z = acc_inertial[..., 2] + acc_centripetal[..., 2]  # Coriolis z is zero
    qdd = a_s_z - base_point_z
    a_st = np.concatenate([a_st_xy, a_st_z[..., None]], axis=-1)
    slider_joint_acc = np.concatenate([a_s_xy, a_s_z[..., None]], axis=-1)

    # Parts of qdd: from r_st . a_st + |v_st|^2 = 0 (twice-differentiated |r_st| = l),
    # qdd = -[r_st . (base point acc + Coriolis - a_t) + |v_st|^2] / r_st,z, linear in each part.
    def along(x: np.ndarray) -> np.ndarray:
        return -np.sum(r_st * x, axis=-1) / rz

    parts = {
        "inertial": along(acc_inertial - at_inertial),
        "centripetal": along(acc_centripetal - at_centripetal),
        "coriolis": along(acc_coriolis),
        "normal": -v2 / rz,
    }

    # eq. (17), with the alpha_B x r_scg term the printed equation omits
    r_scg = np.broadcast_to(params.slider_com_offsets[None], r_s.shape)
    com_inertial = _cross(np.broadcast_to(al_base, r_s.shape), r_scg)[..., 2]
    com_centripetal = _cross(w_base_b, _cross(w_base_b, r_scg))[..., 2]
    slider_com_acc_z = a_s_z + com_inertial + com_centripetal
    joint_parts = {  # a_s,z = qdd + base point z (the Coriolis part has no z component)
        "inertial": parts["inertial"] + acc_inertial[..., 2],
        "centripetal": parts["centripetal"] + acc_centripetal[..., 2],
        "coriolis": parts["coriolis"],
        "normal": parts["normal"],
    }
    com_parts = dict(joint_parts)
    com_parts["inertial"] = joint_parts["inertial"] + com_inertial
    com_parts["centripetal"] = joint_parts["centripetal"] + com_centripetal
    return SliderKinematics(
        poses=ik,
        qd=qd,
        qdd=qdd,
        qdd_parts=parts,
        slider_joint_acc=slider_joint_acc,
        slider_joint_acc_z_parts=joint_parts,
        slider_com_acc_z=slider_com_acc_z,
        slider_com_acc_z_parts=com_parts,
        v_st=v_st,
        a_st=a_st,
        tool_joint_vel=v_t,
        tool_joint_acc=a_t,
        tool_twist=tw_t,
        tool_acc=acc_t,
        base_twist=tw_b,
        base_acc=acc_b,
        base_rotation=rot_b,
    )


def strut_universal_angles(
    params: RobotParams, poses: SliderPoses, joint_rotations: np.ndarray
) -> np.ndarray:
    r"""Universal-joint angles of every strut from the pose kinematics.

    The universal joint of strut ``i`` has orientation ``U_i`` (columns: first
    axis, second axis, home strut direction) in the slider frame; at angles
    :math:`(\theta_1, \theta_2)` the strut direction is
    :math:`U_i R_x(\theta_1) R_y(\theta_2) e_z
    = U_i (\sin\theta_2, -\sin\theta_1\cos\theta_2, \cos\theta_1\cos\theta_2)`.

    Args:
        params: The mechanism.
        poses: Output of :func:`slider_poses`.
        joint_rotations: (6, 3, 3) the ``U_i``.

    Returns:
        (N, 6, 2) [rad] angles (first, second revolute).
    """
    d = -poses.r_st / params.strut_lengths[None, :, None]  # slider joint -> tool joint
    d_local = np.einsum("iba,nib->nia", joint_rotations, d)
    theta2 = np.arcsin(np.clip(d_local[..., 0], -1.0, 1.0))
    theta1 = np.arctan2(-d_local[..., 1], d_local[..., 2])
    return np.stack([theta1, theta2], axis=-1)
