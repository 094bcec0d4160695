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
        type=number(int, lo=0),
        default=None,
        help="workspace samples (default 1000 interior poses; 200 IK poses for other robots)",
    )
    p.add_argument("--seed", type=SEED, default=0, help="seed of the interior sample")
    robot_options(p)
    output_option(p, "--json", "json", "also write the summary as JSON", allow_stdout=True)


def run(args: argparse.Namespace) -> int:
    """Print the summary (and write it); exit 1 when the workspace check fails.

    A :class:`~itd_pin.model.chain.ClosedChain` gets the generic summary (IK over 200 poses
    by default); a robot with its own model (the ITD II) its own (1000 interior poses).
    """
    from itd_pin.model.chain import ClosedChain

    system = robot_entry(args).system()
    if isinstance(system, ClosedChain):
        from itd_pin.chain_summary import chain_summary, format_chain_summary

        n = 200 if args.samples is None else args.samples
        summary = chain_summary(system, n_samples=n, seed=args.seed)
        text, ok = format_chain_summary(summary), summary.get("workspace", {"ok": True})["ok"]
    else:
        from itd_pin.summary import format_summary, robot_summary

        n = 1000 if args.samples is None else args.samples
        summary = robot_summary(system, n_interior=n, seed=args.seed)
        text, ok = format_summary(summary), summary["workspace"]["ok"]
    print(text)
    if args.json:
        wrote(write_json_atomic(args.json, summary))
    return 0 if ok else 1
