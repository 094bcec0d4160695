"""The ITD II's hooks into the identification (:mod:`itd_pin.identification.regressor`):
its sliders actuated and its base the root, and its tree states from the closed-form
poses (:class:`~itd_pin.robots.itd2._pinocchio_fast.FastClosedLoopID`). The robot hands
them over: :meth:`Robot.identification_hooks
<itd_pin.robots.itd2.robot.Robot.identification_hooks>`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from itd_pin.identification.friction import FrictionModel
from itd_pin.identification.regressor import ClosedChainRegressor, IdentificationHooks
from itd_pin.robots.itd2._pinocchio_fast import FastClosedLoopID
from itd_pin.state import BodyState

if TYPE_CHECKING:
    from itd_pin.robots.itd2.robot import Robot


def regressor(
    robot: Robot, friction: FrictionModel | None, *, strut_model: str = "distributed"
) -> ClosedChainRegressor:
    """The regressor of the ITD II with ``strut_model`` struts: sliders actuated, base root."""
    idx = robot.indices
    return ClosedChainRegressor(
        robot.closed_loop(strut_model),
        idx.slider_v,
        np.arange(idx.base_v.start, idx.base_v.stop),
        friction,
    )


def states(
    robot: Robot, tool: BodyState, base: BodyState, *, strut_model: str = "distributed"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closure-consistent tree states along batched tool and base motions (world axes):
    the closed-form poses and Pinocchio's constraint Jacobian, one sample at a time.

    Returns:
        ``(q (N, nq), v (N, nv), a (N, nv), jac (N, n_c, nv))``.
    """
    fast = FastClosedLoopID(robot, strut_model)
    n = tool.pose.shape[0] if tool.batched else 1
    tools = [tool[k] for k in range(n)] if tool.batched else [tool]
    bases = [base[k] for k in range(n)] if base.batched else [base]
    out = [fast.state(t, b) for t, b in zip(tools, bases, strict=True)]
    return tuple(np.array([o[i] for o in out]) for i in range(4))


HOOKS = IdentificationHooks(regressor, states)
"""The ITD II's :class:`~itd_pin.identification.regressor.IdentificationHooks`."""

__all__ = ["HOOKS", "regressor", "states"]
