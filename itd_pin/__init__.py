"""itd-pin: dynamics and control of hand-held parallel robots, backed by Pinocchio.

The first robot is the ITD II hexapod of Wagner et al., "Disturbance Feed
Forward Control of a Handheld Parallel Robot" (ICINCO 2007).

The public names below are imported on first use (PEP 562), so that ``import itd_pin.cli``
(the command line: ``--help``, ``--version``, argument errors) does not wait for Pinocchio.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "motion": "itd_pin.motion",
    "RobotParams": "itd_pin.robots.itd2.params",
    "generate_urdf": "itd_pin.robots.itd2.urdf",
    "ClosedLoopForces": "itd_pin.dynamics.closed_loop",
    "closed_loop_inverse_dynamics": "itd_pin.dynamics.closed_loop",
    "FORCE_MODELS": "itd_pin.robots.itd2.inverse",
    "ActuatorForces": "itd_pin.robots.itd2.inverse",
    "ActuationError": "itd_pin.exceptions",
    "AssemblyError": "itd_pin.exceptions",
    "ConvergenceError": "itd_pin.exceptions",
    "InvalidInputError": "itd_pin.exceptions",
    "InvalidParameterError": "itd_pin.exceptions",
    "ItdError": "itd_pin.exceptions",
    "OutputPathError": "itd_pin.exceptions",
    "OutputWriteError": "itd_pin.exceptions",
    "SingularityError": "itd_pin.exceptions",
    "StrokeLimitError": "itd_pin.exceptions",
    "UnreachablePoseError": "itd_pin.exceptions",
    "UrdfLoopError": "itd_pin.exceptions",
    "SliderKinematics": "itd_pin.robots.itd2.kinematics",
    "SliderPoses": "itd_pin.robots.itd2.kinematics",
    "slider_kinematics": "itd_pin.robots.itd2.kinematics",
    "ClosedChain": "itd_pin.model.chain",
    "Workspace": "itd_pin.model.chain",
    "ClosedLoopModel": "itd_pin.model.loader",
    "LoopClosure": "itd_pin.model.loader",
    "load_closed_loop_model": "itd_pin.model.loader",
    "Robot": "itd_pin.robots.itd2.robot",
    "RobotIndices": "itd_pin.robots.itd2.robot",
    "WorkspaceReport": "itd_pin.robots.itd2.robot",
    "BodyState": "itd_pin.state",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'itd_pin' has no attribute {name!r}")
    mod = importlib.import_module(module)
    value = mod if module == f"itd_pin.{name}" else getattr(mod, name)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:
    from itd_pin import motion
    from itd_pin.dynamics.closed_loop import ClosedLoopForces, closed_loop_inverse_dynamics
    from itd_pin.exceptions import (
        ActuationError,
        AssemblyError,
        ConvergenceError,
        InvalidInputError,
        InvalidParameterError,
        ItdError,
        OutputPathError,
        OutputWriteError,
        SingularityError,
        StrokeLimitError,
        UnreachablePoseError,
        UrdfLoopError,
    )
    from itd_pin.model.chain import ClosedChain, Workspace
    from itd_pin.model.loader import ClosedLoopModel, LoopClosure, load_closed_loop_model
    from itd_pin.robots.itd2.inverse import FORCE_MODELS, ActuatorForces
    from itd_pin.robots.itd2.kinematics import SliderKinematics, SliderPoses, slider_kinematics
    from itd_pin.robots.itd2.params import RobotParams
    from itd_pin.robots.itd2.robot import Robot, RobotIndices, WorkspaceReport
    from itd_pin.robots.itd2.urdf import generate_urdf
    from itd_pin.state import BodyState

__all__ = [
    "FORCE_MODELS",
    "ActuationError",
    "ActuatorForces",
    "AssemblyError",
    "BodyState",
    "ClosedChain",
    "ClosedLoopForces",
    "ClosedLoopModel",
    "ConvergenceError",
    "InvalidInputError",
    "InvalidParameterError",
    "ItdError",
    "LoopClosure",
    "OutputPathError",
    "OutputWriteError",
    "Robot",
    "RobotIndices",
    "RobotParams",
    "SingularityError",
    "SliderKinematics",
    "SliderPoses",
    "StrokeLimitError",
    "UnreachablePoseError",
    "UrdfLoopError",
    "Workspace",
    "WorkspaceReport",
    "__version__",
    "closed_loop_inverse_dynamics",
    "generate_urdf",
    "load_closed_loop_model",
    "motion",
    "slider_kinematics",
]
