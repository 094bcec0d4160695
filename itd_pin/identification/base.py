r"""The base (identifiable) parameters, found numerically from stacked regressors.

Many standard parameters never reach the actuators alone: a body moving only in
translation shows no inertia, bodies joined at a point share their masses,
the hand-held root's wrench absorbs the root body. The regressor ``W`` stacked
over generic states has rank :math:`r < n`. QR with column pivoting
(``scipy.linalg.qr(..., pivoting=True)``) of ``W`` — columns scaled to unit norm
first, so that units do not decide — splits the columns into ``r`` independent
ones :math:`W_1` and dependent ones :math:`W_2 = W_1 \beta`
(:math:`\beta = R_{11}^{-1} R_{12}`, rescaled). Then

.. math::
    W \pi = W_1 (\pi_1 + \beta \pi_2) = W_1\, \pi_b, \qquad \pi_b = K \pi

``K`` is the documented mapping from the standard to the base parameters
(:meth:`BaseParameters.expressions` writes each base parameter as the sum of
standard parameters it gathers). Columns that are zero everywhere are
unidentifiable outright (:attr:`BaseParameters.unidentifiable`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from itd_pin.exceptions import InvalidInputError

RANK_TOLERANCE = 1e-8
"""A pivot ``|R_kk|`` below this fraction of ``|R_00|`` (unit-norm columns) is rank loss."""


@dataclass(frozen=True, eq=False)
class BaseParameters:
    """The base parameter set and its mapping from the standard parameters.

    Attributes:
        names: (n,) standard parameter names.
        independent: (r,) indices of the standard parameters kept (pivot order).
        dependent: (n - r,) indices of the others.
        beta: (r, n - r) ``π_b = π[independent] + beta @ π[dependent]``.
        unidentifiable: indices of standard parameters whose columns vanish.
    """

    names: tuple[str, ...]
    independent: np.ndarray
    dependent: np.ndarray
    beta: np.ndarray
    unidentifiable: np.ndarray

    @property
    def n_base(self) -> int:
        """Number of base parameters ``r``."""
        return int(self.independent.size)

    @property
    def matrix(self) -> np.ndarray:
        """``K`` (r, n): ``π_b = K π``."""
        k = np.zeros((self.n_base, len(self.names)))
        k[np.arange(self.n_base), self.independent] = 1.0
        k[:, self.dependent] = self.beta
        return k

    def project(self, standard: np.ndarray) -> np.ndarray:
        """Base parameters (r,) of a standard parameter vector (n,)."""
        standard = np.asarray(standard, dtype=float)
        if standard.shape != (len(self.names),):
            raise InvalidInputError(
                "standard", f"expected shape ({len(self.names)},), got {standard.shape}"
            )
        return standard[self.independent] + self.beta @ standard[self.dependent]

    def reduce(self, regressor: np.ndarray) -> np.ndarray:
        """The base regressor ``W_1`` (..., r) of a standard regressor (..., n)."""
        return np.asarray(regressor)[..., self.independent]

    def base_names(self) -> list[str]:
        """Short names: the standard parameter each base parameter is led by (``+ ...``
        when others are gathered into it)."""
        out = []
        for i, j in enumerate(self.independent):
            more = np.any(np.abs(self.beta[i]) > 0)
            out.append(self.names[j] + (" + ..." if more else ""))
        return out

    def expressions(self, digits: int = 6) -> list[str]:
        """Each base parameter as ``name + c·name + ...`` (coefficients rounded)."""
        out = []
        for i, j in enumerate(self.independent):
            terms = [self.names[j]]
            for k, c in zip(self.dependent, self.beta[i], strict=True):
                if c != 0.0:
                    terms.append(f"{c:+.{digits}g}·{self.names[k]}")
            out.append(" ".join(terms))
        return out

    def leads(self, suffix: str) -> np.ndarray:
        """Boolean mask (r,) of base parameters led by a standard parameter named ``*suffix``."""
        return np.array([self.names[j].endswith(suffix) for j in self.independent])


def default_priority(
    names: Sequence[str], body_masses: dict[str, float] | None = None
) -> np.ndarray:
    """Column order in which base parameters are chosen to lead: friction, then masses,
    first moments, inertias; within a kind the heavier bodies first (``body_masses``:
    ``{joint name: [kg]}``, e.g. the nominal model's), then the parameter order."""
    kinds = ("m", "mc_x", "mc_y", "mc_z")
    masses = body_masses or {}

    def key(i):
        name = names[i]
        joint, dot, kind = name.rpartition(".")
        if not dot:  # friction columns
            return (0, 0.0, i)
        rank = 1 + (kinds.index(kind) if kind in kinds else len(kinds))
        return (rank, -float(masses.get(joint, 0.0)), i)

    return np.array(sorted(range(len(names)), key=key), dtype=int)


def find_base_parameters(
    regressor: np.ndarray,
    names: Sequence[str],
    tol: float = RANK_TOLERANCE,
    clean: float = 1e-9,
    priority: Sequence[int] | np.ndarray | None = None,
) -> BaseParameters:
    """Base parameters of a stacked regressor over generic (random) states.

    The rank comes from QR with column pivoting of the column-normalised
    regressor. Which ``r`` columns lead is then chosen in ``priority`` order
    (default :func:`default_priority`): a column is kept when it is independent of
    those kept before it (Gram–Schmidt residual above ``tol``), so that, e.g., a
    slider's mass leads the base parameter that gathers the masses moving with it.

    Args:
        regressor: (m, n) stacked standard regressor, m >= n rows recommended.
        names: (n,) standard parameter names.
        tol: rank tolerance on the pivots of the column-normalised R factor.
        clean: entries of β below this (relative to the column scales) are set to 0
            (round-off, not structure).
        priority: column indices in the preferred leading order.

    Raises:
        InvalidInputError: shapes disagree or the regressor has NaN.
    """
    w = np.asarray(regressor, dtype=float)
    names = tuple(names)
    if w.ndim != 2 or w.shape[1] != len(names):
        raise InvalidInputError("regressor", f"expected shape (m, {len(names)}), got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise InvalidInputError("regressor", "contains NaN or inf")
    norms = np.linalg.norm(w, axis=0)
    scale = norms.max() if norms.size else 0.0
    live = np.flatnonzero(norms > 1e-12 * max(scale, 1e-300))
    dead = np.setdiff1d(np.arange(w.shape[1]), live)
    ws = w[:, live] / norms[live]
    _, r_fac, piv = scipy.linalg.qr(ws, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r_fac))
    rank = int(np.sum(diag > tol * diag[0])) if diag.size else 0
    order = default_priority(names) if priority is None else np.asarray(priority, dtype=int)
    pos = {c: k for k, c in enumerate(live)}
    chosen: list[int] = []
    basis = np.zeros((ws.shape[0], 0))
    for c in order:
        if c not in pos or len(chosen) == rank:
            continue
        col = ws[:, pos[c]]
        res = col - basis @ (basis.T @ col)
        res -= basis @ (basis.T @ res)  # re-orthogonalise (classical Gram-Schmidt twice)
        norm = np.linalg.norm(res)
        if norm > tol * diag[0]:
            chosen.append(pos[c])
            basis = np.column_stack([basis, res / norm])
    if len(chosen) < rank:  # the preferred order missed some: fall back on the pivots
        chosen = list(piv[:rank])
    ind_local = np.array(chosen, dtype=int)
    dep_local = np.setdiff1d(np.arange(live.size), ind_local)
    beta_s = np.linalg.lstsq(ws[:, ind_local], ws[:, dep_local], rcond=None)[0]
    beta_s[np.abs(beta_s) < clean] = 0.0
    # back to unscaled columns: W2 = W1 diag(1/n1) beta_s diag(n2)
    n1, n2 = norms[live][ind_local], norms[live][dep_local]
    beta_live = beta_s / n1[:, None] * n2[None, :]
    independent = live[ind_local]
    dependent = np.r_[live[dep_local], dead].astype(int)
    beta = np.hstack([beta_live, np.zeros((rank, dead.size))])
    return BaseParameters(
        names=names,
        independent=independent,
        dependent=dependent,
        beta=beta,
        unidentifiable=dead,
    )


def condition_number(base_regressor: np.ndarray) -> float:
    """Condition number of a base regressor with its columns scaled to unit norm (inf if a
    column vanishes): the excitation measure the designer minimises and the estimator checks."""
    w = np.asarray(base_regressor, dtype=float)
    norms = np.linalg.norm(w, axis=0)
    if np.any(norms == 0):
        return float("inf")
    s = np.linalg.svd(w / norms, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def weakest_parameters(
    base_regressor: np.ndarray, names: Sequence[str], threshold: float, count: int = 5
) -> list[str]:
    """Names of the base parameters that dominate the singular directions whose
    singular value is below ``s_max / threshold`` (at least the weakest one)."""
    w = np.asarray(base_regressor, dtype=float)
    norms = np.linalg.norm(w, axis=0)
    norms[norms == 0] = 1.0
    _, s, vt = np.linalg.svd(w / norms, full_matrices=False)
    weak = np.flatnonzero(s < s[0] / threshold)
    if weak.size == 0:
        weak = np.array([s.size - 1])
    share = np.max(np.abs(vt[weak]), axis=0)
    order = np.argsort(share)[::-1][:count]
    return [names[i] for i in order if share[i] > 0.1] or [names[order[0]]]
