"""``--robot`` and the options that describe a robot file (summary, simulate, fidelity):
the names are those of the robot registry (:mod:`itd_pin.registry`), any other value a
path in one of its formats."""

from __future__ import annotations

import argparse

from itd_pin.exceptions import InvalidInputError

DEFAULT_ROBOT = "itd2"
"""``--robot``'s default (the robot of the paper), listed first in the help."""

_PATH_OPTIONS = (
    ("actuated", "--actuated"),
    ("tool_frame", "--tool-frame"),
    ("task_axes", "--task-axes"),
)


def _registry():
    """:mod:`itd_pin.registry` with the robot layer's robots registered (importing
    :mod:`itd_pin.robots` registers them)."""
    import itd_pin.registry
    import itd_pin.robots  # registers the robot layer's robots

    return itd_pin.registry


def robot_names() -> tuple[str, ...]:
    """The registered robots, :data:`DEFAULT_ROBOT` first."""
    return tuple(sorted(_registry().robot_names(), key=lambda n: n != DEFAULT_ROBOT))


def registered(name: str):
    """The :class:`~itd_pin.registry.RobotEntry` registered as ``name``."""
    return _registry().robot_entry(name)


def variants_help(what: str = "the simulated robot") -> str:
    """The help of a variant option (``--plant-struts``, ``urdf --strut-model``): each
    robot's variants (its registry entry's ``variants``), the first its default."""
    offers = [
        f"{n}: {e.variants[0]} (default){''.join(', ' + m for m in e.variants[1:])}"
        for n in robot_names()
        if (e := registered(n)).variants
    ]
    return f"variant of {what}, one its --robot offers (" + "; ".join(offers) + ")"


def robot_entry(args: argparse.Namespace):
    """The :class:`~itd_pin.registry.RobotEntry` named or pointed to by ``--robot``; a
    registered name refuses the options of a robot file."""
    if args.robot in robot_names():
        no_path_options(args)
        return registered(args.robot)
    return _registry().resolve_robot(
        args.robot,
        actuated=args.actuated.split(",") if args.actuated else None,
        root=args.root,
        tool=args.tool_frame or None,
        task_axes=args.task_axes.split(",") if args.task_axes else None,
    )


def _formats() -> str:
    """The robot file formats (:func:`~itd_pin.model.formats.describe_formats`)."""
    from itd_pin.model.formats import describe_formats

    _registry()  # the robot layer may register formats too
    text = describe_formats()
    return text[:1].lower() + text[1:]


def no_path_options(args: argparse.Namespace) -> None:
    """Refuse the options that describe a robot file when ``--robot`` names a robot."""
    for dest, flag in _PATH_OPTIONS:
        if getattr(args, dest, None):
            raise InvalidInputError(flag, "describes a robot file: give --robot PATH")
    if getattr(args, "root", "fixed") != "fixed":
        raise InvalidInputError("--root", "describes a robot file: give --robot PATH")


def robot_options(p: argparse.ArgumentParser) -> None:
    """``--robot`` and the options of a robot file (``--actuated``, ``--root``, ...)."""
    p.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        help=f"{', '.join(robot_names())}, or PATH: {_formats()}",
    )
    p.add_argument(
        "--actuated", help="comma-separated actuated joints (PATH; default: the file's motors)"
    )
    p.add_argument("--root", choices=("fixed", "free"), default="fixed", help="PATH's root")
    p.add_argument("--tool-frame", help="PATH's tool frame (for IK and the loop)")
    p.add_argument("--task-axes", help="PATH's controlled tool axes, e.g. x,z (x y z rx ry rz)")
