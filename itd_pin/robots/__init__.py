"""The robot-specific layer, above the generic closed-chain core.

``itd2``: the ITD II hexapod of the paper (parameters, URDF generator, closed-form
kinematics and dynamics, the :class:`~itd_pin.robots.itd2.robot.Robot` facade). (The
example robots of ``ClosedChain.example`` need nothing robot-specific: their frozen
parameter sets and generators live in the core, ``itd_pin/description/examples/``.)
Nothing in the core (``itd_pin.model``, ``dynamics``, ``simulation``, ``control``,
``estimation``, …) imports from here (``tests/test_layering.py``).

Importing this package registers its robots in :mod:`itd_pin.registry` (:data:`ITD2`,
``"itd2"``), cheaply: the entry builds the robot when asked (``import itd_pin.robots``
loads neither Pinocchio nor the ITD II's modules). The registry is the core's; the core
does not know the robots above it.
"""

from __future__ import annotations

from itd_pin.registry import RobotEntry, register_robot, robot_names


def _itd2():
    from itd_pin.robots.itd2.robot import Robot

    return Robot.itd2()


def _itd2_urdf(strut_model: str) -> str:
    return _itd2().urdf_string(strut_model)


def _itd2_home(robot):
    return robot.params.tool_home_in_base


ITD2 = RobotEntry(
    "itd2",
    "the ITD II hexapod of the paper (hand-held; closed-form kinematics and dynamics)",
    _itd2,
    hand_held=True,
    variants=("distributed", "lumped"),
    variant_kind="strut model",
    variant_option="strut_model",
    urdf=_itd2_urdf,
    home=_itd2_home,
)
"""``--robot itd2``: :meth:`Robot.itd2 <itd_pin.robots.itd2.robot.Robot.itd2>`, its
closed-form feed-forward by default, its two strut models (distributed rods, the
default, or point masses at their ends)."""

if ITD2.name not in robot_names():  # a reload registers once
    register_robot(ITD2)
