"""The ITD II (Wagner et al., ICINCO 2007): its parameters, URDF generator, closed forms
and :class:`Robot`.

* :class:`RobotParams` — the mechanism as validated data (SI units);
  :func:`generate_urdf` its URDF with the strut closures as ``<loop>`` elements;
* :class:`Robot` — the facade: the paper's closed-form kinematics (eqs. 1–17,
  :func:`slider_kinematics`, :class:`SliderKinematics`, :class:`SliderPoses`) and inverse
  dynamics (eqs. 18–19, :class:`ActuatorForces`), Pinocchio's model of the same
  mechanism, its workspace check (:class:`WorkspaceReport`) and its place in the generic
  loop (``Robot.chain()``, ``Robot.control_model()``);
* its errors in its own words (:class:`StrutUnreachableError`,
  :class:`StrutSingularityError`, :class:`SliderStrokeError`), each a core error's subclass.

The names are imported on first use (PEP 562), as at the top level.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

# public name -> module that defines it
_LAZY = {
    "ActuatorForces": "itd_pin.robots.itd2.inverse",
    "FORCE_MODELS": "itd_pin.robots.itd2.feedforward",
    "Robot": "itd_pin.robots.itd2.robot",
    "RobotIndices": "itd_pin.robots.itd2.indices",
    "RobotParams": "itd_pin.robots.itd2.params",
    "STRUT_MODELS": "itd_pin.robots.itd2.urdf",
    "SliderStrokeError": "itd_pin.robots.itd2.errors",
    "StrutSingularityError": "itd_pin.robots.itd2.errors",
    "StrutUnreachableError": "itd_pin.robots.itd2.errors",
    "SliderKinematics": "itd_pin.robots.itd2.kinematics",
    "SliderPoses": "itd_pin.robots.itd2.kinematics",
    "WorkspaceReport": "itd_pin.robots.itd2.workspace",
    "generate_urdf": "itd_pin.robots.itd2.urdf",
    "slider_kinematics": "itd_pin.robots.itd2.kinematics",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'itd_pin.robots.itd2' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:
    from itd_pin.robots.itd2.errors import (
        SliderStrokeError,
        StrutSingularityError,
        StrutUnreachableError,
    )
    from itd_pin.robots.itd2.feedforward import FORCE_MODELS
    from itd_pin.robots.itd2.indices import RobotIndices
    from itd_pin.robots.itd2.inverse import ActuatorForces
    from itd_pin.robots.itd2.kinematics import SliderKinematics, SliderPoses, slider_kinematics
    from itd_pin.robots.itd2.params import RobotParams
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.robots.itd2.urdf import STRUT_MODELS, generate_urdf
    from itd_pin.robots.itd2.workspace import WorkspaceReport

__all__ = [
    "FORCE_MODELS",
    "STRUT_MODELS",
    "ActuatorForces",
    "Robot",
    "RobotIndices",
    "RobotParams",
    "SliderKinematics",
    "SliderPoses",
    "SliderStrokeError",
    "StrutSingularityError",
    "StrutUnreachableError",
    "WorkspaceReport",
    "generate_urdf",
    "slider_kinematics",
]
