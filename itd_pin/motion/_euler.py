"""A centre pose composed with a translation and zyx-Euler offset, with exact
derivatives (the parametrisation in the module doc of :mod:`itd_pin.motion`)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.state import BodyState


def _euler_state(center: np.ndarray, offset, d_offset, dd_offset) -> BodyState:
    """Compose the centre pose with a translation and zyx-Euler offset and their derivatives.

    ``offset`` = (x, y, z, roll φ, pitch θ, yaw ψ) with the translation in the
    centre's axes; the same for the first and second time derivatives.
    """
    rc = center[:3, :3]
    phi, theta, psi = offset[3], offset[4], offset[5]
    dphi, dtheta, dpsi = d_offset[3], d_offset[4], d_offset[5]
    rz = pin.rpy.rpyToMatrix(0.0, 0.0, psi)
    ry = pin.rpy.rpyToMatrix(0.0, theta, 0.0)
    u_z = rc[:, 2]
    u_y = rc @ rz[:, 1]
    u_x = rc @ rz @ ry[:, 0]
    omega = dpsi * u_z + dtheta * u_y + dphi * u_x
    w_zy = dpsi * u_z + dtheta * u_y
    alpha = (
        dd_offset[5] * u_z
        + dd_offset[4] * u_y
        + dd_offset[3] * u_x
        + dtheta * np.cross(dpsi * u_z, u_y)
        + dphi * np.cross(w_zy, u_x)
    )
    pose = np.eye(4)
    pose[:3, :3] = rc @ pin.rpy.rpyToMatrix(phi, theta, psi)
    pose[:3, 3] = center[:3, 3] + rc @ offset[:3]
    twist = np.r_[rc @ d_offset[:3], omega]
    acc = np.r_[rc @ dd_offset[:3], alpha]
    # finite and rigid by construction (validated parameters, exact rotations)
    return BodyState._unchecked(pose, twist, acc)


def _euler_states(center: np.ndarray, offset, d_offset, dd_offset) -> BodyState:
    """:func:`_euler_state` for (N, 6) offsets and derivatives, batched (same maths)."""
    rc = center[:3, :3]
    phi, theta, psi = offset[:, 3], offset[:, 4], offset[:, 5]
    dphi, dtheta, dpsi = d_offset[:, 3:4], d_offset[:, 4:5], d_offset[:, 5:6]
    u_z = np.broadcast_to(rc[:, 2], (len(phi), 3))
    # rc Rz(psi) e_y and rc Rz(psi) Ry(theta) e_x
    u_y = np.c_[-np.sin(psi), np.cos(psi), np.zeros_like(psi)] @ rc.T
    ct = np.cos(theta)
    u_x = np.c_[np.cos(psi) * ct, np.sin(psi) * ct, -np.sin(theta)] @ rc.T
    omega = dpsi * u_z + dtheta * u_y + dphi * u_x
    w_zy = dpsi * u_z + dtheta * u_y
    alpha = (
        dd_offset[:, 5:6] * u_z
        + dd_offset[:, 4:5] * u_y
        + dd_offset[:, 3:4] * u_x
        + dtheta * np.cross(dpsi * u_z, u_y)
        + dphi * np.cross(w_zy, u_x)
    )
    pose = np.zeros((len(phi), 4, 4))
    # rpyToMatrix(phi, theta, psi) = Rz(psi) Ry(theta) Rx(phi)
    angles = np.c_[psi, theta, phi]
    if angles.any():
        from scipy.spatial.transform import Rotation  # ~0.5 s to import: only to rotate

        pose[:, :3, :3] = rc @ Rotation.from_euler("ZYX", angles).as_matrix()
    else:  # no rotation (a translational stimulus): scipy's own matrix for zero angles,
        # and its product with the centre's rotation once (the same stacked product)
        if "ZYX" not in _ZERO_EULER:
            _ZERO_EULER["ZYX"] = _zero_euler()
        pose[:, :3, :3] = rc @ _ZERO_EULER["ZYX"][None]
    pose[:, :3, 3] = center[:3, 3] + offset[:, :3] @ rc.T
    pose[:, 3, 3] = 1.0
    twist = np.c_[d_offset[:, :3] @ rc.T, omega]
    acc = np.c_[dd_offset[:, :3] @ rc.T, alpha]
    return BodyState._unchecked(pose, twist, acc)


_ZERO_EULER: dict = {}


def _zero_euler() -> np.ndarray:
    """``Rotation.from_euler("ZYX", 0).as_matrix()``: the batch's rotation when no sample
    rotates (computed once; converting thousands of zero angles cost ~1 µs each): the
    identity, scipy's matrix to the bit (tests/simulation/test_defaults.py), so that a
    translational stimulus (the CLI's default sine) does not import scipy.spatial (~0.5 s
    of a run's first call)."""
    return np.eye(3)
