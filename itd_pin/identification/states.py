"""Full tree states of a closed chain from its actuated coordinates (forward kinematics).

A recording holds the actuated coordinates (encoders) only. The passive ones
follow from the closures: the configuration by Gauss–Newton projection with the
actuated (and root) coordinates held (:func:`~itd_pin.model.closures.project_configuration`),
started from the previous sample's solution, so the chain stays on its assembly
branch; velocities and accelerations by the closure equations at velocity and
acceleration level (:func:`~itd_pin.model.closures.complete_velocity`,
:func:`~itd_pin.model.closures.complete_acceleration`). Generic: any
:class:`~itd_pin.model.loader.ClosedLoopModel`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import InvalidInputError
from itd_pin.model import closures

if TYPE_CHECKING:
    from itd_pin.identification.regressor import ClosedChainRegressor


def actuated_q_indices(model: pin.Model, actuated_v: np.ndarray) -> np.ndarray:
    """q indices of one-dof actuated joints given by their v indices.

    Raises:
        InvalidInputError: an index is not the coordinate of a one-dof joint.
    """
    out = []
    for iv in actuated_v:
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.idx_v == iv and joint.nv == 1 and joint.nq == 1:
                out.append(joint.idx_q)
                break
        else:
            raise InvalidInputError(
                "actuated_v", f"v index {iv} is not the coordinate of a one-dof joint"
            )
    return np.array(out, dtype=int)


def root_q_slice(model: pin.Model, root_v: np.ndarray) -> slice | None:
    """The q slice (7) of a free-flyer root given by its v indices (6), or ``None``."""
    if root_v.size == 0:
        return None
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.idx_v == root_v[0] and joint.nv == 6:
            return slice(joint.idx_q, joint.idx_q + joint.nq)
    raise InvalidInputError("root_v", f"v index {root_v[0]} does not start a free-flyer joint")


def complete_states(
    regressor: ClosedChainRegressor,
    q_guess: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    root: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    tol: float = 1e-12,
    times: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closure-consistent ``(q, v, a)`` (N, nq/nv/nv) along actuated trajectories.

    With ``times`` [s] each projection starts from the previous sample advanced by its
    velocity and acceleration (``q ⊕ (v Δt + a Δt²/2)``, ``pin.integrate``), which
    saves Gauss–Newton iterations; the result is the same.

    Args:
        regressor: a :class:`~itd_pin.identification.regressor.ClosedChainRegressor`
            (its model, actuated and root indices are used).
        q_guess: (nq,) configuration near the first sample, on the intended assembly branch.
        positions, velocities, accelerations: (N, n_a) actuated coordinates [m] or [rad]
            and their rates.
        root: ``(pose (N, 7) xyz+quaternion, twist (N, 6) local, acceleration (N, 6) spatial,
            local)`` of a free-flying root, or ``None`` (held at ``q_guess``, at rest).
        tol: closure residual target [m].

    Raises:
        ConvergenceError: the projection failed (a sample is not reachable).
        SingularityError: a sample is at a singular configuration.
    """
    reg = regressor
    model, clm, data = reg.model, reg.clm, reg.data
    qa_idx = actuated_q_indices(model, reg.actuated_v)
    root_q = root_q_slice(model, reg.root_v)
    held = np.r_[reg.actuated_v, reg.root_v].astype(int)
    pos, vel, acc = (
        np.atleast_2d(np.asarray(x, dtype=float)) for x in (positions, velocities, accelerations)
    )
    n = pos.shape[0]
    for name, arr in (("positions", pos), ("velocities", vel), ("accelerations", acc)):
        if arr.shape != (n, reg.n_actuated):
            raise InvalidInputError(
                name, f"expected shape ({n}, {reg.n_actuated}), got {arr.shape}"
            )
    qs = np.empty((n, model.nq))
    vs = np.zeros((n, model.nv))
    accs = np.zeros((n, model.nv))
    q = np.array(q_guess, dtype=float)
    for k in range(n):
        if times is not None and k > 0:
            dt = float(times[k] - times[k - 1])
            q = pin.integrate(model, q, vs[k - 1] * dt + 0.5 * accs[k - 1] * dt * dt)
        q[qa_idx] = pos[k]
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        if root is not None and root_q is not None:
            q[root_q] = root[0][k]
            v[reg.root_v] = root[1][k]
            a[reg.root_v] = root[2][k]
        q = closures.project_configuration(clm, data, q, fixed_dofs=held, tol=tol)
        v[reg.actuated_v] = vel[k]
        a[reg.actuated_v] = acc[k]
        jac = closures.closure_jacobian(clm, data, q)
        v = closures.complete_velocity(clm, data, q, v, fixed_dofs=held, jac=jac)
        a = closures.complete_acceleration(clm, data, q, v, a, fixed_dofs=held, jac=jac)
        qs[k], vs[k], accs[k] = q, v, a
    return qs, vs, accs


def random_states(
    regressor: ClosedChainRegressor,
    q_reference: np.ndarray,
    n: int,
    rng: np.random.Generator,
    amplitude: float = 0.02,
    rate: float = 0.5,
    root_motion: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded random closure-consistent states about an assembled configuration.

    Actuated coordinates ``q_reference ± amplitude``, rates ``N(0, rate)``,
    accelerations ``N(0, 10 rate)``; with ``root_motion`` the root also gets a
    random pose, twist and acceleration (the hand-held case), otherwise it rests
    at its ``q_reference`` pose. For the base-parameter analysis
    (:func:`~itd_pin.identification.base.find_base_parameters`) of that experiment class.
    """
    reg = regressor
    qa_idx = actuated_q_indices(reg.model, reg.actuated_v)
    n_a = reg.n_actuated
    pos = q_reference[qa_idx] + rng.uniform(-amplitude, amplitude, (n, n_a))
    vel = rng.normal(0.0, rate, (n, n_a))
    acc = rng.normal(0.0, 10.0 * rate, (n, n_a))
    root = None
    if root_motion and reg.root_v.size:
        poses = np.array(
            [
                pin.SE3ToXYZQUAT(pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.1))
                for _ in range(n)
            ]
        )
        root = (poses, rng.normal(0.0, 1.0, (n, 6)), rng.normal(0.0, 5.0, (n, 6)))
    # each sample from the reference (not a continuation): independent, same assembly branch
    out = [complete_states(reg, q_reference, pos[k : k + 1], vel[k : k + 1], acc[k : k + 1],
                           None if root is None else tuple(r[k : k + 1] for r in root))
           for k in range(n)]  # fmt: skip
    return tuple(np.concatenate([o[i] for o in out]) for i in range(3))
