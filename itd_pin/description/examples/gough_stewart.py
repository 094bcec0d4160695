"""A 6-UPS Gough–Stewart platform on a hand-held base: :class:`GoughStewartParams`,
its URDF (:func:`gough_stewart_urdf`) and its :class:`ExampleSpec`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lxml import etree

from itd_pin.description.examples._urdf import (
    _cross,
    _disc,
    _joint,
    _loop,
    _positive,
    _ring,
    _robot,
    _rod,
    _text,
    _universal,
)
from itd_pin.description.examples.spec import ExampleSpec
from itd_pin.description.urdf_writer import _fixed_child, _inertial, _shape, cylinder_inertia
from itd_pin.exceptions import InvalidParameterError


@dataclass(frozen=True)
class GoughStewartParams:
    """A 6-UPS Gough–Stewart platform, hand-held base (SI units).

    Attributes:
        base_radius, platform_radius: [m] radii of the joint circles.
        base_spread, platform_spread: [rad] angle between the two joints of a pair.
        height: [m] platform above the base joints at home.
        base_mass, platform_mass: [kg].
        cylinder_mass, rod_mass: [kg] lower (base side) and upper part of each leg.
        leg_radius: [m] of the leg's rod (inertia).
        stroke: [m] ± prismatic stroke about the home length.
        force_limit: [N] per actuator.
        workspace_translation: [m], workspace_rotation: [rad] half-ranges of the tool box.
    """

    base_radius: float = 0.035
    platform_radius: float = 0.020
    base_spread: float = np.radians(20.0)
    platform_spread: float = np.radians(20.0)
    height: float = 0.060
    base_mass: float = 0.30
    platform_mass: float = 0.040
    cylinder_mass: float = 0.012
    rod_mass: float = 0.006
    leg_radius: float = 0.003
    stroke: float = 0.010
    force_limit: float = 20.0
    workspace_translation: float = 0.003
    workspace_rotation: float = np.radians(4.0)

    def __post_init__(self) -> None:
        _positive(self)
        if self.base_spread >= 2 * np.pi / 3 or self.platform_spread >= 2 * np.pi / 3:
            raise InvalidParameterError("base_spread", "pair spreads must be below 120°")

    def base_joints(self) -> np.ndarray:
        """(6, 3) [m] universal-joint centres in the base frame."""
        half = np.degrees(self.base_spread) / 2
        return _ring(self.base_radius, [c + s * half for c in (0, 120, 240) for s in (-1, 1)])

    def platform_joints(self) -> np.ndarray:
        """(6, 3) [m] spherical-joint centres in the platform frame (leg i ends at joint i)."""
        h = np.degrees(self.platform_spread) / 2
        # platform pairs centred between the base pairs; neighbouring legs of two base
        # pairs meet one platform pair: the classic 6-6 zig-zag
        ang = [300 + h, 60 - h, 60 + h, 180 - h, 180 + h, 300 - h]
        return _ring(self.platform_radius, ang)

    def home_lengths(self) -> np.ndarray:
        """(6,) [m] leg lengths at home."""
        top = self.platform_joints() + np.array([0.0, 0.0, self.height])
        return np.linalg.norm(top - self.base_joints(), axis=1)


def gough_stewart_urdf(p: GoughStewartParams | None = None) -> str:
    """URDF of the Gough–Stewart platform; actuated joints ``leg_i_actuator``, tool ``platform``."""
    p = GoughStewartParams() if p is None else p
    robot = _robot("gough-stewart")
    _disc(robot, "base", p.base_mass, p.base_radius + 0.005, 0.006, "base")
    _joint(robot, "platform_free", "floating", "base", "platform", (0, 0, p.height))
    _disc(robot, "platform", p.platform_mass, p.platform_radius + 0.004, 0.004, "platform")
    base, top = p.base_joints(), p.platform_joints() + np.array([0.0, 0.0, p.height])
    lengths = p.home_lengths()
    for i in range(6):
        _fixed_child(robot, "platform", f"platform_joint_{i}", p.platform_joints()[i])
        d = top[i] - base[i]
        dn = d / np.linalg.norm(d)
        a1 = _cross([0.0, 0.0, 1.0], dn)
        a1 /= np.linalg.norm(a1)
        rot = np.column_stack([a1, _cross(dn, a1), dn])  # universal axes, home leg direction
        lower = 0.5 * lengths[i]
        _universal(robot, f"leg_{i}", "base", f"leg_{i}_cylinder", base[i], rot)
        _rod(robot, f"leg_{i}_cylinder", p.cylinder_mass, 2 * p.leg_radius, lower, "actuator")
        # the prismatic joint's frame sits at the platform joint: q = extension from home
        _joint(
            robot,
            f"leg_{i}_actuator",
            "prismatic",
            f"leg_{i}_cylinder",
            f"leg_{i}_rod",
            (0, 0, lengths[i]),
            axis=(0, 0, 1),
            limit=(-p.stroke, p.stroke, p.force_limit, 0.5),
        )
        rod = etree.SubElement(robot, "link", name=f"leg_{i}_rod")
        rod_len = 0.5 * lengths[i]
        _inertial(
            rod,
            p.rod_mass,
            (0.0, 0.0, -0.5 * rod_len),
            cylinder_inertia(p.rod_mass, p.leg_radius, rod_len),
        )
        _shape(
            rod,
            "cylinder",
            {"radius": repr(float(p.leg_radius)), "length": repr(float(rod_len))},
            "link",
            xyz=(0, 0, -0.5 * rod_len),
        )
        _loop(robot, f"closure_{i}", f"leg_{i}_rod", f"platform_joint_{i}")
    return _text(robot)


def gough_stewart_spec(p: GoughStewartParams | None = None) -> ExampleSpec:
    """The Gough–Stewart platform's :class:`ExampleSpec`: hand-held root, the six legs'
    ``leg_i_actuator`` actuated, tool ``platform`` at ``height`` above the base."""
    p = GoughStewartParams() if p is None else p
    home = np.eye(4)
    home[2, 3] = p.height
    return ExampleSpec(
        gough_stewart_urdf(p),
        tuple(f"leg_{i}_actuator" for i in range(6)),
        "free",
        "platform",
        home,
        np.r_[[p.workspace_translation] * 3, [p.workspace_rotation] * 3],
    )
