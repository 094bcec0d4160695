r"""Estimation of the base parameters: weighted least squares with the residual's statistics.

**Weighted least squares** (Gautier's two-step practice). An ordinary least
squares fit of :math:`W_b \pi_b = F` gives each actuator's residual standard
deviation :math:`\sigma_i`; the rows of actuator *i* are then weighted by
:math:`1/\sigma_i` and solved again. Residual statistics:
:math:`\hat\sigma^2 = \|r_w\|^2 / (m - r)` and
:math:`\mathrm{Cov}(\hat\pi_b) = \hat\sigma^2 (W_w^T W_w)^{-1}`, whose diagonal
gives the parameters' standard deviations (``std``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg
import scipy.optimize

from itd_pin.exceptions import InvalidInputError

MIN_PRIOR_MASS = 1e-4
"""[kg] prior mass given to massless bodies so that their log-Cholesky start exists."""
PRIOR_WEIGHT = 1e-3
"""Weight of the prior term of the consistent fit against the data term (per parameter)."""


@dataclass(frozen=True, eq=False)
class Estimate:
    """One estimate of the base parameters.

    Attributes:
        method: ``"wls"`` or ``"consistent"``.
        values: (r,) base parameters (the non-essential ones at their prior values).
        std: (r,) standard deviations (0 for the parameters held at the prior; the
            consistent fit reports the WLS ones).
        residual_rms: (n_a,) [N] RMS force residual per actuator.
        standard: (n,) the consistent fit's standard parameters (``None`` for WLS).
    """

    method: str
    values: np.ndarray
    std: np.ndarray
    residual_rms: np.ndarray
    standard: np.ndarray | None = None


def residual_rms(w: np.ndarray, f: np.ndarray, x: np.ndarray, n_a: int) -> np.ndarray:
    """(n_a,) RMS per actuator of the residual ``w x - f`` (``n_a`` rows per sample)."""
    r = (w @ x - f).reshape(-1, n_a)
    return np.sqrt(np.mean(r**2, axis=0))


def weighted_least_squares(w: np.ndarray, f: np.ndarray, n_a: int) -> tuple[Estimate, np.ndarray]:
    """Two-step WLS of ``w x = f`` with per-actuator weights (module doc).

    Args:
        w: (m, r) base regressor, rows sample-major (``k n_a + i``).
        f: (m,) measured forces.
        n_a: number of actuators.

    Returns:
        ``(estimate, row_weights (m,))``.
    """
    x0 = np.linalg.lstsq(w, f, rcond=None)[0]
    sigma = residual_rms(w, f, x0, n_a)
    sigma = np.maximum(sigma, 1e-12 * max(float(np.abs(f).max()), 1e-300))
    weights = np.tile(1.0 / sigma, w.shape[0] // n_a)
    ww, fw = w * weights[:, None], f * weights
    x, *_ = np.linalg.lstsq(ww, fw, rcond=None)
    dof = max(w.shape[0] - w.shape[1], 1)
    s2 = float(np.sum((ww @ x - fw) ** 2)) / dof
    _, r_fac = np.linalg.qr(ww)
    rinv = scipy.linalg.solve_triangular(r_fac, np.eye(r_fac.shape[0]))
    std = np.sqrt(s2 * np.sum(rinv**2, axis=1))
    return Estimate("wls", x, std, residual_rms(w, f, x, n_a)), weights


def _log_cholesky(pi10: np.ndarray) -> np.ndarray:
    """Log-Cholesky parameters (Pinocchio's order) of a body with a positive definite
    pseudo-inertia: ``J = U Uᵀ``, ``U`` upper triangular."""
    pseudo = pin.PseudoInertia.FromDynamicParameters(pi10).toMatrix()
    flip = np.eye(4)[::-1]
    u = flip @ np.linalg.cholesky(flip @ pseudo @ flip) @ flip
    alpha = np.log(u[3, 3])
    u = u / u[3, 3]
    theta = np.array(
        [alpha, np.log(u[0, 0]), np.log(u[1, 1]), np.log(u[2, 2]),
         u[0, 1], u[1, 2], u[0, 2], u[0, 3], u[1, 3], u[2, 3]]
    )  # fmt: skip
    back = pin.LogCholeskyParameters(theta).toDynamicParameters()
    if not np.allclose(back, pi10, rtol=1e-8, atol=1e-14):
        raise InvalidInputError("prior", "log-Cholesky conversion failed")
    return theta


def _nearest_physical(pi10: np.ndarray, floor_mass: float) -> np.ndarray:
    """A body's parameters with its pseudo-inertia's eigenvalues clipped to stay positive
    (massless bodies get ``floor_mass`` and a 5 mm sphere's inertia)."""
    pseudo = pin.PseudoInertia.FromDynamicParameters(pi10).toMatrix()
    pseudo = 0.5 * (pseudo + pseudo.T)
    vals, vecs = np.linalg.eigh(pseudo)
    floor = max(floor_mass, abs(pi10[0])) * 1e-6
    if vals.min() > floor:
        return pi10
    fixed = (vecs * np.maximum(vals, floor)) @ vecs.T
    if fixed[3, 3] < floor_mass:  # no mass: a small sphere at the frame origin
        fixed = np.diag([1e-5 * floor_mass] * 3 + [floor_mass])
    return pin.PseudoInertia.FromMatrix(fixed).toDynamicParameters()


def physically_consistent(
    w: np.ndarray,
    f: np.ndarray,
    weights: np.ndarray,
    k_mat: np.ndarray,
    estimated: np.ndarray,
    prior: np.ndarray,
    n_bodies: int,
    wls: Estimate,
    n_a: int,
) -> Estimate:
    r"""The physically consistent estimate: every body through Pinocchio's log-Cholesky
    parameters (``pin.LogCholeskyParameters``: a pseudo-inertia :math:`UU^T`, positive
    definite for every :math:`\theta`, so mass > 0, inertia positive definite and its
    triangle inequalities hold), friction coefficients >= 0.

    Minimises (``scipy.optimize.least_squares``, analytic Jacobian from
    ``calculateJacobian``) the weighted force residual of the estimated base parameters
    — compressed by the QR factor of the weighted base regressor, so the cost does not
    grow with the recording — plus, with a small weight, the distance of the held base
    parameters and of the standard parameters from the prior (it only fixes what the
    data do not see). Starts from the prior moved (least scaled change) onto the WLS
    base parameters, each body projected onto physical inertias.

    One function on purpose: the residual and Jacobian are closures over the scaling set up here.

    Args:
        w: (m, r) base regressor; ``f`` (m,) forces; ``weights`` (m,) WLS row weights.
        k_mat: (r, n) the standard-to-base mapping ``K``.
        estimated: (r,) mask of the base parameters estimated from the data (the others
            are held at the prior).
        prior: (n,) standard parameters (the nominal model).
        n_bodies: bodies (10 parameters each) at the start of the standard vector.
        wls: the WLS estimate (start; its standard deviations are reported).
    """
    n_std = prior.size
    nb10 = 10 * n_bodies
    live = np.abs(k_mat[:, :nb10]).reshape(-1, n_bodies, 10).max(axis=(0, 2)) > 0
    bodies = np.flatnonzero(live)
    fric = np.arange(nb10, n_std)
    prior = prior.astype(float).copy()
    for b in bodies:
        prior[10 * b : 10 * b + 10] = _nearest_physical(prior[10 * b : 10 * b + 10], MIN_PRIOR_MASS)
    scale = np.maximum(np.abs(prior), 1e-12)
    for b in bodies:  # per body: mass, mass x 20 mm, mass x (20 mm)^2
        m = max(prior[10 * b], MIN_PRIOR_MASS)
        scale[10 * b : 10 * b + 10] = np.r_[m, np.full(3, m * 0.02), np.full(6, m * 4e-4)]
    scale[fric] = np.maximum(scale[fric], 0.1)
    base_scale = np.abs(k_mat) @ scale
    start = (
        prior
        + scale * np.linalg.lstsq(k_mat * scale[None, :], wls.values - k_mat @ prior, rcond=None)[0]
    )
    for b in bodies:
        start[10 * b : 10 * b + 10] = _nearest_physical(start[10 * b : 10 * b + 10], MIN_PRIOR_MASS)
    theta0 = np.concatenate([_log_cholesky(start[10 * b : 10 * b + 10]) for b in bodies])
    x0 = np.concatenate([theta0, np.maximum(start[fric], 0.0)])
    cols = np.flatnonzero(estimated)
    ww = w[:, cols] * weights[:, None]
    fw = (f - w[:, ~estimated] @ wls.values[~estimated]) * weights
    q_fac, r_fac = np.linalg.qr(ww)
    z = q_fac.T @ fw
    k_est, k_held = k_mat[cols], k_mat[~estimated]
    held_target = wls.values[~estimated]
    lam = np.sqrt(PRIOR_WEIGHT)
    nt = 10 * bodies.size
    prior_rows = np.r_[np.concatenate([np.arange(10 * b, 10 * b + 10) for b in bodies]), fric]
    prior_rows = prior_rows.astype(int)

    def unpack(x):
        pi = prior.copy()
        jac = np.zeros((n_std, x.size))
        for k, b in enumerate(bodies):
            lc = pin.LogCholeskyParameters(x[10 * k : 10 * k + 10])
            pi[10 * b : 10 * b + 10] = lc.toDynamicParameters()
            jac[10 * b : 10 * b + 10, 10 * k : 10 * k + 10] = lc.calculateJacobian()
        pi[fric] = x[nt:]
        jac[fric, nt + np.arange(fric.size)] = 1.0
        return pi, jac

    def fun(x):
        pi, _ = unpack(x)
        return np.r_[
            r_fac @ (k_est @ pi) - z,
            (k_held @ pi - held_target) / base_scale[~estimated],
            lam * (pi[prior_rows] - prior[prior_rows]) / scale[prior_rows],
        ]

    def jacobian(x):
        _, jac = unpack(x)
        return np.vstack([
            r_fac @ k_est @ jac,
            (k_held @ jac) / base_scale[~estimated][:, None],
            lam * jac[prior_rows] / scale[prior_rows][:, None],
        ])  # fmt: skip

    lower = np.r_[np.full(nt, -np.inf), np.zeros(fric.size)]
    sol = scipy.optimize.least_squares(
        fun, x0, jac=jacobian, bounds=(lower, np.full(x0.size, np.inf)), method="trf",
        xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=300,
    )  # fmt: skip
    pi, _ = unpack(sol.x)
    values = k_mat @ pi
    return Estimate("consistent", values, wls.std, residual_rms(w, f, values, n_a), pi)
