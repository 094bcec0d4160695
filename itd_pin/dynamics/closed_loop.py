r"""Closed-loop inverse dynamics on any :class:`~itd_pin.model.loader.ClosedLoopModel`.

Pinocchio has no closed-chain inverse dynamics; we build it from its parts.
RNEA on the spanning tree gives :math:`\tau = M(q)a + h(q, v)`. The real
mechanism supplies that generalised force through three channels:

.. math::
    \tau = S_a^T F + J_c^T \lambda + S_r^T w

actuator forces :math:`F` on the actuated coordinates, loop-closure forces
:math:`\lambda` (for a spherical loop: the force [N], world axes, that link 2
exerts on link 1 at the anchor), and, for a free-flying root, the wrench
:math:`w` that the environment (the hand) applies to the root body (force [N],
torque [N m] in the root's local frame, Pinocchio's free-flyer convention).
All unknowns are solved together in one linear system
(:mod:`itd_pin.numerics.force_system`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.compiled import CompiledClosedLoop, check_backend
from itd_pin.exceptions import InvalidInputError
from itd_pin.model import closures
from itd_pin.model.loader import ClosedLoopModel
from itd_pin.numerics.force_system import ClosedLoopForces, force_system, solve_force_system


def closed_loop_inverse_dynamics(
    clm: ClosedLoopModel,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    actuated_v: np.ndarray,
    root_v: np.ndarray | None = None,
    tol: float = 1e-8,
    jac: np.ndarray | None = None,
    backend: str = "compiled",
) -> ClosedLoopForces:
    """Actuator, loop-closure and root forces that produce the motion ``(q, v, a)``.

    ``(q, v, a)`` must satisfy the closures (see
    :func:`~itd_pin.model.closures.complete_acceleration`).

    Args:
        clm: Model with loop closures.
        data: Its Pinocchio data.
        q, v, a: Configuration (nq,), velocity and acceleration (nv,).
        actuated_v: v indices of the actuated coordinates.
        root_v: v indices of a free-flying root (6), or ``None`` for a fixed root.
        tol: Relative residual above which the motion is declared not realisable.
        jac: The closure Jacobian at ``q`` when already computed (Python backend).
        backend: ``"compiled"`` (one call into :mod:`itd_pin._core`; ``data`` and
            ``jac`` unused) or ``"python"`` (this reference implementation).

    Raises:
        SingularityError: The system is singular or the motion cannot be produced
            by the actuators (residual above ``tol``).
    """
    if check_backend(backend) == "compiled":
        return CompiledClosedLoop.from_closed_loop_model(clm).inverse_dynamics(
            q, v, a, actuated_v, root_v, tol
        )
    model = clm.model
    actuated_v = np.asarray(actuated_v, dtype=int)
    root_v = np.zeros(0, dtype=int) if root_v is None else np.asarray(root_v, dtype=int)
    for name, idx in (("actuated_v", actuated_v), ("root_v", root_v)):
        if idx.size and (idx.min() < 0 or idx.max() >= model.nv):
            raise InvalidInputError(name, f"indices must lie in [0, {model.nv}), got {idx}")
    tau = pin.rnea(model, data, q, v, a)
    if jac is None:
        jac = closures.closure_jacobian(clm, data, q)
    n_a, n_c, n_r = actuated_v.size, jac.shape[0], root_v.size
    system = force_system(model.nv, jac, actuated_v, root_v)
    x, residual = solve_force_system(system, tau, tol)
    return ClosedLoopForces(
        actuator=x[:n_a],
        closure=x[n_a : n_a + n_c],
        root_wrench=x[n_a + n_c :] if n_r else np.zeros(6),
        tau_tree=tau,
        residual=residual,
    )
