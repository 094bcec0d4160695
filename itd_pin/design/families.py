"""Parametrised robot families: a design is a point in a bounded box, its robot a ``ClosedChain``.

The families of robots (their box and robots: :class:`~itd_pin.design.space.Family`). Three
families, registered in :data:`FAMILIES` (looked up by :func:`family`):

* ``itd-hexapod`` — the ITD II-type slider hexapod (Wagner et al., ICINCO 2007; the
  Hexaglide/Linapod layout of :meth:`~itd_pin.robots.itd2.RobotParams.itd2`): six sliders on
  guide lines parallel to the housing axis, constant-length struts to a tool platform.
  Parameters: the joint circle radii and pair spreads on housing and platform, the strut
  length, the tool's height in the housing (where the slider guides are used), the tool
  offset (drill length) and the strut radius.
* ``gough-stewart`` — the 6-UPS platform of
  :mod:`itd_pin.description.examples.gough_stewart`, hand-held base (the Micron
  instrument's architecture, Yang, MacLachlan and Riviere, IEEE/ASME TMech 2015).
* ``delta`` — the 3-DOF Delta of :mod:`itd_pin.description.examples.delta`, here with a
  hand-held base (the shipped example is fixed to the world; as a design for a hand-held
  instrument the base is the handle).

**Size costs mass.** Every link whose size is a parameter keeps its material density and
cross-section shape: a rod's mass scales as ``(r / r0)^2 (l / l0)``, a disc's as
``(r / r0)^2``, about the shipped robot's values ``(r0, l0, m0)``. The densities are
therefore the shipped robots' (the ITD II's struts: 8 g for a 2 mm x 60 mm rod with its
joint halves, an effective 10.6 g/cm^3; its tool body 200 g for a 22 mm x 60 mm cylinder,
2.2 g/cm^3), and :meth:`Family.default` reproduces each shipped robot exactly (the scale
factors are exactly 1 there). The ITD II's motor sliders (a bought part) and the housing (its
motion is the hand's) keep their masses.

**Valid by construction.** The boxes are chosen so that most members assemble; one that does
not (a strut too short, struts that do not control every tool direction) raises the robot's
own :class:`~itd_pin.exceptions.InvalidParameterError` from :meth:`Family.robot`, which
:func:`~itd_pin.design.criteria.evaluate` reports as the violated constraint ``"buildable"``.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from itd_pin._registry import Registry
from itd_pin.description.examples.delta import DeltaParams, delta_spec
from itd_pin.description.examples.gough_stewart import GoughStewartParams, gough_stewart_spec
from itd_pin.description.urdf_writer import cylinder_inertia
from itd_pin.design.space import Family, Member, Parameter
from itd_pin.model.chain import ClosedChain
from itd_pin.model.workspace import Workspace
from itd_pin.robots.itd2.params import RobotParams
from itd_pin.robots.itd2.robot import Robot


def _rod_mass(m0: float, r: float, r0: float, length: float, l0: float) -> float:
    """[kg] a rod of the shipped rod's density: ``m0 (r / r0)^2 (l / l0)``."""
    return m0 * (r / r0) ** 2 * (length / l0)


# ---------------------------------------------------------------- itd-hexapod
_ITD_CENTRES = np.deg2rad([90.0, 90.0, 210.0, 210.0, 330.0, 330.0])
_ITD_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0])
_ITD_TOOL_BODY_LENGTH = 0.060
"""[m] the tool body's length (its inertia model, a solid cylinder)."""


@functools.lru_cache(maxsize=1)
def _itd_reference() -> RobotParams:
    """The shipped :meth:`RobotParams.itd2` (made once: its arrays are read-only)."""
    return RobotParams.itd2()


def itd_params(values: dict[str, float]) -> RobotParams:
    """The :class:`~itd_pin.robots.itd2.RobotParams` of an ``itd-hexapod`` design.

    The layout of :meth:`RobotParams.itd2` (pairs at 90°, 210°, 330°) with the design's
    radii, spreads, strut length, tool height and drill length; struts and tool body
    scaled at the shipped density (module docstring); every other field the shipped one.

    Raises:
        InvalidParameterError: the struts cannot assemble at home or do not control every
            tool direction (:class:`RobotParams`' own checks).
    """
    ref = _itd_reference()
    r_s, r_t = values["housing_joint_radius"], values["platform_joint_radius"]
    length, r_strut = values["strut_length"], values["strut_radius"]
    strut_mass = _rod_mass(
        float(ref.strut_masses[0]), r_strut, float(ref.strut_radii[0]), length, 0.060
    )
    r_body = 0.022 * (r_t / 0.025)  # the tool body's radius: 22/25 of r_t, 22 mm shipped
    tool_mass = ref.tool_mass * (r_t / 0.025) ** 2
    return RobotParams.from_layout(
        slider_radius=r_s,
        slider_angles=_ITD_CENTRES + _ITD_SIGNS * values["housing_pair_spread"],
        tool_joint_radius=r_t,
        tool_joint_angles=_ITD_CENTRES + _ITD_SIGNS * values["platform_pair_spread"],
        strut_length=length,
        tool_home_z=values["tool_home_z"],
        assembly_mode=-1.0,
        base_mass=ref.base_mass,
        base_com=ref.base_com,
        base_inertia=ref.base_inertia,
        tool_mass=tool_mass,
        tool_com=ref.tool_com,
        tool_inertia=cylinder_inertia(tool_mass, r_body, _ITD_TOOL_BODY_LENGTH),
        slider_masses=ref.slider_masses,
        slider_com_offsets=ref.slider_com_offsets,
        slider_inertias=ref.slider_inertias,
        strut_masses=np.full(6, strut_mass),
        strut_radii=np.full(6, r_strut),
        stroke_min=ref.stroke_min,
        stroke_max=ref.stroke_max,
        drill_length=values["drill_length"],
        housing_radius=ref.housing_radius * (r_s / 0.035),  # a visual: 45/35 of r_s
    )


def _itd_member(values: dict[str, float]) -> Member:
    params = itd_params(values)
    robot = Robot(params)
    chain = robot.chain("distributed")
    return Member(
        chain,
        chain.clm.xml,  # the URDF the chain was built from (generate_urdf's, made once)
        np.array([0.0, 0.0, params.drill_length]),
        float(values["platform_joint_radius"]),
        tuple(f"strut_{i}" for i in range(6)),
        float(params.housing_radius),
        robot,
    )


ITD_HEXAPOD = Family(
    "itd-hexapod",
    [
        Parameter("housing_joint_radius", 0.025, 0.050, "m",
                  "radius of the circle of slider guide lines in the housing"),
        Parameter("housing_pair_spread", np.deg2rad(4.0), np.deg2rad(25.0), "rad",
                  "half-angle between the two slider guides of a pair (pairs at 90°, 210°, 330°)"),
        Parameter("platform_joint_radius", 0.015, 0.035, "m",
                  "radius of the circle of tool (platform) joints"),
        Parameter("platform_pair_spread", np.deg2rad(30.0), np.deg2rad(58.0), "rad",
                  "half-angle between the two platform joints of a pair"),
        Parameter("strut_length", 0.040, 0.090, "m", "length of every strut, joint to joint"),
        Parameter("tool_home_z", 0.070, 0.130, "m",
                  "height of the tool frame above the housing's centre of gravity at home "
                  "(with the strut length it places the sliders on their guides)"),
        Parameter("drill_length", 0.040, 0.120, "m",
                  "tool offset: tool frame to drill tip along the tool's +z"),
        Parameter("strut_radius", 0.001, 0.004, "m",
                  "radius of the struts' cross-section (their mass and inertia)"),
    ],
    [0.035, np.deg2rad(10.0), 0.025, np.deg2rad(50.0), 0.060, 0.100, 0.08, 0.002],
    _itd_member,
    "the ITD II-type slider hexapod (RobotParams.itd2() at the default)",
)  # fmt: skip


# -------------------------------------------------------------- gough-stewart
def gough_stewart_params(values: dict[str, float]) -> GoughStewartParams:
    """The :class:`GoughStewartParams` of a ``gough-stewart`` design: the legs' masses at
    the shipped density (rods scale with their radius squared and the mean home leg
    length), the platform's as a disc of the shipped thickness.

    Raises:
        InvalidParameterError: an invalid parameter set (the example's own checks).
    """
    ref = GoughStewartParams()
    geometry = {
        k: values[k]
        for k in ("base_radius", "platform_radius", "base_spread", "platform_spread", "height")
    }
    p = dataclasses.replace(ref, **geometry, leg_radius=values["leg_radius"])
    l_ratio = float(np.mean(p.home_lengths()) / np.mean(ref.home_lengths()))
    r_ratio2 = (p.leg_radius / ref.leg_radius) ** 2
    disc = ((p.platform_radius + 0.004) / (ref.platform_radius + 0.004)) ** 2
    return dataclasses.replace(
        p,
        cylinder_mass=ref.cylinder_mass * r_ratio2 * l_ratio,
        rod_mass=ref.rod_mass * r_ratio2 * l_ratio,
        platform_mass=ref.platform_mass * disc,
    )


def _example_chain(spec, source: str) -> ClosedChain:
    kwargs = {} if spec.task_axes is None else {"task_axes": spec.task_axes}
    return ClosedChain.from_urdf(
        spec.urdf,
        list(spec.actuated),
        "free",
        spec.tool,
        workspace=Workspace(spec.home, spec.half_range),
        source=source,
        **kwargs,
    )


def _gough_stewart_member(values: dict[str, float]) -> Member:
    spec = gough_stewart_spec(gough_stewart_params(values))
    chain = _example_chain(spec, "design 'gough-stewart'")
    legs = tuple(f"leg_{i}_{part}" for i in range(6) for part in ("cylinder", "rod"))
    return Member(chain, spec.urdf, np.zeros(3), float(values["platform_radius"]), legs)


GOUGH_STEWART = Family(
    "gough-stewart",
    [
        Parameter("base_radius", 0.025, 0.050, "m", "radius of the base (handle) joint circle"),
        Parameter("platform_radius", 0.012, 0.032, "m", "radius of the platform joint circle"),
        Parameter("base_spread", np.deg2rad(8.0), np.deg2rad(60.0), "rad",
                  "angle between the two base joints of a pair"),
        Parameter("platform_spread", np.deg2rad(8.0), np.deg2rad(60.0), "rad",
                  "angle between the two platform joints of a pair"),
        Parameter("height", 0.040, 0.090, "m", "platform above the base joints at home"),
        Parameter("leg_radius", 0.0015, 0.005, "m", "radius of the legs' rods (mass, inertia)"),
    ],
    [0.035, 0.020, np.radians(20.0), np.radians(20.0), 0.060, 0.003],
    _gough_stewart_member,
    "the 6-UPS Gough-Stewart example, hand-held base (GoughStewartParams() at the default)",
)  # fmt: skip


# ---------------------------------------------------------------------- delta
def delta_params(values: dict[str, float]) -> DeltaParams:
    """The :class:`DeltaParams` of a ``delta`` design: arms and forearm rods at the shipped
    density (mass with length, and with the rods' radius squared), the platform as a disc.

    Raises:
        InvalidParameterError: the forearms cannot reach the platform (the example's check).
    """
    ref = DeltaParams()
    p = dataclasses.replace(ref, **values)
    return dataclasses.replace(
        p,
        arm_mass=ref.arm_mass * p.arm_length / ref.arm_length,
        rod_mass=_rod_mass(
            ref.rod_mass, p.rod_radius, ref.rod_radius, p.forearm_length, ref.forearm_length
        ),
        platform_mass=ref.platform_mass
        * ((p.platform_radius + 0.01) / (ref.platform_radius + 0.01)) ** 2,
    )


def _delta_member(values: dict[str, float]) -> Member:
    spec = delta_spec(delta_params(values))
    chain = _example_chain(spec, "design 'delta'")
    rods = tuple(f"arm_{i}" for i in range(3)) + tuple(
        f"rod_{i}_{j}" for i in range(3) for j in range(2)
    )
    return Member(chain, spec.urdf, np.zeros(3), float(values["platform_radius"]), rods)


DELTA = Family(
    "delta",
    [
        Parameter("base_radius", 0.050, 0.140, "m", "radius of the arms' motor axes"),
        Parameter("platform_radius", 0.015, 0.050, "m", "radius of the platform's joint pairs"),
        Parameter("arm_length", 0.060, 0.140, "m", "length of each driven arm"),
        Parameter("forearm_length", 0.140, 0.300, "m", "length of each parallelogram rod"),
        Parameter("half_width", 0.010, 0.035, "m", "half the parallelogram's width"),
        Parameter("home_angle", np.deg2rad(10.0), np.deg2rad(50.0), "rad",
                  "arm angle below the horizontal at home"),
        Parameter("rod_radius", 0.0015, 0.005, "m", "radius of the parallelogram rods"),
    ],
    [0.10, 0.03, 0.10, 0.22, 0.02, np.radians(30.0), 0.003],
    _delta_member,
    "the 3-DOF Delta example with a hand-held base (DeltaParams() at the default)",
)  # fmt: skip


FAMILIES: Registry[Family] = Registry("design family", "family")
"""The design families by name (:func:`family`)."""
for _f in (ITD_HEXAPOD, GOUGH_STEWART, DELTA):
    FAMILIES.add(_f.name, _f)


def family(name: str) -> Family:
    """The registered design family ``name`` (``itd-hexapod``, ``gough-stewart``, ``delta``).

    Raises:
        InvalidInputError: no family ``name`` (the message lists the registered ones).
    """
    return FAMILIES.get(name, "family")


__all__ = [
    "DELTA",
    "FAMILIES",
    "GOUGH_STEWART",
    "ITD_HEXAPOD",
    "Family",
    "Member",
    "Parameter",
    "delta_params",
    "family",
    "gough_stewart_params",
    "itd_params",
]
