r"""The closed chain's force balance, shared by the Python reference and the compiled core.

RNEA on the spanning tree gives the generalised force :math:`\tau = M(q)a + h(q, v)`; the
mechanism supplies it through its actuators, its loop closures and (a free root) the
hand:

.. math::
    \tau = S_a^T F + J_c^T \lambda + S_r^T w

:func:`force_system` is the matrix :math:`[S_a^T\; J_c^T\; S_r^T]`, :func:`solve_force_system`
its solve (also for a matrix right-hand side: identification's regressors) and
:class:`ClosedLoopForces` the solution ``(F, λ, w)`` with the tree's :math:`\tau`.
:func:`~itd_pin.dynamics.closed_loop.closed_loop_inverse_dynamics` (the Python reference)
and :class:`~itd_pin.compiled.closed_loop.CompiledClosedLoop` (the compiled core, which
solves the same system in C++) both return :class:`ClosedLoopForces`; it lives below both
so that neither imports the other's module for it (the compiled path must not import the
reference that dispatches to it). NumPy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.exceptions import SingularityError


def force_system(
    nv: int, jac: np.ndarray, actuated_v: np.ndarray, root_v: np.ndarray
) -> np.ndarray:
    r"""The matrix :math:`[S_a^T\; J_c^T\; S_r^T]` (nv, n_a + n_c + n_r) of the module doc.

    Its solution for a right-hand side :math:`\tau` is ``(F, λ, w)``; for a matrix
    right-hand side (e.g. the tree's joint-torque regressor) the same elimination
    gives the closed chain's regressors (:mod:`itd_pin.identification.regressor`).
    """
    n_a, n_c, n_r = actuated_v.size, jac.shape[0], root_v.size
    system = np.zeros((nv, n_a + n_c + n_r))
    system[actuated_v, np.arange(n_a)] = 1.0
    system[:, n_a : n_a + n_c] = jac.T
    system[root_v, n_a + n_c + np.arange(n_r)] = 1.0
    return system


def solve_force_system(
    system: np.ndarray, rhs: np.ndarray, tol: float = 1e-8
) -> tuple[np.ndarray, float]:
    """Solve :func:`force_system` for a vector or matrix ``rhs`` (exact if square, else lstsq).

    Returns:
        ``(x, residual)``: the solution and the largest absolute residual.

    Raises:
        SingularityError: singular (or so ill-conditioned that the solution is the
            rounding's: :func:`amplified`), or the residual exceeds ``tol`` relative to ``rhs``
            (the motion cannot be produced by the actuators and closures).
    """
    if system.shape[0] == system.shape[1]:
        singular = SingularityError(
            "closed-loop inverse dynamics: the actuator/closure system is singular"
        )
        try:
            x = np.linalg.solve(system, rhs)
        except np.linalg.LinAlgError:
            raise singular from None
        if amplified(system, x, rhs):
            raise singular
    else:
        x = np.linalg.lstsq(system, rhs, rcond=None)[0]
    residual = float(np.abs(system @ x - rhs).max()) if rhs.size else 0.0
    scale = max(1.0, float(np.abs(rhs).max())) if rhs.size else 1.0
    if residual > tol * scale:
        raise SingularityError(
            f"closed-loop inverse dynamics: residual {residual:.3e} — the motion cannot be "
            "produced by the given actuators and closures",
            value=residual,
            threshold=tol,
        )
    return x, residual


AMPLIFICATION_LIMIT = 1e10
"""A square solve whose ``max|A| max|x| / max|b|`` exceeds this is singular (the rounding
of a rank-deficient LU: the five-bar with one actuator gave a closure force of -1e16 N
with a zero residual). The compiled core makes the same test (``src/closed_loop.cpp``)."""


def amplified(system: np.ndarray, x: np.ndarray, rhs: np.ndarray) -> bool:
    """Whether the solution ``x`` of the square ``system x = rhs`` is amplified beyond
    :data:`AMPLIFICATION_LIMIT` (``max|system| max|x| / max|rhs|``, rhs 0 never is)."""
    if not x.size:
        return False
    scale = max(float(np.abs(rhs).max()), 1e-300)
    return float(np.abs(system).max()) * float(np.abs(x).max()) > AMPLIFICATION_LIMIT * scale


@dataclass(frozen=True)
class ClosedLoopForces:
    """Solution of closed-loop inverse dynamics
    (:func:`~itd_pin.dynamics.closed_loop.closed_loop_inverse_dynamics`, either backend).

    Attributes:
        actuator: (n_a,) generalised forces on the actuated coordinates [N] or [N m].
        closure: (n_c,) loop-closure forces (for a spherical loop: the force [N], world
            axes, that link 2 exerts on link 1 at the anchor).
        root_wrench: (6,) wrench on the root body, local frame (zeros for a fixed root).
        tau_tree: (nv,) RNEA of the tree.
        residual: largest absolute residual of the linear solve (0 for a regular system).
    """

    actuator: np.ndarray
    closure: np.ndarray
    root_wrench: np.ndarray
    tau_tree: np.ndarray
    residual: float


__all__ = ["ClosedLoopForces", "force_system", "solve_force_system"]
