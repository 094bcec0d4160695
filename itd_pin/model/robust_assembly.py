r"""Assembly where Gauss–Newton stalls: Levenberg–Marquardt with restarts (issue 27).

A chain's reference configuration is its neutral configuration (or the user's
``q_guess``) projected onto the closures by Gauss–Newton
(:func:`~itd_pin.model.closures.project_with_residual`). From a neutral configuration
far from any assembly (Gepetto's ``kangaroo_like``: residual 0.08 m after 200 iterations)
that stalls on a stationary point of the residual. :func:`assemble_robustly` then solves

.. math:: \min_{\delta}\ \tfrac12 \lVert r(q \oplus \delta) \rVert^2

by damped least squares on Pinocchio's closure Jacobians (Levenberg–Marquardt: the step
:math:`-(J^T J + \mu I)^{-1} J^T r`, the damping :math:`\mu` raised where a step fails,
lowered where it succeeds, a backtracking line search along each step), first from the
start and then from perturbed starts (seeded), and keeps, among the assemblies found,
the one nearest the start (:math:`\lVert q \ominus q_0 \rVert`); Gauss–Newton then polishes
it to the tolerance. When none closes, the error says the best residual reached and the
loop that stays open.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import AssemblyError, ConvergenceError
from itd_pin.model import closures
from itd_pin.model.loader import ClosedLoopModel

LM_ITERATIONS = 300
"""Levenberg–Marquardt iterations per start."""
RESTARTS = 8
"""Perturbed starts tried after the start itself."""
PERTURBATION = (0.1, 0.3, 1.0)
"""[rad or m] Standard deviations of the perturbed starts (cycled): near ones first."""
ACCEPT = 1e-9
"""[m] Largest residual at which a Levenberg–Marquardt solution is handed to the polish."""


def levenberg_marquardt(
    clm: ClosedLoopModel,
    data: pin.Data,
    q: np.ndarray,
    free: np.ndarray,
    iterations: int = LM_ITERATIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least squares on the closures from ``q``, moving the coordinates ``free``
    (v indices). Returns the last configuration and its residual vector."""
    model = clm.model
    res = closures.closure_residual(clm, data, q)
    cost, mu = float(res @ res), 1e-3
    for _ in range(iterations):
        if np.abs(res).max() <= ACCEPT:
            break
        jac = closures.closure_jacobian(clm, data, q)[:, free]
        grad = jac.T @ res
        hess = jac.T @ jac
        accepted = False
        for _ in range(12):  # raise the damping until a step lowers the cost
            step = -np.linalg.solve(hess + mu * np.eye(free.size), grad)
            dv = np.zeros(model.nv)
            dv[free] = step
            alpha = 1.0
            for _ in range(8):  # backtracking line search along the step
                q_new = pin.integrate(model, q, alpha * dv)
                res_new = closures.closure_residual(clm, data, q_new)
                cost_new = float(res_new @ res_new)
                if cost_new < cost:
                    break
                alpha *= 0.5
            if cost_new < cost:
                accepted = True
                q, res, cost = q_new, res_new, cost_new
                mu = max(mu / 3.0, 1e-12)
                break
            mu *= 5.0
        if not accepted:
            break  # a stationary point of the residual
    return q, res


def _open_loop(clm: ClosedLoopModel, res: np.ndarray) -> tuple[str, float]:
    """The loop with the largest gap in the stacked residual ``res``, and that gap."""
    worst, name, start = -1.0, "", 0
    for loop in clm.loops:
        gap = float(np.abs(res[start : start + loop.size]).max())
        if gap > worst:
            worst, name = gap, loop.name
        start += loop.size
    return name, worst


def assemble_robustly(
    clm: ClosedLoopModel,
    data: pin.Data,
    q0: np.ndarray,
    fixed_v: np.ndarray,
    tol: float,
    source: str,
    seed: int = 0,
    start_name: str = "the reference configuration",
) -> np.ndarray:
    """The assembly nearest ``q0`` (closures to ``tol``), the coordinates ``fixed_v`` held.

    ``start_name`` names ``q0`` in the error (``"q_guess"`` when the user gave it).

    Raises:
        AssemblyError: No start closes the loops; the message names the best residual
            and the loop that stays open.
    """
    model = clm.model
    free = np.setdiff1d(np.arange(model.nv), fixed_v)
    rng = np.random.default_rng(seed)
    found, best = [], None
    for k in range(RESTARTS + 1):
        start = q0.copy()
        if k:
            kick = np.zeros(model.nv)
            kick[free] = rng.normal(0.0, PERTURBATION[(k - 1) % len(PERTURBATION)], free.size)
            start = pin.integrate(model, q0, kick)
        q, res = levenberg_marquardt(clm, data, start, free)
        gap = float(np.abs(res).max()) if res.size else 0.0
        if best is None or gap < best[0]:
            best = (gap, res)
        if gap <= ACCEPT:
            try:
                q, _ = closures.project_with_residual(clm, data, q, fixed_v, tol, 50)
            except ConvergenceError:
                continue
            found.append(q)
    if not found:
        loop, gap = _open_loop(clm, best[1])
        raise AssemblyError(
            f"{source}: the loops do not close from {start_name}, nor from "
            f"{RESTARTS} perturbed starts (Levenberg-Marquardt); loop {loop!r} stays open "
            f"by {gap:.3e}; "
            + (
                "pass q_guess near an assembly"
                if start_name == "the reference configuration"
                else f"give a {start_name} nearer an assembly"
            ),
            best[0],
            LM_ITERATIONS * (RESTARTS + 1),
        )
    distance = [np.linalg.norm(pin.difference(model, q0, q)[free]) for q in found]
    return found[int(np.argmin(distance))]
