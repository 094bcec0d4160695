"""``itd-pin urdf``: print or write the generated URDF of the default robot."""

from __future__ import annotations

import argparse
import sys

from itd_pin._io import write_text_atomic
from itd_pin.cli._common import output_option, wrote
from itd_pin.cli._robot import DEFAULT_ROBOT, registered, strut_models

NAME = "urdf"
HELP = "print or write the generated URDF of the default robot"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``--strut-model`` and ``--out``."""
    p.add_argument(
        "--strut-model",
        choices=strut_models(),
        default=strut_models()[0],
        help="struts as distributed rods or as point masses at their ends",
    )
    output_option(p, "--out", "text", "write to PATH (atomically) instead of stdout")


def run(args: argparse.Namespace) -> int:
    """Generate the URDF; write it to ``--out`` or stdout."""
    text = registered(DEFAULT_ROBOT).urdf_text(args.strut_model)
    if args.out:
        wrote(write_text_atomic(args.out, text))
    else:
        sys.stdout.write(text)
    return 0
