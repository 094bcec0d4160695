"""``itd-pin summary``: the default command, a robot's structure, workspace and forces."""

from __future__ import annotations

import argparse

from itd_pin._io import write_json_atomic
from itd_pin.cli._common import SEED, number, output_option, wrote
from itd_pin.cli._robot import robot_entry, robot_options

NAME = "summary"
HELP = "summarise the default robot (the default command)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The workspace sample, the robot and ``--json``."""
    p.add_argument(
        "--samples",
        type=number(int, lo=0, hi=1_000_000),
        default=None,
        help="workspace samples (default 1000 interior poses; 200 IK poses for other robots)",
    )
    p.add_argument("--seed", type=SEED, default=0, help="seed of the interior sample")
    robot_options(p)
    output_option(p, "--json", "json", "also write the summary as JSON", allow_stdout=True)


def run(args: argparse.Namespace) -> int:
    """Print the summary (and write it); exit 1 when the workspace check fails.

    The summary registered for the robot's type (:func:`itd_pin.summary.summarise`): a
    :class:`~itd_pin.model.chain.ClosedChain` the generic one (IK over 200 poses by
    default), the ITD II its own (1000 interior poses).
    """
    from itd_pin.summary import summarise

    summary, text, ok = summarise(robot_entry(args).system(), args.samples, args.seed)
    print(text)
    if args.json:
        wrote(write_json_atomic(args.json, summary))
    return 0 if ok else 1
