"""The ITD II's entry in the robot registry (:mod:`itd_pin.registry`), registered by
``import itd_pin.robots``: the core may not import the robot layer, so the robot
registers itself."""

from __future__ import annotations

from itd_pin.registry import RobotEntry
from itd_pin.robots.itd2.robot import Robot


def _urdf(strut_model: str) -> str:
    return Robot.itd2().urdf_string(strut_model)


def _home(robot: Robot):
    return robot.params.tool_home_in_base


ITD2 = RobotEntry(
    "itd2",
    "the ITD II hexapod of the paper (hand-held; closed-form kinematics and dynamics)",
    Robot.itd2,
    hand_held=True,
    feedforward="closed_form",
    strut_models=("distributed", "lumped"),
    urdf=_urdf,
    home=_home,
)
"""``--robot itd2``: :meth:`Robot.itd2`, its closed-form feed-forward by default, its two
strut models (distributed rods, the default, or point masses at their ends)."""

__all__ = ["ITD2"]
