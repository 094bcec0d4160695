"""Writing URDF with lxml: origins, inertials, shapes, fixed children, simple inertias.

Generic helpers shared by every URDF generator in :mod:`itd_pin.description` (the
ITD II's, :mod:`~itd_pin.robots.itd2.urdf`; the example robots',
:mod:`~itd_pin.description.examples`). Numbers are written with ``repr`` so that
Pinocchio reads back the very doubles that were written.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from lxml import etree


def cylinder_inertia(mass: float, radius: float, length: float) -> np.ndarray:
    """Inertia [kg m^2] of a solid cylinder about its centre, axis along z.

    Args:
        mass: Mass [kg].
        radius: Radius [m].
        length: Length along z [m].
    """
    ixx = mass * (3.0 * radius**2 + length**2) / 12.0
    return np.diag([ixx, ixx, 0.5 * mass * radius**2])


def box_inertia(mass: float, size: tuple[float, float, float]) -> np.ndarray:
    """Inertia [kg m^2] of a solid box about its centre; ``size`` are edge lengths [m]."""
    x, y, z = size
    return mass / 12.0 * np.diag([y**2 + z**2, x**2 + z**2, x**2 + y**2])


def _fmt(values) -> str:
    # tolist(): the Python floats of the values (repr prints each exactly, shortest form)
    return " ".join(map(repr, np.ravel(np.asarray(values, dtype=float)).tolist()))


_NO_ROTATION = _fmt(np.zeros(3))


def _origin(parent: etree._Element, xyz=(0.0, 0.0, 0.0), rotation: np.ndarray | None = None):
    attrs = {"xyz": _fmt(xyz)}
    attrs["rpy"] = _NO_ROTATION if rotation is None else _fmt(pin.rpy.matrixToRpy(rotation))
    return etree.SubElement(parent, "origin", attrs)


def _inertial(link: etree._Element, mass: float, com, inertia: np.ndarray) -> None:
    inertial = etree.SubElement(link, "inertial")
    _origin(inertial, com)
    etree.SubElement(inertial, "mass", value=repr(float(mass)))
    etree.SubElement(
        inertial,
        "inertia",
        ixx=repr(float(inertia[0, 0])),
        ixy=repr(float(inertia[0, 1])),
        ixz=repr(float(inertia[0, 2])),
        iyy=repr(float(inertia[1, 1])),
        iyz=repr(float(inertia[1, 2])),
        izz=repr(float(inertia[2, 2])),
    )


def _shape(
    link: etree._Element,
    kind: str,
    geometry: dict[str, str],
    material: str,
    xyz=(0.0, 0.0, 0.0),
    rotation: np.ndarray | None = None,
    collision: bool = True,
) -> None:
    tags = ("visual", "collision") if collision else ("visual",)
    for tag in tags:
        el = etree.SubElement(link, tag)
        _origin(el, xyz, rotation)
        geom = etree.SubElement(el, "geometry")
        etree.SubElement(geom, kind, geometry)
        if tag == "visual":
            etree.SubElement(el, "material", name=material)


def _fixed_child(robot: etree._Element, parent: str, child: str, xyz) -> etree._Element:
    joint = etree.SubElement(robot, "joint", name=f"{child}_fixed", type="fixed")
    _origin(joint, xyz)
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link=child)
    return etree.SubElement(robot, "link", name=child)
