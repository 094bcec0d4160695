"""itd-pin: dynamics and control of hand-held parallel robots, backed by Pinocchio.

The top level is the closed loop and its parts, for any closed chain:

* the robot: :class:`ClosedChain` (a URDF with ``<loop>`` elements, an extended URDF or
  an MJCF file; or ``ClosedChain.example(name)``), its :class:`Workspace`, the
  closed-loop model (:func:`load_closed_loop_model`) and inverse dynamics
  (:func:`closed_loop_inverse_dynamics`);
* the states and motions: :class:`BodyState` (pose, twist, acceleration in world axes),
  :mod:`motion` (hand motions and tool paths);
* the loop: :func:`simulate` → :class:`SimulationResult`, with its
  :class:`Controller` (:class:`ControllerConfig`; the robot's :class:`ControlModel`),
  its :class:`Plant` (:class:`PlantConfig`, its integrator a registered :class:`Tableau`;
  :class:`MujocoPlant` for cross-checks; both a :class:`RunnablePlant`),
  its feed-forward (a :class:`FeedForward` member, by name from the registry of
  :mod:`itd_pin.control.feedforward` or an instance), its sensors (:class:`Sensors`,
  :class:`BaseSensing` and its members :class:`BaseSensor`, :class:`Imu`,
  :class:`OpticalTracker`; the actuators' encoders :class:`ActuatorSensor`, whose old name
  ``SliderSensor`` is kept, deprecated) and base-state estimator (:func:`base_sensing`,
  :class:`BaseStateFilter`, :class:`EstimatorConfig`);
* robots known by name (:class:`RobotEntry`, :func:`register_robot`: the CLI's
  ``--robot``);
* the plug-ins' entry points, each family's one registration: :func:`register_feedforward`
  (a feed-forward model, the CLI's ``--ff``), :func:`register_base_sensing`
  (``--base-sensing``), :func:`register_integrator` (a plant's Runge–Kutta
  :class:`Tableau`, ``--integrator``), :func:`register_robot` and :func:`register_format`
  (a robot file format ``ClosedChain.load`` and ``--robot PATH`` read);
* the viewer (:class:`Viewer`, meshcat) and the exceptions (one base, :class:`ItdError`).

The ITD II of Wagner et al., "Disturbance Feed Forward Control of a Handheld Parallel
Robot" (ICINCO 2007), lives in :mod:`itd_pin.robots.itd2` (its parameters, URDF
generator, closed forms); :class:`Robot` is kept here as the one shortcut.

The public names are imported on first use (PEP 562), so that ``import itd_pin.cli``
(the command line: ``--help``, ``--version``, argument errors) does not wait for
Pinocchio; ``__version__`` is read from the installed package's metadata.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

# public name -> module that defines it (or (module, its name there))
_LAZY = {
    # the chain and its dynamics
    "ClosedChain": "itd_pin.model.chain",
    "Workspace": "itd_pin.model.chain",
    "ClosedLoopModel": "itd_pin.model.loader",
    "LoopClosure": "itd_pin.model.loader",
    "load_closed_loop_model": "itd_pin.model.loader",
    "ClosedLoopForces": "itd_pin.dynamics.forces",
    "closed_loop_inverse_dynamics": "itd_pin.dynamics.closed_loop",
    # states and motions
    "BodyState": "itd_pin.state",
    "motion": "itd_pin.motion",
    # the loop and its parts
    "simulate": "itd_pin.simulation.loop",
    "SimulationResult": "itd_pin.simulation.result",
    "Controller": "itd_pin.control.controller",
    "ControllerConfig": "itd_pin.control.controller",
    "ControlModel": "itd_pin.control.controller",
    "PinocchioControlModel": "itd_pin.control.controller",
    "FeedForward": "itd_pin.control.feedforward.protocol",
    "register_feedforward": ("itd_pin.control.feedforward.registry", "register"),
    "Plant": "itd_pin.simulation.plant",
    "PlantConfig": "itd_pin.simulation.plant_config",
    "PlantResult": "itd_pin.simulation.plant_config",
    "Friction": "itd_pin.simulation.friction",
    "Tableau": "itd_pin.simulation.integrators",
    "register_integrator": "itd_pin.simulation.integrators",
    "MujocoPlant": "itd_pin.simulation.mujoco_plant",
    "RunnablePlant": "itd_pin.simulation.protocol",
    "Sensors": "itd_pin.control.sensors",
    "BaseSensing": "itd_pin.control.sensors",
    "BaseSensor": "itd_pin.control.sensors",
    "ActuatorSensor": "itd_pin.control.sensors",
    "SliderSensor": "itd_pin.control.sensors",
    "Imu": "itd_pin.control.sensors",
    "OpticalTracker": "itd_pin.control.sensors",
    "base_sensing": "itd_pin.estimation.sensing",
    "register_base_sensing": "itd_pin.estimation.sensing",
    "BaseStateFilter": "itd_pin.estimation.eskf",
    "EstimatorConfig": "itd_pin.estimation.eskf",
    "EstimatedBase": "itd_pin.estimation.eskf",
    "Viewer": "itd_pin.viz",
    # robots known by name (the CLI's --robot), the ITD II among them once itd_pin.robots loads
    "RobotEntry": "itd_pin.registry",
    "register_robot": "itd_pin.registry",
    "register_format": "itd_pin.model.formats",
    # the one robot-layer shortcut
    "Robot": "itd_pin.robots.itd2.robot",
    # exceptions and warnings
    "ActuationError": "itd_pin.exceptions",
    "ActuatorLimitWarning": "itd_pin.exceptions",
    "AssemblyError": "itd_pin.exceptions",
    "CompiledCoreError": "itd_pin.compiled",
    "ConvergenceError": "itd_pin.exceptions",
    "EstimatorDivergedError": "itd_pin.exceptions",
    "InertialError": "itd_pin.exceptions",
    "IntegrationError": "itd_pin.simulation.plant_config",
    "InvalidInputError": "itd_pin.exceptions",
    "InvalidParameterError": "itd_pin.exceptions",
    "ItdError": "itd_pin.exceptions",
    "ItdWarning": "itd_pin.exceptions",
    "OutputPathError": "itd_pin.exceptions",
    "OutputWriteError": "itd_pin.exceptions",
    "PoorExcitationError": "itd_pin.exceptions",
    "RecordingError": "itd_pin.exceptions",
    "SingularityError": "itd_pin.exceptions",
    "StrokeLimitError": "itd_pin.exceptions",
    "TrajectoryError": "itd_pin.simulation.plant_config",
    "UnreachablePoseError": "itd_pin.exceptions",
    "UrdfLoopError": "itd_pin.exceptions",
}


def _version() -> str:
    """The installed distribution's version; in a source tree that is not installed (a
    checkout on ``PYTHONPATH``), the one ``pyproject.toml`` declares."""
    from importlib import metadata

    try:
        return metadata.version("itd-pin")
    except metadata.PackageNotFoundError:
        import re
        from pathlib import Path

        pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
        found = re.search(r'^version\s*=\s*"([^"]+)"', pyproject.read_text(encoding="utf-8"), re.M)
        if found is None:  # pragma: no cover - a broken checkout
            raise
        return found.group(1)


def __getattr__(name: str):
    if name == "__version__":
        value = _version()
    else:
        where = _LAZY.get(name)
        if where is None:
            raise AttributeError(f"module 'itd_pin' has no attribute {name!r}")
        module, attribute = where if isinstance(where, tuple) else (where, name)
        mod = importlib.import_module(module)
        value = mod if module == f"itd_pin.{name}" else getattr(mod, attribute)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | {"__version__"})


if TYPE_CHECKING:
    from itd_pin import motion
    from itd_pin.compiled import CompiledCoreError
    from itd_pin.control.controller import (
        Controller,
        ControllerConfig,
        ControlModel,
        PinocchioControlModel,
    )
    from itd_pin.control.feedforward.protocol import FeedForward
    from itd_pin.control.feedforward.registry import register as register_feedforward
    from itd_pin.control.sensors import (
        ActuatorSensor,
        BaseSensing,
        BaseSensor,
        Imu,
        OpticalTracker,
        Sensors,
        SliderSensor,
    )
    from itd_pin.dynamics.closed_loop import closed_loop_inverse_dynamics
    from itd_pin.dynamics.forces import ClosedLoopForces
    from itd_pin.estimation.eskf import BaseStateFilter, EstimatedBase, EstimatorConfig
    from itd_pin.estimation.sensing import base_sensing, register_base_sensing
    from itd_pin.exceptions import (
        ActuationError,
        ActuatorLimitWarning,
        AssemblyError,
        ConvergenceError,
        EstimatorDivergedError,
        InertialError,
        InvalidInputError,
        InvalidParameterError,
        ItdError,
        ItdWarning,
        OutputPathError,
        OutputWriteError,
        PoorExcitationError,
        RecordingError,
        SingularityError,
        StrokeLimitError,
        UnreachablePoseError,
        UrdfLoopError,
    )
    from itd_pin.model.chain import ClosedChain, Workspace
    from itd_pin.model.formats import register_format
    from itd_pin.model.loader import ClosedLoopModel, LoopClosure, load_closed_loop_model
    from itd_pin.registry import RobotEntry, register_robot
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.simulation.friction import Friction
    from itd_pin.simulation.integrators import Tableau, register_integrator
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.mujoco_plant import MujocoPlant
    from itd_pin.simulation.plant import Plant
    from itd_pin.simulation.plant_config import (
        IntegrationError,
        PlantConfig,
        PlantResult,
        TrajectoryError,
    )
    from itd_pin.simulation.protocol import RunnablePlant
    from itd_pin.simulation.result import SimulationResult
    from itd_pin.state import BodyState
    from itd_pin.viz import Viewer

    __version__: str

__all__ = [
    "ActuationError",
    "ActuatorLimitWarning",
    "ActuatorSensor",
    "AssemblyError",
    "BaseSensing",
    "BaseSensor",
    "BaseStateFilter",
    "BodyState",
    "ClosedChain",
    "ClosedLoopForces",
    "ClosedLoopModel",
    "CompiledCoreError",
    "ControlModel",
    "Controller",
    "ControllerConfig",
    "ConvergenceError",
    "EstimatedBase",
    "EstimatorConfig",
    "EstimatorDivergedError",
    "FeedForward",
    "Friction",
    "Imu",
    "InertialError",
    "IntegrationError",
    "InvalidInputError",
    "InvalidParameterError",
    "ItdError",
    "ItdWarning",
    "LoopClosure",
    "MujocoPlant",
    "OpticalTracker",
    "OutputPathError",
    "OutputWriteError",
    "PinocchioControlModel",
    "Plant",
    "PlantConfig",
    "PlantResult",
    "PoorExcitationError",
    "RecordingError",
    "Robot",
    "RobotEntry",
    "RunnablePlant",
    "Sensors",
    "SimulationResult",
    "SingularityError",
    "SliderSensor",
    "StrokeLimitError",
    "Tableau",
    "TrajectoryError",
    "UnreachablePoseError",
    "UrdfLoopError",
    "Viewer",
    "Workspace",
    "__version__",
    "base_sensing",
    "closed_loop_inverse_dynamics",
    "load_closed_loop_model",
    "motion",
    "register_base_sensing",
    "register_feedforward",
    "register_format",
    "register_integrator",
    "register_robot",
    "simulate",
]
