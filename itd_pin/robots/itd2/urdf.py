"""Generate the robot's URDF (with ``<loop>`` closure elements) from :class:`RobotParams`.

The XML is built with lxml, never by string concatenation. Tree::

    base ──floating── tool ──fixed── tool_joint_i, drill_tip
      └──prismatic actuator_i (base z)── slider_i ──revolute (x)── strut_i_cross
                                   ──revolute (y)── strut_i ──fixed── strut_i_end

The two revolute joints form a universal joint at the slider end (it removes
the strut's idle spin that two spherical ends would leave). The spherical joint
at the tool end closes the loop; URDF has no closed chains, so each closure is
written as an extra top-level element that standard parsers ignore::

    <loop name="closure_i" type="spherical">
      <link1 link="strut_i_end" xyz="0 0 0"/>
      <link2 link="tool_joint_i" xyz="0 0 0"/>
    </loop>

``type="spherical"`` constrains the two anchor points to coincide (3 equations);
``type="fixed"`` (with optional ``rpy``) constrains the two anchor frames to
coincide (6 equations). :mod:`itd_pin.model.loader` reads them.

Strut inertia models (``strut_model``):

* ``"lumped"`` — the paper's assumption: the strut's mass as two point masses
  of m/2 at its joint centres. As a rigid body this is a dumbbell: centre of
  mass at mid-length, transverse inertia ``m l² / 4`` and zero axial inertia
  about it. Its kinetic energy equals that of m/2 moving with the slider joint
  plus m/2 moving with the tool joint, which is exactly the paper's lumping.
* ``"distributed"`` — a uniform solid rod of radius ``strut_radii[i]``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from lxml import etree

from itd_pin.description.urdf_writer import (
    _fixed_child,
    _fmt,
    _inertial,
    _origin,
    _shape,
    cylinder_inertia,
)
from itd_pin.exceptions import InvalidInputError
from itd_pin.robots.itd2.params import N_AXES, RobotParams

StrutModel = Literal["lumped", "distributed"]
STRUT_MODELS: tuple[str, ...] = ("lumped", "distributed")

BASE_LINK = "base"
TOOL_LINK = "tool"
TOOL_JOINT = "tool_free"
DRILL_TIP_LINK = "drill_tip"


def slider_joint_name(i: int) -> str:
    """Name of the prismatic joint of actuator ``i`` (0-based)."""
    return f"actuator_{i}"


def slider_link_name(i: int) -> str:
    """Name of the slider link of actuator ``i``; its frame is at the slider joint centre."""
    return f"slider_{i}"


def strut_link_name(i: int) -> str:
    """Name of strut ``i``'s link; frame at the slider joint centre, z along the strut."""
    return f"strut_{i}"


def strut_end_link_name(i: int) -> str:
    """Name of the frame at strut ``i``'s tool-side joint centre."""
    return f"strut_{i}_end"


def tool_joint_link_name(i: int) -> str:
    """Name of the frame on the tool at tool joint ``i`` (``ᵀr_t,i``)."""
    return f"tool_joint_{i}"


def universal_joint_names(i: int) -> tuple[str, str]:
    """Names of the two revolute joints forming strut ``i``'s universal joint."""
    return f"strut_{i}_u1", f"strut_{i}_u2"


def strut_inertia(params: RobotParams, i: int, strut_model: str) -> np.ndarray:
    """Rotational inertia [kg m^2] of strut ``i`` about its centre of mass, strut axes (z along)."""
    m = float(params.strut_masses[i])
    length = float(params.strut_lengths[i])
    if strut_model == "lumped":
        transverse = m * length**2 / 4.0  # two point masses m/2 at ±l/2
        return np.diag([transverse, transverse, 0.0])
    if strut_model == "distributed":
        return cylinder_inertia(m, float(params.strut_radii[i]), length)
    raise InvalidInputError("strut_model", f"expected one of {STRUT_MODELS}, got {strut_model!r}")


def universal_joint_rotation(params: RobotParams, i: int) -> np.ndarray:
    """Orientation (3x3, in the slider frame = base axes) of strut ``i``'s universal joint.

    Columns: first revolute axis, second revolute axis, strut direction at home
    (from the slider joint centre to the tool joint centre). At zero joint
    angles the strut lies along its home direction, 90° away from the
    universal joint's singularity (strut parallel to the first axis).
    """
    home = params.tool_home_in_base
    tool_joint = home[:3, 3] + home[:3, :3] @ params.tool_joints[i]
    d = tool_joint - params.slider_home_in_base[i]
    d /= np.linalg.norm(d)
    a1 = np.cross([0.0, 0.0, 1.0], d)
    if np.linalg.norm(a1) < 1e-9:  # strut along the guide: any horizontal axis
        a1 = np.array([1.0, 0.0, 0.0])
    a1 /= np.linalg.norm(a1)
    a2 = np.cross(d, a1)
    return np.column_stack([a1, a2, d])


_MATERIALS = {
    "housing": (0.55, 0.57, 0.60, 0.35),
    "rail": (0.35, 0.35, 0.38, 1.0),
    "slider": (0.15, 0.35, 0.75, 1.0),
    "strut": (0.85, 0.55, 0.10, 1.0),
    "tool": (0.80, 0.80, 0.82, 1.0),
    "drill": (0.85, 0.15, 0.12, 1.0),
    "joint": (0.10, 0.10, 0.10, 1.0),
}


def build_urdf_tree(params: RobotParams, strut_model: str = "distributed") -> etree._Element:
    """Build the URDF as an lxml element tree.

    Args:
        params: The mechanism.
        strut_model: ``"lumped"`` or ``"distributed"`` (see module doc).

    Returns:
        The ``<robot>`` element.
    """
    if strut_model not in STRUT_MODELS:
        raise InvalidInputError(
            "strut_model", f"expected one of {STRUT_MODELS}, got {strut_model!r}"
        )
    robot = etree.Element("robot", name="itd2")
    robot.append(
        etree.Comment(
            " Generated by itd_pin.robots.itd2.urdf from RobotParams; do not edit by hand. "
            f"strut_model={strut_model}. <loop> elements close the kinematic loops. "
        )
    )
    for name, rgba in _MATERIALS.items():
        mat = etree.SubElement(robot, "material", name=name)
        etree.SubElement(mat, "color", rgba=_fmt(rgba))

    _base(robot, params)
    _tool(robot, params)
    # -- legs: prismatic slider, universal joint, strut ------------------------
    for i in range(N_AXES):
        _leg(robot, params, i, strut_model)
    # -- loop closures -----------------------------------------------------------
    for i in range(N_AXES):
        loop = etree.SubElement(robot, "loop", name=f"closure_{i}", type="spherical")
        etree.SubElement(loop, "link1", link=strut_end_link_name(i), xyz=_fmt((0, 0, 0)))
        etree.SubElement(loop, "link2", link=tool_joint_link_name(i), xyz=_fmt((0, 0, 0)))
    return robot


def _base(robot: etree._Element, params: RobotParams) -> None:
    """The base link: housing shell and guide rails (visual only), spanning the stroke."""
    z_lo = float(np.min(params.slider_home_z + params.stroke_min)) - 0.03
    z_hi = float(np.max(params.slider_home_z + params.stroke_max))
    rail_len = z_hi - z_lo
    base = etree.SubElement(robot, "link", name=BASE_LINK)
    _inertial(base, params.base_mass, params.base_com, params.base_inertia)
    _shape(
        base,
        "cylinder",
        {"radius": repr(params.housing_radius), "length": repr(rail_len)},
        "housing",
        xyz=(0.0, 0.0, 0.5 * (z_lo + z_hi)),
        collision=False,
    )
    for i in range(N_AXES):
        x, y = params.slider_guides_xy[i]
        _shape(
            base,
            "cylinder",
            {"radius": "0.0015", "length": repr(rail_len)},
            "rail",
            xyz=(x, y, 0.5 * (z_lo + z_hi)),
            collision=False,
        )


def _tool(robot: etree._Element, params: RobotParams) -> None:
    """The tool: free in the tree (closed by the loops), its drill tip and joint frames."""
    joint = etree.SubElement(robot, "joint", name=TOOL_JOINT, type="floating")
    _origin(joint)
    etree.SubElement(joint, "parent", link=BASE_LINK)
    etree.SubElement(joint, "child", link=TOOL_LINK)
    tool = etree.SubElement(robot, "link", name=TOOL_LINK)
    _inertial(tool, params.tool_mass, params.tool_com, params.tool_inertia)
    platform_r = float(np.max(np.linalg.norm(params.tool_joints[:, :2], axis=1))) + 0.004
    _shape(tool, "cylinder", {"radius": repr(platform_r), "length": "0.006"}, "tool")
    if params.drill_length > 0:
        _shape(
            tool,
            "cylinder",
            {"radius": "0.0025", "length": repr(params.drill_length)},
            "drill",
            xyz=(0.0, 0.0, 0.5 * params.drill_length),
        )
    _fixed_child(robot, TOOL_LINK, DRILL_TIP_LINK, (0.0, 0.0, params.drill_length))
    for i in range(N_AXES):
        link = _fixed_child(robot, TOOL_LINK, tool_joint_link_name(i), params.tool_joints[i])
        _shape(link, "sphere", {"radius": "0.003"}, "joint", collision=False)


def _leg(robot: etree._Element, params: RobotParams, i: int, strut_model: str) -> None:
    length = float(params.strut_lengths[i])
    # prismatic slider along base z, origin at the home slider joint centre
    joint = etree.SubElement(robot, "joint", name=slider_joint_name(i), type="prismatic")
    _origin(joint, params.slider_home_in_base[i])
    etree.SubElement(joint, "parent", link=BASE_LINK)
    etree.SubElement(joint, "child", link=slider_link_name(i))
    etree.SubElement(joint, "axis", xyz="0 0 1")
    etree.SubElement(
        joint,
        "limit",
        lower=repr(float(params.stroke_min[i])),
        upper=repr(float(params.stroke_max[i])),
        effort=repr(params.actuator_force_limit),
        velocity=repr(params.slider_velocity_limit),
    )
    slider = etree.SubElement(robot, "link", name=slider_link_name(i))
    _inertial(
        slider, params.slider_masses[i], params.slider_com_offsets[i], params.slider_inertias[i]
    )
    _shape(
        slider,
        "box",
        {"size": "0.010 0.010 0.030"},
        "slider",
        xyz=params.slider_com_offsets[i],
    )
    _shape(slider, "sphere", {"radius": "0.003"}, "joint", collision=False)

    # universal joint: two revolutes about perpendicular axes
    u1, u2 = universal_joint_names(i)
    cross = f"strut_{i}_cross"
    rot = universal_joint_rotation(params, i)
    limit = {"lower": repr(-np.pi / 2), "upper": repr(np.pi / 2), "effort": "0", "velocity": "100"}
    joint = etree.SubElement(robot, "joint", name=u1, type="revolute")
    _origin(joint, rotation=rot)
    etree.SubElement(joint, "parent", link=slider_link_name(i))
    etree.SubElement(joint, "child", link=cross)
    etree.SubElement(joint, "axis", xyz="1 0 0")
    etree.SubElement(joint, "limit", limit)
    etree.SubElement(robot, "link", name=cross)
    joint = etree.SubElement(robot, "joint", name=u2, type="revolute")
    _origin(joint)
    etree.SubElement(joint, "parent", link=cross)
    etree.SubElement(joint, "child", link=strut_link_name(i))
    etree.SubElement(joint, "axis", xyz="0 1 0")
    etree.SubElement(joint, "limit", limit)

    strut = etree.SubElement(robot, "link", name=strut_link_name(i))
    _inertial(
        strut,
        params.strut_masses[i],
        (0.0, 0.0, 0.5 * length),
        strut_inertia(params, i, strut_model),
    )
    _shape(
        strut,
        "cylinder",
        {"radius": repr(float(params.strut_radii[i])), "length": repr(length)},
        "strut",
        xyz=(0.0, 0.0, 0.5 * length),
    )
    _fixed_child(robot, strut_link_name(i), strut_end_link_name(i), (0.0, 0.0, length))


def generate_urdf(params: RobotParams, strut_model: str = "distributed") -> str:
    """The robot's URDF as a string (UTF-8 XML, pretty-printed, deterministic).

    Args:
        params: The mechanism.
        strut_model: ``"lumped"`` or ``"distributed"``.
    """
    tree = build_urdf_tree(params, strut_model)
    return etree.tostring(tree, pretty_print=True, xml_declaration=True, encoding="UTF-8").decode()
