"""``itd-pin urdf``: print or write a registered robot's generated URDF (the default robot's,
or ``--robot NAME``'s: the example robots' regenerate ``description/examples/urdf/``)."""

from __future__ import annotations

import argparse
import sys

from itd_pin._io import write_text_atomic
from itd_pin.cli._common import output_option, wrote
from itd_pin.cli._robot import DEFAULT_ROBOT, registered, robot_names, variants_help

NAME = "urdf"
HELP = "print or write the generated URDF of the default robot (or --robot NAME's)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``--robot``, ``--strut-model`` and ``--out``."""
    p.add_argument(
        "--robot",
        choices=robot_names(),
        default=DEFAULT_ROBOT,
        help="the registered robot whose generated URDF to print",
    )
    p.add_argument(
        "--strut-model",
        "--variant",
        dest="strut_model",
        default=None,
        help=lambda: variants_help("the URDF") + " (--variant: the same)",
    )
    output_option(p, "--out", "text", "write to PATH (atomically) instead of stdout")


def run(args: argparse.Namespace) -> int:
    """Generate the URDF (the registry entry's); write it to ``--out`` or stdout."""
    args._argument_flags = {"variant": "--strut-model"}
    text = registered(args.robot).urdf_text(args.strut_model)
    if args.out:
        wrote(write_text_atomic(args.out, text))
    else:
        sys.stdout.write(text)
    return 0
