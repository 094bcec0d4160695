"""``--robot`` and the options that describe a robot file (summary, simulate, fidelity)."""

from __future__ import annotations

import argparse

from itd_pin.exceptions import InvalidInputError

ROBOTS = ("itd2", "gough-stewart", "delta", "five-bar")
"""Robots known by name to ``--robot`` (any other value is a path)."""


def robot_chain(args: argparse.Namespace):
    """The :class:`~itd_pin.ClosedChain` named or pointed to by ``--robot`` (not itd2)."""
    from pathlib import Path

    from itd_pin.model.chain import ClosedChain

    if args.robot in ROBOTS:
        return ClosedChain.example(args.robot)
    path = Path(args.robot)
    if not path.exists():
        raise InvalidInputError(
            "--robot",
            f"{args.robot!r} is neither one of {', '.join(ROBOTS)} nor an existing URDF, "
            "MJCF file or extended-URDF folder",
        )
    axes = args.task_axes.split(",") if args.task_axes else None
    actuated = args.actuated.split(",") if args.actuated else None
    return ClosedChain.load(path, actuated, args.root, tool=args.tool_frame or None, task_axes=axes)


def no_path_options(args: argparse.Namespace) -> None:
    """Refuse the options that describe a robot file when the robot is the ITD II."""
    for dest, flag in (
        ("actuated", "--actuated"),
        ("tool_frame", "--tool-frame"),
        ("task_axes", "--task-axes"),
    ):
        if getattr(args, dest, None):
            raise InvalidInputError(flag, "describes a robot file: give --robot PATH")
    if getattr(args, "root", "fixed") != "fixed":
        raise InvalidInputError("--root", "describes a robot file: give --robot PATH")


def robot_options(p: argparse.ArgumentParser) -> None:
    """``--robot`` and the options of a robot file (``--actuated``, ``--root``, ...)."""
    p.add_argument(
        "--robot",
        default="itd2",
        help=f"{', '.join(ROBOTS)}, or PATH: a URDF with <loop>s, an extended-URDF folder "
        "(robot.urdf + robot.yaml) or an MJCF file",
    )
    p.add_argument(
        "--actuated", help="comma-separated actuated joints (PATH; default: the file's motors)"
    )
    p.add_argument("--root", choices=("fixed", "free"), default="fixed", help="PATH's root")
    p.add_argument("--tool-frame", help="PATH's tool frame (for IK and the loop)")
    p.add_argument("--task-axes", help="PATH's controlled tool axes, e.g. x,z (x y z rx ry rz)")
