"""The result of closed-loop inverse dynamics, shared by both backends.

:func:`~itd_pin.dynamics.closed_loop.closed_loop_inverse_dynamics` (the Python
reference) and :class:`~itd_pin.compiled.CompiledClosedLoop` (the compiled core)
both return it; it lives below both so that neither imports the other's module
for it (the compiled path must not import the reference that dispatches to it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClosedLoopForces:
    """Solution of :func:`~itd_pin.dynamics.closed_loop.closed_loop_inverse_dynamics`.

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


__all__ = ["ClosedLoopForces"]
