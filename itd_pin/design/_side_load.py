r"""The largest side load at the tool tip the actuators hold: the force polytope's inscribed disc.

At the tool's home pose, held still against gravity by the actuator forces ``b`` (the
closed-loop inverse dynamics at rest), a force ``F`` at the working tip (``r`` from the tool
frame's origin, world axes) changes the actuator forces linearly: by virtual work through
the closure-reduced Jacobian ``J`` (actuator rates -> the tool's task twist,
:func:`~itd_pin.design._workspace.reduced_jacobian`), ``Δτ = -Jᵀ (F, r × F)`` on the task
rows. The tip forces the actuators can hold form the polytope
``{F : |b_i + a_i · F| <= τ_max,i}`` (``a_i`` the rows of ``-Jᵀ [I; [r]x]``); restricted to the
plane perpendicular to the tool's axis (a *side* load), the largest force they hold in
**every** side direction is the radius of the largest disc centred at zero inside it — the
polytope's support function in closed form, each face at distance
``(τ_max,i - |b_i|) / |P^T a_i|`` (``P`` the plane's basis), the nearest binding.
Not an ellipsoid: the faces are the actuators' own limits (Micron holds 0.25 N, TMech 2015;
Kim, Choi and Yang, ICRA 2021, 5 N).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.design._workspace import reduced_jacobian
from itd_pin.design.space import Member


@dataclass(frozen=True, eq=False)
class SideLoad:
    """The side-load capability at home.

    Attributes:
        side_load_N: [N] the largest tip force perpendicular to the tool axis held in every
            such direction (0 when the actuators cannot even hold the tool against gravity).
        direction: (3,) unit vector, world axes: the weakest side direction (where the
            binding actuator reaches its limit first).
        actuator: index of the binding actuator.
        holding: (n_a,) [N or N m] the actuator forces at rest (gravity).
        sensitivity: (n_a, 3) [N/N or N m/N] the change of the actuator forces per newton of
            tip force (world axes).
    """

    side_load_N: float
    direction: np.ndarray
    actuator: int
    holding: np.ndarray
    sensitivity: np.ndarray


def side_load(member: Member) -> SideLoad:
    """The side-load capability of ``member`` at its tool's home pose (module docstring)."""
    chain = member.chain
    home = chain.workspace.home
    q = chain.inverse_kinematics(home)
    holding = chain.inverse_dynamics(q, np.zeros(chain.nv), np.zeros(chain.nv)).actuator
    jac = reduced_jacobian(chain, q, 1.0)  # (n_task, n_a), task rows of (v, ω)
    r = home[:3, :3] @ member.tip_in_tool
    wrench_of_force = np.vstack([np.eye(3), pin.skew(r)])[list(chain.task_axes)]  # (n_task, 3)
    sensitivity = -jac.T @ wrench_of_force  # (n_a, 3)
    axis = home[:3, :3][:, 2]
    plane = np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, :2]  # (3, 2), ⊥ the axis
    rows = sensitivity @ plane  # (n_a, 2)
    norms = np.linalg.norm(rows, axis=1)
    limit = chain.limits.force
    usable = np.isfinite(limit) & (norms > 0)
    if not usable.any():
        return SideLoad(np.inf, plane[:, 0], -1, holding, sensitivity)
    reach = np.full(limit.shape, np.inf)
    reach[usable] = (limit[usable] - np.abs(holding[usable])) / norms[usable]
    i = int(np.argmin(reach))
    # the weakest direction: along the binding row, towards the limit nearer to b_i
    sign = 1.0 if holding[i] >= 0 else -1.0
    direction = plane @ (sign * rows[i] / norms[i])
    return SideLoad(max(0.0, float(reach[i])), direction, i, holding, sensitivity)


__all__ = ["SideLoad", "side_load"]
