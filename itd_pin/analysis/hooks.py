"""What the linearisation asks of a robot: one small protocol, generic for a closed chain.

The linearisation (:mod:`itd_pin.analysis.linearise`) runs on the plant's
:class:`~itd_pin.model.chain.ClosedChain` (its actuated joints, its root, its closures)
and on the controller; beyond them it needs three things of the robot, the
:class:`LinearisationHooks`:

* an assembly of the chain near which the plant's static equilibrium is sought;
* the actuator forces that hold the plant at rest in a configuration;
* the frames whose deviation is the output, by name: ``"tool"`` first, then whatever
  points the robot names (the ITD II adds its drill tip).

A :class:`~itd_pin.model.chain.ClosedChain` has its own (:data:`CHAIN_HOOKS`: its tool
inverse kinematics, its closed-loop inverse dynamics at rest, its tool frame); a robot
with closed forms hands its own over through ``linearisation_hooks()`` (the ITD II's
``Robot``: :mod:`itd_pin.robots.itd2.linearisation`), as it does for the identification.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.simulation.plant import Plant
from itd_pin.state import BodyState

TOOL = "tool"
"""The output point every robot has, first among its hooks' ``points``: the tool frame's
origin."""

_OLD_POINTS = ("tool", "drill_tip")  # the deprecated POINTS: the ITD II's two


def __getattr__(name: str) -> object:
    if name == "POINTS":
        warnings.warn(
            "itd_pin.analysis.hooks.POINTS is deprecated: the output points are the robot's "
            "own (point_names(plant), FrequencyResponse.points)",
            DeprecationWarning,
            stacklevel=2,
        )
        return _OLD_POINTS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class LinearisationHooks:
    """What the linearisation needs of a kind of robot, each a function of the
    :class:`~itd_pin.simulation.plant.Plant` it runs on (the plant's own chain, strut
    model and parameters).

    Attributes:
        configuration: ``configuration(plant, tool_in_world, base_in_world) -> q``: (nq,)
            an assembly of the plant's chain with the tool at ``tool_in_world`` (4, 4) and
            the root at ``base_in_world`` (4, 4; the identity for a fixed root), world frame.
        holding_force: ``holding_force(plant, q) -> (n_a,)`` [N or N m]: the actuator forces
            that hold the plant at rest in ``q`` (on the closures).
        points: ``points(plant) -> {name: frame id}``: the output frames, ``"tool"``
            (:data:`TOOL`) first, then the robot's own (the ITD II's ``"drill_tip"``).
        settings: ``settings(plant) -> dict``: the robot's own entries in an analysis'
            settings (JSON-serialisable; the ITD II's ``plant_strut_model``), or ``None``
            (none).
    """

    configuration: Callable[..., np.ndarray]
    holding_force: Callable[..., np.ndarray]
    points: Callable[..., dict]
    settings: Callable[..., dict] | None = None


def _chain_configuration(plant: Plant, tool_in_world: np.ndarray, base_in_world: np.ndarray):
    """The chain's tool inverse kinematics with the loops closed (root held)."""
    base = BodyState.at_rest(base_in_world) if plant.hand_held else None
    return plant.chain.tool_state(BodyState.at_rest(tool_in_world), base)[0]


def _chain_holding_force(plant: Plant, q: np.ndarray) -> np.ndarray:
    """The chain's closed-loop inverse dynamics at rest: ``inverse_dynamics(q, 0, 0)``."""
    zero = np.zeros(plant.model.nv)
    return np.asarray(plant.chain.inverse_dynamics(q, zero, zero).actuator, dtype=float)


def _chain_points(plant: Plant) -> dict:
    """The chain's tool frame (its one output point)."""
    chain = plant.chain
    if chain.tool_frame is None:
        raise InvalidInputError(
            "robot", f"{chain.source}: the chain has no tool frame: nothing to linearise to"
        )
    return {"tool": chain.tool_frame}


CHAIN_HOOKS = LinearisationHooks(_chain_configuration, _chain_holding_force, _chain_points)
"""The hooks of any :class:`~itd_pin.model.chain.ClosedChain`."""


class LinearisableRobot(Protocol):
    """A robot the analysis takes that is not itself a
    :class:`~itd_pin.model.chain.ClosedChain` (which needs nothing more): it provides its
    chain (``closed_chain(config)``, the protocol of
    :class:`~itd_pin.simulation.plant.Plant`) and may hand over its own
    :class:`LinearisationHooks` (``linearisation_hooks()``; the ITD II's ``Robot``).
    Without hooks, its chain's are used."""

    def closed_chain(self, config: object = None) -> ClosedChain:
        """The robot's chain for a plant configuration (``None``: the controller's)."""


def check_robot(robot: object, name: str = "robot") -> object:
    """``robot`` if the analysis can take it: a :class:`~itd_pin.model.chain.ClosedChain`
    or a :class:`LinearisableRobot` (read from its type and its own attributes: no property
    is evaluated).

    Raises:
        InvalidInputError: Neither (named ``name``).
    """
    if isinstance(robot, ClosedChain):
        return robot
    own = getattr(robot, "__dict__", {})
    if not ("closed_chain" in own or callable(getattr(type(robot), "closed_chain", None))):
        raise InvalidInputError(
            name,
            f"expected a ClosedChain or a robot with closed_chain(config) (the "
            f"linearisation's protocol, LinearisableRobot), got {type(robot).__name__}",
        )
    return robot


def linearisation_hooks(robot: object) -> LinearisationHooks:
    """The hooks of ``robot`` (a plant's ``robot``: its chain's owner, else the chain): what
    its ``linearisation_hooks()`` returns (the ITD II's ``Robot``: its closed forms), else
    :data:`CHAIN_HOOKS`.

    Raises:
        InvalidInputError: ``linearisation_hooks()`` returned something else.
    """
    provider = getattr(robot, "linearisation_hooks", None)
    if not callable(provider):
        return CHAIN_HOOKS
    hooks = provider()
    if not isinstance(hooks, LinearisationHooks):
        raise InvalidInputError(
            "robot",
            f"{type(robot).__name__}.linearisation_hooks() must return LinearisationHooks, "
            f"got {type(hooks).__name__}",
        )
    return hooks


def points(plant: Plant) -> dict:
    """``{name: frame id}``: the output frames of ``plant`` (its hooks' ``points``), checked.

    Raises:
        InvalidInputError: No ``"tool"`` first, or a name that is no non-empty string.
    """
    out = dict(linearisation_hooks(plant.robot).points(plant))
    names = list(out)
    if not names or names[0] != TOOL or any(not isinstance(n, str) or not n for n in names):
        raise InvalidInputError(
            "robot", f"the output points must be {TOOL!r} then the robot's own names, got {names}"
        )
    return out


def point_names(plant: Plant) -> tuple[str, ...]:
    """The names of ``plant``'s output points (:func:`points`): ``"tool"`` first."""
    return tuple(points(plant))


def settings(plant: Plant) -> dict:
    """The robot's own entries in an analysis' settings (its hooks' ``settings``; ``{}``
    without)."""
    hook = linearisation_hooks(plant.robot).settings
    return {} if hook is None else dict(hook(plant))


def owner(robot: object) -> object:
    """The object a chain belongs to (``chain.owner``), else ``robot`` itself: what a
    :class:`~itd_pin.simulation.plant.Plant` calls its ``robot``."""
    if isinstance(robot, ClosedChain) and robot.owner is not None:
        return robot.owner
    return robot


__all__ = [
    "CHAIN_HOOKS",
    "TOOL",
    "LinearisableRobot",
    "LinearisationHooks",
    "check_robot",
    "linearisation_hooks",
    "owner",
    "point_names",
    "points",
    "settings",
]
