r"""Loop-closure kinematics on a :class:`~itd_pin.model.loader.ClosedLoopModel`.

Residuals, Jacobians and acceleration drifts all come from Pinocchio's frame
kinematics at the loop anchors:

* ``spherical`` loop: :math:`r = p_1 - p_2` (world) [m];
  :math:`\dot r = (J_1 - J_2)\,v` with the ``LOCAL_WORLD_ALIGNED`` linear
  rows; :math:`\ddot r = (J_1 - J_2)\,a + (\bar a_1 - \bar a_2)` where
  :math:`\bar a_k` is frame k's classical acceleration at ``a = 0``.
* ``fixed`` loop: :math:`r = \log_6({}^1M_2)` (frame 2 in frame 1);
  :math:`\dot r = J_{\log}({}^1M_2)\,(J_2 - \mathrm{Ad}_{{}^2M_1} J_1)\,v`
  with ``LOCAL`` Jacobians; at acceleration level the relative spatial
  acceleration (frame-2 axes) is imposed to vanish:
  :math:`\dot\nu_2 - \mathrm{Ad}\,\dot\nu_1 - \nu_2 \times \nu_{rel} = 0`.

On top of them: Gauss–Newton projection of a configuration onto the closures,
and the completion of velocities and accelerations of the passive (free)
coordinates so that the closures hold at velocity and acceleration level.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import ConvergenceError, InvalidInputError, SingularityError
from itd_pin.model.loader import ClosedLoopModel

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
LOCAL = pin.ReferenceFrame.LOCAL


def _check_vec(x, n: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (n,):
        raise InvalidInputError(name, f"expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(name, "contains NaN or inf")
    return arr


def closure_residual(clm: ClosedLoopModel, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Stacked closure residuals (3 per spherical loop [m], 6 per fixed loop).

    Runs forward kinematics and frame placements on ``data``.
    """
    q = _check_vec(q, clm.model.nq, "q")
    pin.forwardKinematics(clm.model, data, q)
    out = []
    for loop in clm.loops:  # only the anchor frames are needed
        m1 = pin.updateFramePlacement(clm.model, data, loop.frame1)
        m2 = pin.updateFramePlacement(clm.model, data, loop.frame2)
        if loop.kind == "spherical":
            out.append(m1.translation - m2.translation)
        else:
            out.append(pin.log6(m1.actInv(m2)).vector)
    return np.concatenate(out) if out else np.zeros(0)


def closure_jacobian(clm: ClosedLoopModel, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Jacobian (n_c, nv) of :func:`closure_residual` with respect to the tangent ``v``."""
    q = _check_vec(q, clm.model.nq, "q")
    model = clm.model
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = []
    for loop in clm.loops:
        if loop.kind == "spherical":
            j1 = pin.getFrameJacobian(model, data, loop.frame1, LWA)[:3]
            j2 = pin.getFrameJacobian(model, data, loop.frame2, LWA)[:3]
            rows.append(j1 - j2)
        else:
            m1m2 = data.oMf[loop.frame1].actInv(data.oMf[loop.frame2])
            j1 = pin.getFrameJacobian(model, data, loop.frame1, LOCAL)
            j2 = pin.getFrameJacobian(model, data, loop.frame2, LOCAL)
            rows.append(pin.Jlog6(m1m2) @ (j2 - m1m2.inverse().toActionMatrix() @ j1))
    return np.vstack(rows) if rows else np.zeros((0, model.nv))


def closure_drift(clm: ClosedLoopModel, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    r"""Acceleration-level drift :math:`\gamma` with :math:`\ddot r = J a + \gamma`."""
    model = clm.model
    q = _check_vec(q, model.nq, "q")
    v = _check_vec(v, model.nv, "v")
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    out = []
    for loop in clm.loops:
        if loop.kind == "spherical":
            a1 = pin.getFrameClassicalAcceleration(model, data, loop.frame1, LWA).linear
            a2 = pin.getFrameClassicalAcceleration(model, data, loop.frame2, LWA).linear
            out.append(a1 - a2)
        else:
            m2m1 = data.oMf[loop.frame2].actInv(data.oMf[loop.frame1])
            nu1 = pin.getFrameVelocity(model, data, loop.frame1, LOCAL)
            nu2 = pin.getFrameVelocity(model, data, loop.frame2, LOCAL)
            acc1 = pin.getFrameAcceleration(model, data, loop.frame1, LOCAL)
            acc2 = pin.getFrameAcceleration(model, data, loop.frame2, LOCAL)
            nu_rel = nu2 - m2m1.act(nu1)
            out.append((acc2 - m2m1.act(acc1) - nu2.cross(nu_rel)).vector)
    return np.concatenate(out) if out else np.zeros(0)


def _free_mask(nv: int, fixed_dofs) -> np.ndarray:
    mask = np.ones(nv, dtype=bool)
    if fixed_dofs is not None:
        idx = np.asarray(fixed_dofs, dtype=int)
        if idx.size and (idx.min() < 0 or idx.max() >= nv):
            raise InvalidInputError("fixed_dofs", f"indices must lie in [0, {nv}), got {idx}")
        mask[idx] = False
    return mask


def project_configuration(
    clm: ClosedLoopModel,
    data: pin.Data,
    q: np.ndarray,
    fixed_dofs: np.ndarray | None = None,
    tol: float = 1e-13,
    max_iter: int = 50,
) -> np.ndarray:
    """Project ``q`` onto the loop closures by Gauss–Newton (minimum-norm steps, backtracking).

    Args:
        clm: The model.
        data: Pinocchio data for ``clm.model``.
        q: (nq,) configuration.
        fixed_dofs: Velocity-space indices held fixed (e.g. the base and the
            tool); the others are moved.
        tol: Target on the largest residual component [m].
        max_iter: Iteration cap.

    Returns:
        (nq,) the projected configuration.

    Raises:
        ConvergenceError: The residual did not fall below ``tol``.
    """
    return project_with_residual(clm, data, q, fixed_dofs, tol, max_iter)[0]


def project_with_residual(
    clm: ClosedLoopModel,
    data: pin.Data,
    q: np.ndarray,
    fixed_dofs: np.ndarray | None,
    tol: float,
    max_iter: int,
    res: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`project_configuration`, also returning the final residual vector
    (``res``: the residual at ``q`` where the caller has it already)."""
    model = clm.model
    q = _check_vec(q, model.nq, "q").copy()
    free = _free_mask(model.nv, fixed_dofs)
    if res is None:
        res = closure_residual(clm, data, q)
    for _ in range(max_iter):
        if res.size == 0 or np.abs(res).max() <= tol:
            return q, res
        jac = closure_jacobian(clm, data, q)[:, free]
        dv = np.zeros(model.nv)
        dv[free] = -np.linalg.lstsq(jac, res, rcond=None)[0]
        # backtracking: accept the first step length that reduces the residual norm
        norm = np.linalg.norm(res)
        for _ in range(30):
            q_new = pin.integrate(model, q, dv)
            res_new = closure_residual(clm, data, q_new)
            if np.linalg.norm(res_new) < norm:
                break
            dv *= 0.5
        else:
            break  # no descent: stationary point of the residual (unreachable or converged)
        q, res = q_new, res_new
    if res.size == 0 or np.abs(res).max() <= tol:
        return q, res
    raise ConvergenceError(
        "projection onto the loop closures did not converge", float(np.abs(res).max()), max_iter
    )


_project = project_with_residual  # the model's own callers' name


def complete_velocity(
    clm: ClosedLoopModel,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    fixed_dofs: np.ndarray | None = None,
    jac: np.ndarray | None = None,
) -> np.ndarray:
    """Correct the free entries of ``v`` (minimum norm) so that ``J v = 0``.

    With the known (``fixed_dofs``) entries leaving a square, regular system
    for the free ones, this is the exact completion of the passive velocities.

    ``jac`` may pass a closure Jacobian already computed at ``q``.

    Raises:
        SingularityError: The free columns of the closure Jacobian are rank deficient
            (singular configuration).
    """
    model = clm.model
    v = _check_vec(v, model.nv, "v").copy()
    free = _free_mask(model.nv, fixed_dofs)
    if jac is None:
        jac = closure_jacobian(clm, data, q)
    v[free] -= _solve(jac[:, free], jac @ v)
    return v


def complete_acceleration(
    clm: ClosedLoopModel,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    fixed_dofs: np.ndarray | None = None,
    jac: np.ndarray | None = None,
) -> np.ndarray:
    """Correct the free entries of ``a`` (minimum norm) so that ``J a + drift = 0``.

    ``v`` must already satisfy the closures (see :func:`complete_velocity`);
    ``jac`` may pass a closure Jacobian already computed at ``q``.
    """
    model = clm.model
    a = _check_vec(a, model.nv, "a").copy()
    free = _free_mask(model.nv, fixed_dofs)
    if jac is None:
        jac = closure_jacobian(clm, data, q)
    drift = closure_drift(clm, data, q, v)
    a[free] -= _solve(jac[:, free], jac @ a + drift)
    return a


RCOND = 1e-10
"""The exact solves' guard (:func:`_solve`, :func:`solved_columns`): a square system's
solution is kept where ``max|J| max|x| / max|rhs| <= 1 / RCOND`` (a lower bound of the
condition number), else the system is treated as rank deficient."""


def solved_columns(
    jf: np.ndarray, x: np.ndarray, rhs: np.ndarray, rcond: float = RCOND
) -> np.ndarray:
    """Which columns of ``x``, the LU solutions of the square systems ``jf x = rhs``
    (``jf`` (..., m, m), ``x`` and ``rhs`` (..., m, k)), pass the exact solves' guard
    (:data:`RCOND`): finite, and ``max|jf| max|x_col| / max|rhs_col| <= 1 / rcond`` per
    system and column. (..., k) booleans: one system (2-D) or a stack (3-D) alike."""
    amplification = (
        np.abs(jf).max(axis=(-2, -1))[..., None]
        * np.abs(x).max(axis=-2)
        / np.maximum(np.abs(rhs).max(axis=-2), 1e-300)
    )
    return np.isfinite(x).all(axis=-2) & (amplification <= 1.0 / rcond)


def _solve_columns(jf: np.ndarray, rhs: np.ndarray, rcond: float = RCOND) -> np.ndarray:
    """:func:`_solve` of each column of ``rhs`` (m, k): a square system's columns in one LU
    (the same guard, column by column: :func:`solved_columns`; equal to the column solves to
    rounding, ~1e-16 relative: LAPACK's multi-column triangular solves sum in another order),
    any other shape and any refused column by :func:`_solve` itself (its errors)."""
    if jf.shape[0] == jf.shape[1] and jf.shape[0] > 0:
        try:
            x = np.linalg.solve(jf, rhs)
        except np.linalg.LinAlgError:
            x = None
        if x is not None and np.all(solved_columns(jf, x, rhs, rcond)):
            return x
    return np.stack([_solve(jf, rhs[:, k], rcond) for k in range(rhs.shape[1])], axis=1)


def _solve(jf: np.ndarray, rhs: np.ndarray, rcond: float = RCOND) -> np.ndarray:
    """Exact solve of a square system, minimum-norm least squares otherwise.

    Raises:
        SingularityError: Rank deficient (relative to ``rcond``).
    """
    if jf.shape[0] == 0:
        return np.zeros(jf.shape[1])
    if jf.shape[0] == jf.shape[1]:
        try:
            x = np.linalg.solve(jf, rhs)
        except np.linalg.LinAlgError:
            x = None
        # cheap guard: |J| |x| / |rhs| bounds the condition number from below
        if x is not None and np.all(np.isfinite(x)):
            amplification = np.abs(jf).max() * np.abs(x).max() / max(np.abs(rhs).max(), 1e-300)
            if amplification <= 1.0 / rcond:
                return x
    elif jf.shape[0] < jf.shape[1]:
        # minimum-norm solution of an underdetermined system: x = Jᵀ (J Jᵀ)⁻¹ rhs
        try:
            y = np.linalg.solve(jf @ jf.T, rhs)
        except np.linalg.LinAlgError:
            y = None
        if y is not None and np.all(np.isfinite(y)):
            x = jf.T @ y
            if np.abs(jf @ x - rhs).max() <= 1e-9 * max(np.abs(rhs).max(), 1e-300):
                return x
    else:
        x, _, rank, _ = np.linalg.lstsq(jf, rhs, rcond=rcond)
        if rank == min(jf.shape):
            return x
    s = np.linalg.svd(jf, compute_uv=False)
    raise SingularityError(
        "the closure Jacobian restricted to the free coordinates is rank deficient "
        f"(smallest singular value {s[-1]:.3e}, largest {s[0]:.3e}): the passive "
        "coordinates are not determined (singular configuration)",
        value=float(s[-1]),
        threshold=float(rcond * s[0]),
    )
