"""Robots known by name, and the robot files the toolkit reads: one registry.

A :class:`RobotEntry` says what a named robot provides: the system that
:func:`~itd_pin.simulation.loop.simulate`, :class:`~itd_pin.simulation.plant.Plant` and
:class:`~itd_pin.control.controller.Controller` take (a
:class:`~itd_pin.model.chain.ClosedChain`, or an object with its own plant and control
hooks, ``closed_chain(config)`` and ``control_model()``), whether it is hand-held, its
default feed-forward, its own plant variants and generated URDF. The CLI reads its
``--robot`` choices and every robot-dependent default from here, so it never asks for a
robot by name.

The shipped example robots (:data:`itd_pin.description.examples.EXAMPLES`) are
registered here; the robot layer registers its own robots when it is imported (the ITD
II: ``import itd_pin.robots``), since the core may not import it. The file formats are
those of :mod:`itd_pin.model.formats` (:func:`chain_formats`); :func:`resolve_robot` turns
a ``--robot`` value, a name or a path, into an entry.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from itd_pin._registry import Registry
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.formats import chain_formats, describe_formats

if TYPE_CHECKING:
    import numpy as np

    from itd_pin.model.chain import ClosedChain

# The module imports neither Pinocchio nor the chain at its top (the functions import
# what they build), so that the names and facts can be read cheaply (a CLI's --help).


@dataclass(frozen=True)
class RobotEntry:
    """A robot known by name.

    Attributes:
        name: The name (``--robot NAME``).
        description: One line in the user's words.
        build: ``build() -> system``: a fresh system for ``simulate()``, ``Plant`` and
            ``Controller`` (a :class:`~itd_pin.model.chain.ClosedChain`, or a robot with
            ``closed_chain(config)`` and ``control_model()``).
        hand_held: The root is hand-held (a free-flyer moved by the hand): base motion,
            base sensing and estimation apply; else the root is fixed in the world.
        strut_models: The robot's own plant variants (the ITD II's ``"lumped"`` /
            ``"distributed"`` struts), the first the default; empty: none.
        urdf: ``urdf(strut_model) -> str``: the generated URDF text (``strut_model``
            one of ``strut_models``, ``None`` when there are none); ``None``: not generated.
        home: ``home(system) -> (4, 4)``: the tool's home pose in the root; ``None``:
            the chain's tool at its reference assembly.
    """

    name: str
    description: str
    build: Callable[[], object]
    hand_held: bool
    strut_models: tuple[str, ...] = ()
    urdf: Callable[[str | None], str] | None = None
    home: Callable[[object], np.ndarray] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError("name", f"expected a non-empty string, got {self.name!r}")
        if not callable(self.build):
            raise InvalidInputError("build", f"expected a callable, got {self.build!r}")
        object.__setattr__(self, "strut_models", tuple(self.strut_models))

    def system(self) -> object:
        """A fresh system (what ``build`` returns)."""
        return self.build()

    def chain(self, system: object | None = None) -> ClosedChain:
        """The robot as a :class:`~itd_pin.model.chain.ClosedChain` (``system``'s, else a
        fresh one's; the default plant variant)."""
        system = self.build() if system is None else system
        hook = getattr(system, "closed_chain", None)
        return system if hook is None else hook()

    def tool_home(self, system: object | None = None) -> np.ndarray:
        """(4, 4) the tool's home pose in the root (``home``, else the tool at the
        chain's reference assembly, the root at the origin)."""
        system = self.build() if system is None else system
        if self.home is not None:
            return self.home(system)
        chain = self.chain(system)
        return chain.tool_pose(chain.q_reference)

    def default_feedforward(self, system: object | None = None) -> str:
        """The feed-forward ``ControllerConfig(feedforward=None)`` picks for the robot (the
        feed-forward registry's :func:`~itd_pin.control.feedforward.default_name`: one
        source of the default, not a copy)."""
        from itd_pin.control.feedforward import default_name

        return default_name(self.build() if system is None else system)

    def feedforward_models(self, system: object | None = None) -> tuple[str, ...]:
        """The feed-forward names the robot offers (:func:`itd_pin.control.feedforward.names`)."""
        from itd_pin.control.feedforward import names

        system = self.build() if system is None else system
        return names(system)

    def strut_model(self, strut_model: str | None = None) -> str | None:
        """``strut_model`` checked against the robot's :attr:`strut_models` (``None``: the
        first; ``None`` too when the robot has none).

        Raises:
            InvalidInputError: A ``strut_model`` the robot does not offer.
        """
        if strut_model is None:
            return self.strut_models[0] if self.strut_models else None
        if strut_model not in self.strut_models:
            if not self.strut_models:
                message = f"{self.name} has no strut models (got {strut_model!r})"
            else:
                offered = ", ".join(self.strut_models)
                message = f"{self.name} offers the strut models {offered}, got {strut_model!r}"
            raise InvalidInputError("strut_model", message)
        return strut_model

    def urdf_text(self, strut_model: str | None = None) -> str:
        """The generated URDF (``strut_model``: one of ``strut_models``, default the first).

        Raises:
            InvalidInputError: No generated URDF, or an unknown ``strut_model``.
        """
        if self.urdf is None:
            raise InvalidInputError("robot", f"{self.name} has no generated URDF")
        return self.urdf(self.strut_model(strut_model))


_ROBOTS: Registry[RobotEntry] = Registry("robot", "robot")


def register_robot(entry: RobotEntry, replace: bool = False) -> RobotEntry:
    """Make ``entry`` known by its name.

    Raises:
        InvalidInputError: ``entry`` is not a :class:`RobotEntry`, or its name is taken
            (and ``replace`` is false).
    """
    if not isinstance(entry, RobotEntry):
        raise InvalidInputError("entry", f"expected a RobotEntry, got {type(entry).__name__}")
    return _ROBOTS.add(entry.name, entry, replace, argument="entry")


def unregister_robot(name: str) -> RobotEntry:
    """Forget the robot registered as ``name`` and return its entry.

    Raises:
        InvalidInputError: ``name`` is not registered.
    """
    return _ROBOTS.remove(name)


def robot_names() -> tuple[str, ...]:
    """The registered robots' names, in registration order."""
    return _ROBOTS.names()


def robot_entry(name: str) -> RobotEntry:
    """The entry registered as ``name``.

    Raises:
        InvalidInputError: No robot ``name`` (lists the registered ones).
    """
    if name not in _ROBOTS:
        raise InvalidInputError(
            "robot", f"no robot {name!r}; choose one of {', '.join(robot_names())}"
        )
    return _ROBOTS.get(name)


def file_entry(
    path: str | os.PathLike,
    actuated: Sequence[str] | None = None,
    root: str = "fixed",
    tool: str | None = None,
    task_axes: Sequence[str] | None = None,
) -> RobotEntry:
    """An entry for a robot file of any registered format (loaded once, here: its errors
    come now), named by its path.

    Raises:
        InvalidInputError, UrdfLoopError, ActuationError: as :meth:`ClosedChain.load`.
    """
    from itd_pin.model.chain import ClosedChain

    kwargs = {} if task_axes is None else {"task_axes": list(task_axes)}
    chain = ClosedChain.load(path, actuated, root, tool=tool, **kwargs)
    return RobotEntry(str(path), chain.source, lambda: chain, chain.root == "free")


def resolve_robot(name_or_path: str | os.PathLike, **file_options: Any) -> RobotEntry:
    """The registered robot ``name_or_path``, else the robot file at that path
    (:func:`file_entry` with ``file_options``: ``actuated``, ``root``, ``tool``,
    ``task_axes``).

    Raises:
        InvalidInputError: Neither a registered name nor an existing path (the message
            lists the names and the formats).
    """
    if name_or_path in _ROBOTS:
        return _ROBOTS.get(name_or_path)
    if not Path(name_or_path).exists():
        raise InvalidInputError(
            "robot",
            f"{str(name_or_path)!r} is neither one of {', '.join(robot_names())} nor an "
            f"existing file or folder ({describe_formats()})",
        )
    return file_entry(name_or_path, **file_options)


def _example(name: str):
    from itd_pin.model.chain import ClosedChain

    return ClosedChain.example(name)


def _example_urdf(name: str) -> str:
    from itd_pin.description.examples import example_urdf

    return example_urdf(name)


_EXAMPLES = (
    ("gough-stewart", True, "a 6-UPS Gough-Stewart platform on a hand-held base"),
    ("delta", False, "a 3-DOF Delta on a fixed base"),
    ("five-bar", False, "a planar 2-DOF five-bar on a fixed base"),
)
"""The shipped examples (:data:`itd_pin.description.examples.EXAMPLES`): name, hand-held,
description (``tests/test_registry.py`` holds them to the chains they build)."""

for _name, _hand_held, _text in _EXAMPLES:
    register_robot(
        RobotEntry(
            _name,
            _text,
            lambda name=_name: _example(name),
            _hand_held,
            urdf=lambda _strut_model, name=_name: _example_urdf(name),
        )
    )
del _name, _hand_held, _text


__all__ = [
    "RobotEntry",
    "chain_formats",
    "file_entry",
    "register_robot",
    "resolve_robot",
    "robot_entry",
    "robot_names",
    "unregister_robot",
]
