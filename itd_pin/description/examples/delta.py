"""A 3-DOF Delta on a fixed base: :class:`DeltaParams`, its URDF (:func:`delta_urdf`) and
its :class:`ExampleSpec`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.description.examples._urdf import (
    _cross,
    _disc,
    _frame,
    _joint,
    _loop,
    _positive,
    _robot,
    _rod,
    _text,
    _universal,
)
from itd_pin.description.examples.spec import ExampleSpec
from itd_pin.description.urdf_writer import _fixed_child
from itd_pin.exceptions import InvalidParameterError


@dataclass(frozen=True)
class DeltaParams:
    """A 3-DOF Delta robot, fixed base, z up, the platform below (SI units).

    Attributes:
        base_radius, platform_radius: [m] arm axes / platform joint pairs from the centre.
        arm_length, forearm_length: [m].
        half_width: [m] half the parallelogram's width (rod spacing / 2).
        home_angle: [rad] arm angle below the horizontal at home.
        arm_mass, rod_mass, platform_mass: [kg].
        rod_radius: [m].
        torque_limit: [N m].
        workspace_translation: [m] half-range of the tool box (x, y, z).
    """

    base_radius: float = 0.10
    platform_radius: float = 0.03
    arm_length: float = 0.10
    forearm_length: float = 0.22
    half_width: float = 0.02
    home_angle: float = np.radians(30.0)
    arm_mass: float = 0.08
    rod_mass: float = 0.012
    platform_mass: float = 0.06
    rod_radius: float = 0.003
    torque_limit: float = 5.0
    workspace_translation: float = 0.03

    def __post_init__(self) -> None:
        _positive(self)
        reach = self.base_radius + self.arm_length * np.cos(self.home_angle) - self.platform_radius
        if reach >= self.forearm_length:
            raise InvalidParameterError(
                "forearm_length", f"{self.forearm_length} m cannot reach the platform ({reach} m)"
            )

    def home_depth(self) -> float:
        """[m] the platform's depth below the base at home."""
        horizontal = (
            self.base_radius + self.arm_length * np.cos(self.home_angle) - self.platform_radius
        )
        return float(
            self.arm_length * np.sin(self.home_angle)
            + np.sqrt(self.forearm_length**2 - horizontal**2)
        )


def delta_urdf(p: DeltaParams | None = None) -> str:
    """URDF of the Delta robot; actuated joints ``arm_i_motor``, tool ``platform``."""
    p = DeltaParams() if p is None else p
    robot = _robot("delta")
    _disc(robot, "base", 1.0, p.base_radius + 0.02, 0.01, "base")
    depth = p.home_depth()
    _joint(robot, "platform_free", "floating", "base", "platform", (0, 0, -depth))
    _disc(robot, "platform", p.platform_mass, p.platform_radius + 0.01, 0.006, "platform")
    for i in range(3):
        ang = np.radians(120.0 * i)
        u = np.array([np.cos(ang), np.sin(ang), 0.0])
        t = _cross([0.0, 0.0, 1.0], u)
        arm_dir = np.cos(p.home_angle) * u - np.sin(p.home_angle) * np.array([0.0, 0.0, 1.0])
        arm_rot = _frame(t, arm_dir)  # z along the arm, y along the motor axis
        _joint(
            robot,
            f"arm_{i}_motor",
            "revolute",
            "base",
            f"arm_{i}",
            p.base_radius * u,
            arm_rot,
            (0, 1, 0),
            (-np.pi / 2, np.pi / 2, p.torque_limit, 20.0),
        )
        _rod(robot, f"arm_{i}", p.arm_mass, 0.006, p.arm_length, "actuator")
        elbow = p.base_radius * u + p.arm_length * arm_dir
        for j, s in enumerate((-1.0, 1.0)):
            top = elbow + s * p.half_width * t
            bottom = np.array([0.0, 0.0, -depth]) + p.platform_radius * u + s * p.half_width * t
            d = bottom - top
            rot = arm_rot.T @ np.column_stack(
                [t, _cross(d / np.linalg.norm(d), t), d / np.linalg.norm(d)]
            )
            prefix = f"rod_{i}_{j}"
            _universal(
                robot, prefix, f"arm_{i}", prefix, arm_rot.T @ (top - p.base_radius * u), rot
            )
            _rod(robot, prefix, p.rod_mass, p.rod_radius, p.forearm_length)
            _fixed_child(robot, prefix, f"{prefix}_end", (0.0, 0.0, p.forearm_length))
            _fixed_child(
                robot,
                "platform",
                f"platform_joint_{i}_{j}",
                p.platform_radius * u + s * p.half_width * t,
            )
            _loop(robot, f"closure_{i}_{j}", f"{prefix}_end", f"platform_joint_{i}_{j}")
    return _text(robot)


def delta_spec(p: DeltaParams | None = None) -> ExampleSpec:
    """The Delta's :class:`ExampleSpec`: fixed root, the arms' ``arm_i_motor`` actuated,
    tool ``platform`` at :meth:`DeltaParams.home_depth` below the base, translations only."""
    p = DeltaParams() if p is None else p
    home = np.eye(4)
    home[2, 3] = -p.home_depth()
    return ExampleSpec(
        delta_urdf(p),
        tuple(f"arm_{i}_motor" for i in range(3)),
        "fixed",
        "platform",
        home,
        np.r_[[p.workspace_translation] * 3, 0.0, 0.0, 0.0],
    )
