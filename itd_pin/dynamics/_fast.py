"""Compiled (Numba) closed-form actuator forces, eqs. (1)–(19), for speed.

The readable, vectorised NumPy implementation in
:mod:`itd_pin.kinematics.closed_form` and :mod:`itd_pin.dynamics.closed_form`
is the reference; this kernel computes the same forces and components sample
by sample in compiled code (one fused pass, no temporaries) and is checked
against it to 1e-12 in ``tests/test_fast.py``. Equation numbers refer to the
paper; see ``docs/MODEL.md``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from itd_pin.description.params import RobotParams
from itd_pin.exceptions import SingularityError, StrokeLimitError, UnreachablePoseError
from itd_pin.kinematics.closed_form import SINGULAR_STRUT_Z_RATIO

SINGULAR_PIVOT = 1e-10
"""A pivot below this fraction of the matrix's largest entry means a singular Jacobian."""

WORK_SIZE = 114
"""Floats of scratch space per sample."""

# status codes written by the kernel
_OK, _UNREACHABLE, _SINGULAR, _JACOBIAN, _STROKE = 0, 1, 2, 3, 4


@njit(cache=True, inline="always", error_model="numpy")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, error_model="numpy")
def _solve6(a, b):
    """Solve a (6x6) x = b (6xk) in place by Gaussian elimination with partial pivoting.

    Returns False when a pivot vanishes (singular matrix).
    """
    n = 6
    k = b.shape[1]
    scale = 0.0
    for r in range(n):
        for c in range(n):
            scale = max(scale, abs(a[r, c]))
    for col in range(n):
        piv = col
        best = abs(a[col, col])
        for r in range(col + 1, n):
            if abs(a[r, col]) > best:
                best = abs(a[r, col])
                piv = r
        if best <= SINGULAR_PIVOT * scale:  # numerically singular (cond ~ 1/SINGULAR_PIVOT)
            return False
        if piv != col:
            for c in range(n):
                a[col, c], a[piv, c] = a[piv, c], a[col, c]
            for c in range(k):
                b[col, c], b[piv, c] = b[piv, c], b[col, c]
        inv = 1.0 / a[col, col]
        for r in range(col + 1, n):
            f = a[r, col] * inv
            if f != 0.0:
                for c in range(col, n):
                    a[r, c] -= f * a[col, c]
                for c in range(k):
                    b[r, c] -= f * b[col, c]
    for col in range(n - 1, -1, -1):
        inv = 1.0 / a[col, col]
        for c in range(k):
            s = b[col, c]
            for r in range(col + 1, n):
                s -= a[col, r] * b[r, c]
            b[col, c] = s * inv
    return True


@njit(cache=True, error_model="numpy")
def _sample(
    pack, tool_pose, tool_twist, tool_acc, base_pose, base_twist, base_acc, out, qout, info, work
):
    guides = pack[0:12].reshape((6, 2))
    z0, tool_joints = pack[12:18], pack[18:36].reshape((6, 3))
    lengths, mode, tool_mass = pack[36:42], pack[42:48], pack[48]
    tool_com, tool_inertia = pack[49:52], pack[52:61].reshape((3, 3))
    slider_mass, slider_com = pack[61:67], pack[67:85].reshape((6, 3))
    strut_mass, gravity = pack[85:91], pack[91:94]
    stroke_min, stroke_max, check = pack[94:100], pack[100:106], pack[106]
    # work buffers are slices of ``work`` (no heap allocation per sample)
    rb = base_pose[:3, :3]
    rot = work[0:9].reshape((3, 3))
    r_tool, vt, wt, at, alt = work[9:12], work[12:15], work[15:18], work[18:21], work[21:24]
    vb, wb, ab, alb, gb = work[24:27], work[27:30], work[30:33], work[33:36], work[36:39]
    jt = work[39:75].reshape((6, 6))  # J^T
    mc, ct, rho, com = work[75:78], work[78:81], work[81:84], work[84:87]
    io = work[87:96].reshape((3, 3))
    rhs = work[96:114].reshape((6, 3))
    # ---- relative pose and {B'} quantities
    for a in range(3):
        r_tool[a] = 0.0
        for b in range(3):
            r_tool[a] += rb[b, a] * (tool_pose[b, 3] - base_pose[b, 3])
            s = 0.0
            for c in range(3):
                s += rb[c, a] * tool_pose[c, b]
            rot[a, b] = s
        vt[a] = rb[0, a] * tool_twist[0] + rb[1, a] * tool_twist[1] + rb[2, a] * tool_twist[2]
        wt[a] = rb[0, a] * tool_twist[3] + rb[1, a] * tool_twist[4] + rb[2, a] * tool_twist[5]
        at[a] = rb[0, a] * tool_acc[0] + rb[1, a] * tool_acc[1] + rb[2, a] * tool_acc[2]
        alt[a] = rb[0, a] * tool_acc[3] + rb[1, a] * tool_acc[4] + rb[2, a] * tool_acc[5]
        vb[a] = rb[0, a] * base_twist[0] + rb[1, a] * base_twist[1] + rb[2, a] * base_twist[2]
        wb[a] = rb[0, a] * base_twist[3] + rb[1, a] * base_twist[4] + rb[2, a] * base_twist[5]
        ab[a] = rb[0, a] * base_acc[0] + rb[1, a] * base_acc[1] + rb[2, a] * base_acc[2]
        alb[a] = rb[0, a] * base_acc[3] + rb[1, a] * base_acc[4] + rb[2, a] * base_acc[5]
        gb[a] = rb[0, a] * gravity[0] + rb[1, a] * gravity[1] + rb[2, a] * gravity[2]

    m_total = tool_mass
    # tool's own centre of mass and inertia, rotated into base axes
    for a in range(3):
        ct[a] = rot[a, 0] * tool_com[0] + rot[a, 1] * tool_com[1] + rot[a, 2] * tool_com[2]
        mc[a] = tool_mass * ct[a]
    for a in range(3):
        for b in range(3):
            s = 0.0
            for c in range(3):
                for d in range(3):
                    s += rot[a, c] * tool_inertia[c, d] * rot[b, d]
            io[a, b] = s
    cc = ct[0] * ct[0] + ct[1] * ct[1] + ct[2] * ct[2]
    for a in range(3):
        for b in range(3):
            io[a, b] += tool_mass * ((cc if a == b else 0.0) - ct[a] * ct[b])

    for i in range(6):
        out[:, i] = 0.0
    for i in range(6):
        # ---- pose, eqs. (1)-(5)
        for a in range(3):
            rho[a] = (
                rot[a, 0] * tool_joints[i, 0]
                + rot[a, 1] * tool_joints[i, 1]
                + rot[a, 2] * tool_joints[i, 2]
            )
        rt0, rt1, rt2 = r_tool[0] + rho[0], r_tool[1] + rho[1], r_tool[2] + rho[2]
        rx = guides[i, 0] - rt0
        ry = guides[i, 1] - rt1
        rz2 = lengths[i] * lengths[i] - rx * rx - ry * ry
        if rz2 < 0.0:
            info[0] = _UNREACHABLE
            info[1] = i
            info[2] = np.sqrt(rx * rx + ry * ry) - lengths[i]
            return
        rz = mode[i] * np.sqrt(rz2)
        if abs(rz) < SINGULAR_STRUT_Z_RATIO * lengths[i]:
            info[0] = _SINGULAR
            info[1] = i
            info[2] = abs(rz)
            return
        rs0, rs1, rs2 = guides[i, 0], guides[i, 1], rt2 + rz
        qout[i] = rs2 - z0[i]  # eq. (5)
        if check != 0.0 and (qout[i] < stroke_min[i] or qout[i] > stroke_max[i]):
            info[0] = _STROKE
            info[1] = i
            info[2] = qout[i]
            return
        # ---- velocity, eqs. (6)-(7)
        c0, c1, c2 = _cross(wt[0], wt[1], wt[2], rho[0], rho[1], rho[2])
        vt0, vt1, vt2 = vt[0] + c0, vt[1] + c1, vt[2] + c2
        c0, c1, c2 = _cross(wb[0], wb[1], wb[2], rs0, rs1, rs2)
        vb0, vb1, vb2 = vb[0] + c0, vb[1] + c1, vb[2] + c2
        vx = vb0 - vt0
        vy = vb1 - vt1
        vz = -(rx * vx + ry * vy) / rz  # eq. (6)
        qd = vz + vt2 - vb2  # eq. (7)
        v2 = vx * vx + vy * vy + vz * vz
        # ---- acceleration parts, eqs. (8)-(16), as r_st . x / r_z
        c0, c1, c2 = _cross(alb[0], alb[1], alb[2], rs0, rs1, rs2)
        bi0, bi1, bi2 = ab[0] + c0, ab[1] + c1, ab[2] + c2  # eq. (8)
        w0, w1, w2 = _cross(wb[0], wb[1], wb[2], rs0, rs1, rs2)
        bc0, bc1, bc2 = _cross(wb[0], wb[1], wb[2], w0, w1, w2)  # eq. (9)
        co0, co1 = 2.0 * wb[1] * qd, -2.0 * wb[0] * qd  # eqs. (10)-(11)
        c0, c1, c2 = _cross(alt[0], alt[1], alt[2], rho[0], rho[1], rho[2])
        ti0, ti1, ti2 = at[0] + c0, at[1] + c1, at[2] + c2
        w0, w1, w2 = _cross(wt[0], wt[1], wt[2], rho[0], rho[1], rho[2])
        tc0, tc1, tc2 = _cross(wt[0], wt[1], wt[2], w0, w1, w2)
        q_in = -(rx * (bi0 - ti0) + ry * (bi1 - ti1) + rz * (bi2 - ti2)) / rz
        q_ce = -(rx * (bc0 - tc0) + ry * (bc1 - tc1) + rz * (bc2 - tc2)) / rz
        q_co = -(rx * co0 + ry * co1) / rz
        q_no = -v2 / rz  # eq. (15) folded into (14)
        # ---- slider, eqs. (17) and (19)
        oc0, oc1, oc2 = slider_com[i, 0], slider_com[i, 1], slider_com[i, 2]
        e2 = alb[0] * oc1 - alb[1] * oc0  # (alpha_B x r_scg)_z
        w0, w1, _ = _cross(wb[0], wb[1], wb[2], oc0, oc1, oc2)
        f2 = wb[0] * w1 - wb[1] * w0  # (omega_B x (omega_B x r_scg))_z
        ms = slider_mass[i]
        mh = 0.5 * strut_mass[i]
        j_in = q_in + bi2
        j_ce = q_ce + bc2
        out[1, i] = ms * (j_in + e2) + mh * j_in
        out[2, i] = ms * (j_ce + f2) + mh * j_ce
        out[3, i] = (ms + mh) * q_co
        out[4, i] = (ms + mh) * q_no
        out[5, i] = -(ms + mh) * gb[2]
        # ---- tool-side strut half and the Jacobian row, eq. (18)
        m_total += mh
        mc[0] += mh * rho[0]
        mc[1] += mh * rho[1]
        mc[2] += mh * rho[2]
        rr = rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2]
        for a in range(3):
            for b in range(3):
                io[a, b] += mh * ((rr if a == b else 0.0) - rho[a] * rho[b])
        g0, g1, g2 = _cross(rho[0], rho[1], rho[2], rx, ry, rz)
        jt[0, i], jt[1, i], jt[2, i] = rx / rz, ry / rz, 1.0
        jt[3, i], jt[4, i], jt[5, i] = g0 / rz, g1 / rz, g2 / rz

    # ---- tool wrenches: inertial, centripetal, gravity
    for a in range(3):
        com[a] = mc[a] / m_total
    c0, c1, c2 = _cross(alt[0], alt[1], alt[2], mc[0], mc[1], mc[2])
    d0, d1, d2 = _cross(mc[0], mc[1], mc[2], at[0], at[1], at[2])
    for a in range(3):
        rhs[a, 0] = m_total * at[a]
        rhs[3 + a, 0] = io[a, 0] * alt[0] + io[a, 1] * alt[1] + io[a, 2] * alt[2]
    rhs[0, 0] += c0
    rhs[1, 0] += c1
    rhs[2, 0] += c2
    rhs[3, 0] += d0
    rhs[4, 0] += d1
    rhs[5, 0] += d2
    w0, w1, w2 = _cross(wt[0], wt[1], wt[2], com[0], com[1], com[2])
    c0, c1, c2 = _cross(wt[0], wt[1], wt[2], w0, w1, w2)
    i0 = io[0, 0] * wt[0] + io[0, 1] * wt[1] + io[0, 2] * wt[2]
    i1 = io[1, 0] * wt[0] + io[1, 1] * wt[1] + io[1, 2] * wt[2]
    i2 = io[2, 0] * wt[0] + io[2, 1] * wt[1] + io[2, 2] * wt[2]
    d0, d1, d2 = _cross(wt[0], wt[1], wt[2], i0, i1, i2)
    rhs[0, 1], rhs[1, 1], rhs[2, 1] = m_total * c0, m_total * c1, m_total * c2
    rhs[3, 1], rhs[4, 1], rhs[5, 1] = d0, d1, d2
    c0, c1, c2 = _cross(com[0], com[1], com[2], gb[0], gb[1], gb[2])
    rhs[0, 2], rhs[1, 2], rhs[2, 2] = -m_total * gb[0], -m_total * gb[1], -m_total * gb[2]
    rhs[3, 2], rhs[4, 2], rhs[5, 2] = -m_total * c0, -m_total * c1, -m_total * c2
    if not _solve6(jt, rhs):
        info[0] = _JACOBIAN
        return
    for i in range(6):
        out[0, i] = rhs[i, 0]
        out[2, i] += rhs[i, 1]
        out[5, i] += rhs[i, 2]
        out[6, i] = out[0, i] + out[1, i] + out[2, i] + out[3, i] + out[4, i] + out[5, i]
    info[0] = _OK


@njit(cache=True, parallel=True, error_model="numpy")
def _batch(pack, tool_pose, tool_twist, tool_acc, base_pose, base_twist, base_acc, out, qout, info):
    n = tool_pose.shape[0]
    chunks = 64
    for c in prange(chunks):
        work = np.empty(WORK_SIZE)  # one scratch buffer per chunk
        for k in range(c * n // chunks, (c + 1) * n // chunks):
            _sample(
                pack,
                tool_pose[k],
                tool_twist[k],
                tool_acc[k],
                base_pose[k],
                base_twist[k],
                base_acc[k],
                out[k],
                qout[k],
                info[k],
                work,
            )


@njit(cache=True, error_model="numpy")
def _serial(
    pack, tool_pose, tool_twist, tool_acc, base_pose, base_twist, base_acc, out, qout, info
):
    work = np.empty(WORK_SIZE)
    for k in range(tool_pose.shape[0]):
        _sample(
            pack,
            tool_pose[k],
            tool_twist[k],
            tool_acc[k],
            base_pose[k],
            base_twist[k],
            base_acc[k],
            out[k],
            qout[k],
            info[k],
            work,
        )


def pack_parameters(
    params: RobotParams, gravity_world: np.ndarray, check_limits: bool
) -> np.ndarray:
    """The constants the kernel needs, in one float array (one argument to dispatch)."""
    return np.concatenate(
        [
            params.slider_guides_xy.ravel(),
            params.slider_home_z,
            params.tool_joints.ravel(),
            params.strut_lengths,
            params.assembly_mode,
            [params.tool_mass],
            params.tool_com,
            params.tool_inertia.ravel(),
            params.slider_masses,
            params.slider_com_offsets.ravel(),
            params.strut_masses,
            np.asarray(gravity_world, dtype=float),
            params.stroke_min,
            params.stroke_max,
            [1.0 if check_limits else 0.0],
        ]
    )


PARALLEL_THRESHOLD = 2048
"""Batches at least this large run on all cores (``numba.prange``)."""


def closed_form_force_parts(
    pack: np.ndarray,
    tool_pose: np.ndarray,
    tool_twist: np.ndarray,
    tool_acc: np.ndarray,
    base_pose: np.ndarray,
    base_twist: np.ndarray,
    base_acc: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Force components (N, 7, 6 actuators) [N]: the six ``FORCE_COMPONENTS`` in order, then
    their sum (row 6).

    Also returns the actuator positions q (N, 6) [m] (eq. 5). ``pack`` comes from
    :func:`pack_parameters`; the states are validated, batched world states
    (see :class:`~itd_pin.BodyState`).

    Raises:
        UnreachablePoseError, SingularityError: as the NumPy reference does.
        StrokeLimitError: a slider leaves its stroke (when packed with ``check_limits``).
    """
    n = tool_pose.shape[0]
    out = np.empty((n, 7, 6))
    qout = np.empty((n, 6))
    info = np.zeros((n, 3))
    kernel = _batch if n >= PARALLEL_THRESHOLD else _serial
    kernel(pack, tool_pose, tool_twist, tool_acc, base_pose, base_twist, base_acc, out, qout, info)
    if info[:, 0].any():
        _raise(pack, info, n)
    return out, qout


def _raise(pack: np.ndarray, info: np.ndarray, n: int) -> None:
    k = int(np.argmax(info[:, 0] != _OK))
    code, strut, value = int(info[k, 0]), int(info[k, 1]), float(info[k, 2])
    sample = k if n > 1 else None
    if code == _UNREACHABLE:
        raise UnreachablePoseError(strut, value, sample)
    if code == _SINGULAR:
        raise SingularityError(
            f"strut {strut} lies across its guide (|r_st,z| = {value:.3e} m)",
            strut=strut,
            value=value,
        )
    if code == _STROKE:
        raise StrokeLimitError(
            strut, value, (float(pack[94 + strut]), float(pack[100 + strut])), sample
        )
    raise SingularityError(
        "the actuator Jacobian is singular: the struts cannot hold the tool (eq. 18 mapping)"
    )
