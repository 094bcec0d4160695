"""Robots known by name, and the robot files the toolkit reads: one registry.

A :class:`RobotEntry` says what a named robot provides: the system that
:func:`~itd_pin.simulation.loop.simulate`, :class:`~itd_pin.simulation.plant.Plant` and
:class:`~itd_pin.control.controller.Controller` take (a
:class:`~itd_pin.model.chain.ClosedChain`, or an object with its own plant and control
hooks, ``closed_chain(config)`` and ``control_model()``), whether it is hand-held, its
default feed-forward, its own variants (the ITD II's strut models) and generated URDF.
The CLI reads its ``--robot`` choices and every robot-dependent default from here, so it
never asks for a robot by name.

The shipped example robots (:data:`itd_pin.description.examples.EXAMPLES`) are
registered here; the robot layer registers its own robots when it is imported (the ITD
II: ``import itd_pin.robots``), since the core may not import it. The file formats are
those of :mod:`itd_pin.model.formats` (:func:`chain_formats`); :func:`resolve_robot` turns
a ``--robot`` value, a name or a path, into an entry.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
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


@dataclass(frozen=True, init=False)
class RobotEntry:
    """A robot known by name.

    :attr:`hand_held` is given as a bool, or as a callable returning it, called once when
    first read (so an entry costs nothing to make: the example robots' comes from their
    spec).

    Attributes:
        name: The name (``--robot NAME``).
        description: One line in the user's words.
        build: ``build() -> system``: a fresh system for ``simulate()``, ``Plant`` and
            ``Controller`` (a :class:`~itd_pin.model.chain.ClosedChain`, or a robot with
            ``closed_chain(config)`` and ``control_model()``).
        variants: The robot's own variants of its model, the first the default (the ITD
            II's strut models ``"distributed"`` / ``"lumped"``; its plant hook's option);
            empty: none.
        variant_kind: What a variant is, in the user's words (``"strut model"``), for
            messages and help.
        variant_option: The plant chain option a variant is given as
            (``PlantConfig(chain_options={variant_option: variant})``; the ITD II's
            ``"strut_model"``): :meth:`chain_options`.
        urdf: ``urdf(variant) -> str``: the generated URDF text (``variant`` one of
            ``variants``, ``None`` when there are none); ``None``: not generated.
        home: ``home(system) -> (4, 4)``: the tool's home pose in the root; ``None``:
            the chain's tool at its reference assembly.
    """

    name: str
    description: str
    build: Callable[[], object]
    variants: tuple[str, ...]
    variant_kind: str
    variant_option: str
    urdf: Callable[[str | None], str] | None
    home: Callable[[object], np.ndarray] | None
    _hand_held: bool | Callable[[], bool] = field(repr=False, compare=False)

    def __init__(
        self,
        name: str,
        description: str,
        build: Callable[[], object],
        hand_held: bool | Callable[[], bool],
        variants: Sequence[str] = (),
        urdf: Callable[[str | None], str] | None = None,
        home: Callable[[object], np.ndarray] | None = None,
        *,
        variant_kind: str = "variant",
        variant_option: str = "variant",
        strut_models: Sequence[str] | None = None,
    ) -> None:
        if strut_models is not None:
            warnings.warn(
                "RobotEntry(strut_models=...) is deprecated: pass variants=... (and "
                "variant_kind='strut model')",
                DeprecationWarning,
                stacklevel=2,
            )
            if variants:
                raise InvalidInputError("strut_models", "give variants alone")
            variants = strut_models
        if not isinstance(name, str) or not name:
            raise InvalidInputError("name", f"expected a non-empty string, got {name!r}")
        if not callable(build):
            raise InvalidInputError("build", f"expected a callable, got {build!r}")
        if isinstance(variants, str) or not all(isinstance(v, str) and v for v in variants):
            raise InvalidInputError("variants", f"expected names, got {variants!r}")
        for attribute, value in (
            ("name", name),
            ("description", description),
            ("build", build),
            ("variants", tuple(variants)),
            ("variant_kind", variant_kind),
            ("variant_option", variant_option),
            ("urdf", urdf),
            ("home", home),
            ("_hand_held", hand_held),
        ):
            object.__setattr__(self, attribute, value)

    @property
    def hand_held(self) -> bool:
        """The root is hand-held (a free-flyer moved by the hand): base motion, base
        sensing and estimation apply; else the root is fixed in the world."""
        value = self._hand_held
        if callable(value):
            value = bool(value())
            object.__setattr__(self, "_hand_held", value)
        return bool(value)

    @property
    def strut_models(self) -> tuple[str, ...]:
        """Deprecated: :attr:`variants`."""
        warnings.warn(
            "RobotEntry.strut_models is deprecated: use RobotEntry.variants",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.variants

    def system(self) -> object:
        """A fresh system (what ``build`` returns)."""
        return self.build()

    def chain(self, system: object | None = None) -> ClosedChain:
        """The robot as a :class:`~itd_pin.model.chain.ClosedChain` (``system``'s, else a
        fresh one's; the default variant)."""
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

    def variant(self, name: str | None = None) -> str | None:
        """``name`` checked against the robot's :attr:`variants` (``None``: the first;
        ``None`` too when the robot has none).

        Raises:
            InvalidInputError: A variant the robot does not offer (argument ``variant``).
        """
        if name is None:
            return self.variants[0] if self.variants else None
        if name not in self.variants:
            kind = self.variant_kind
            if not self.variants:
                message = f"{self.name} has no {kind}s (got {name!r})"
            else:
                message = f"{self.name} offers the {kind}s {', '.join(self.variants)}, got {name!r}"
            raise InvalidInputError("variant", message)
        return name

    def chain_options(self, variant: str | None = None) -> dict[str, str]:
        """The plant's chain options for ``variant`` (checked by :meth:`variant`; ``None``:
        the first): ``{variant_option: variant}``, ``{}`` for a robot without variants.

        Raises:
            InvalidInputError: A variant the robot does not offer (argument ``variant``).
        """
        name = self.variant(variant)
        return {} if name is None else {self.variant_option: name}

    def strut_model(self, strut_model: str | None = None) -> str | None:
        """Deprecated: :meth:`variant`."""
        warnings.warn(
            "RobotEntry.strut_model() is deprecated: use RobotEntry.variant()",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.variant(strut_model)

    def urdf_text(self, variant: str | None = None, *, strut_model: str | None = None) -> str:
        """The generated URDF (``variant``: one of :attr:`variants`, default the first;
        ``strut_model=``: deprecated, the same).

        Raises:
            InvalidInputError: No generated URDF, or an unknown ``variant``.
        """
        if strut_model is not None:
            warnings.warn(
                "RobotEntry.urdf_text(strut_model=...) is deprecated: pass the variant",
                DeprecationWarning,
                stacklevel=2,
            )
            variant = strut_model if variant is None else variant
        if self.urdf is None:
            raise InvalidInputError("robot", f"{self.name} has no generated URDF")
        return self.urdf(self.variant(variant))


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
    q_guess: np.ndarray | None = None,
    spherical_named: str | None = None,
) -> RobotEntry:
    """An entry for a robot file of any registered format (loaded once, here: its errors
    come now), named by its path; ``q_guess`` (nq,) is its assembly's start (the branch:
    the assembly nearest it; default the model's neutral configuration);
    ``spherical_named`` re-types an extended URDF's revolute joints whose names contain it
    as spherical joints (:func:`~itd_pin.model.extended_urdf.spherical_by_name`).

    Raises:
        InvalidInputError, UrdfLoopError, ActuationError: as :meth:`ClosedChain.load`;
            ``spherical_named`` for a file of another format.
    """
    from itd_pin.model.chain import ClosedChain
    from itd_pin.model.formats import detect_format

    kwargs: dict[str, Any] = {} if task_axes is None else {"task_axes": list(task_axes)}
    if q_guess is not None:
        kwargs["q_guess"] = q_guess
    if spherical_named is not None:
        fmt = detect_format(path)
        if fmt.name != "extended-urdf":
            raise InvalidInputError(
                "spherical_named",
                f"{path}: applies to an extended URDF (robot.urdf + robot.yaml), not "
                f"{fmt.description}",
            )
        kwargs["spherical_named"] = spherical_named
    chain = ClosedChain.load(path, actuated, root, tool=tool, **kwargs)
    return RobotEntry(str(path), chain.source, lambda: chain, chain.root == "free")


SHIPPED_FILES = "urdf"
"""The package's folder (``urdf`` beside this module) in which an installed wheel holds
the repository's ``urdf/`` (``pyproject.toml``: ``wheel.packages``)."""


def robot_file(name: str) -> Path:
    """The shipped robot file of a registered robot (``urdf/NAME.urdf``: the examples'
    and the ITD II's generated URDFs), found by name wherever itd-pin is installed: the
    installed package's :data:`SHIPPED_FILES`, else the source checkout's ``urdf/``.

    Raises:
        InvalidInputError: No shipped file of that name (the message lists them).
    """
    package = Path(__file__).resolve().parent
    for folder in (package / SHIPPED_FILES, package.parent / "urdf"):
        path = folder / f"{name}.urdf"
        if path.is_file():
            return path
    shipped = sorted(
        p.stem
        for folder in (package / SHIPPED_FILES, package.parent / "urdf")
        if folder.is_dir()
        for p in folder.glob("*.urdf")
    )
    raise InvalidInputError(
        "name", f"no shipped robot file {name!r}; shipped: {', '.join(shipped) or 'none'}"
    )


def resolve_robot(name_or_path: str | os.PathLike, **file_options: Any) -> RobotEntry:
    """The registered robot ``name_or_path``, else the robot file at that path
    (:func:`file_entry` with ``file_options``: ``actuated``, ``root``, ``tool``,
    ``task_axes``, ``q_guess``, ``spherical_named``).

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


def _example_hand_held(name: str) -> bool:
    """Whether the example's root is free: its spec's ``root`` (read when first asked)."""
    from itd_pin.description.examples import example_spec

    return example_spec(name).root == "free"


_EXAMPLES = (
    ("gough-stewart", "a 6-UPS Gough-Stewart platform on a hand-held base"),
    ("delta", "a 3-DOF Delta on a fixed base"),
    ("five-bar", "a planar 2-DOF five-bar on a fixed base"),
)
"""The shipped examples (:data:`itd_pin.description.examples.EXAMPLES`): name and
description; whether each is hand-held is its
:class:`~itd_pin.description.examples.spec.ExampleSpec`'s ``root``, read when first asked
(importing the examples costs ~0.2 s, too much for ``itd-pin --help``;
``tests/test_registry.py`` holds the names to the examples)."""

for _name, _text in _EXAMPLES:
    register_robot(
        RobotEntry(
            _name,
            _text,
            lambda name=_name: _example(name),
            lambda name=_name: _example_hand_held(name),
            urdf=lambda _variant, name=_name: _example_urdf(name),
        )
    )
del _name, _text


__all__ = [
    "RobotEntry",
    "chain_formats",
    "file_entry",
    "register_robot",
    "resolve_robot",
    "robot_entry",
    "robot_file",
    "robot_names",
    "unregister_robot",
]
