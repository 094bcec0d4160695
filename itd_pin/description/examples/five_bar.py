"""A planar 2-DOF five-bar on a fixed base: :class:`FiveBarParams`, its URDF
(:func:`five_bar_urdf`) and its :class:`ExampleSpec`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.description.examples._urdf import (
    _disc,
    _frame,
    _joint,
    _loop,
    _positive,
    _robot,
    _rod,
    _text,
)
from itd_pin.description.examples.spec import ExampleSpec
from itd_pin.description.urdf_writer import _fixed_child
from itd_pin.exceptions import InvalidParameterError


@dataclass(frozen=True)
class FiveBarParams:
    """A planar five-bar linkage in the x-z plane (joint axes along y), fixed base (SI units).

    Attributes:
        motor_spacing: [m] distance between the two motor axes (on the x axis).
        proximal_length, distal_length: [m].
        home_height: [m] end point above the motors' midpoint at home.
        proximal_mass, distal_mass: [kg].
        link_radius: [m].
        torque_limit: [N m].
        workspace_translation: [m] half-range in x and z.
    """

    motor_spacing: float = 0.10
    proximal_length: float = 0.10
    distal_length: float = 0.14
    home_height: float = 0.15
    proximal_mass: float = 0.05
    distal_mass: float = 0.04
    link_radius: float = 0.004
    torque_limit: float = 2.0
    workspace_translation: float = 0.03

    def __post_init__(self) -> None:
        _positive(self)
        self.elbows()  # raises when home is out of reach

    def elbows(self) -> np.ndarray:
        """(2, 3) [m] elbow positions at home (elbows outward)."""
        end = np.array([0.0, 0.0, self.home_height])
        out = []
        for s in (-1.0, 1.0):
            motor = np.array([s * self.motor_spacing / 2, 0.0, 0.0])
            d = np.linalg.norm(end - motor)
            l1, l2 = self.proximal_length, self.distal_length
            if not abs(l1 - l2) < d < l1 + l2:
                raise InvalidParameterError("home_height", "the home end point is out of reach")
            along = (d**2 + l1**2 - l2**2) / (2 * d)
            e = (end - motor) / d
            normal = np.array([e[2], 0.0, -e[0]])  # e rotated in the x-z plane
            side = normal if np.dot(normal, [s, 0, 0]) > 0 else -normal
            out.append(motor + along * e + np.sqrt(l1**2 - along**2) * side)
        return np.array(out)


def five_bar_urdf(p: FiveBarParams | None = None) -> str:
    """URDF of the five-bar; actuated joints ``motor_0``, ``motor_1``, tool ``end_effector``."""
    p = FiveBarParams() if p is None else p
    robot = _robot("five-bar")
    _disc(robot, "base", 0.5, 0.02, 0.01, "base")
    end = np.array([0.0, 0.0, p.home_height])
    y = np.array([0.0, 1.0, 0.0])
    for i, s in enumerate((-1.0, 1.0)):
        motor = np.array([s * p.motor_spacing / 2, 0.0, 0.0])
        elbow = p.elbows()[i]
        r1 = _frame(y, elbow - motor)
        r2 = r1.T @ _frame(y, end - elbow)
        limit = (-np.pi, np.pi, p.torque_limit, 20.0)
        _joint(
            robot, f"motor_{i}", "revolute", "base", f"proximal_{i}", motor, r1, (0, 1, 0), limit
        )
        _rod(robot, f"proximal_{i}", p.proximal_mass, p.link_radius, p.proximal_length, "actuator")
        _joint(
            robot,
            f"elbow_{i}",
            "revolute",
            f"proximal_{i}",
            f"distal_{i}",
            (0, 0, p.proximal_length),
            r2,
            (0, 1, 0),
            (-np.pi, np.pi, 0.0, 20.0),
        )
        _rod(robot, f"distal_{i}", p.distal_mass, p.link_radius, p.distal_length)
        _fixed_child(robot, f"distal_{i}", f"distal_{i}_end", (0.0, 0.0, p.distal_length))
    _fixed_child(robot, "distal_0_end", "end_effector", (0.0, 0.0, 0.0))
    _loop(robot, "closure", "distal_0_end", "distal_1_end")
    return _text(robot)


def five_bar_spec(p: FiveBarParams | None = None) -> ExampleSpec:
    """The five-bar's :class:`ExampleSpec`: fixed root, ``motor_0`` and ``motor_1``
    actuated, tool ``end_effector`` controlled in x and z (the linkage's plane)."""
    p = FiveBarParams() if p is None else p
    home = np.eye(4)
    home[2, 3] = p.home_height
    return ExampleSpec(
        five_bar_urdf(p),
        ("motor_0", "motor_1"),
        "fixed",
        "end_effector",
        home,
        np.r_[p.workspace_translation, 0.0, p.workspace_translation, 0, 0, 0],
        task_axes=("x", "z"),
    )
