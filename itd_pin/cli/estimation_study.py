"""``itd-pin estimation-study``: base sensing (ideal, measured, tracker, estimator) against
the disturbance."""

from __future__ import annotations

import argparse

from itd_pin.cli._robot import DEFAULT_ROBOT, hand_held_entry, robot_options, robot_spec
from itd_pin.cli._study import run_study, study_options
from itd_pin.exceptions import InvalidInputError

NAME = "estimation-study"
HELP = "base sensing (ideal, measured, tracker, IMU + tracker estimator) vs disturbance"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The study's options and the robot (a hand-held one)."""
    study_options(p, "out/estimation", "one latency, short runs (~1 min)", "ESTIMATION.md")
    robot_options(p)


def run(args: argparse.Namespace) -> int:
    """Run the study (the ITD II's, or the same cells on another hand-held robot with its
    own default feed-forward) and print its table."""
    from itd_pin.experiments import estimation

    entry = hand_held_entry(args, "the estimation study (the hand moves the base)")
    spec = None
    if args.robot != DEFAULT_ROBOT:
        if args.report:
            raise InvalidInputError(
                "--report",
                f"docs/ESTIMATION.md describes the {DEFAULT_ROBOT} study: drop --report for "
                f"--robot {args.robot} (results.json and results.md are written to --out)",
            )
        entry.tool_home(entry.system())  # the chain's own refusals (its tool frame), first
        spec = robot_spec(args)

    def study(out, **kw):
        return estimation.run(out, robot=spec, **kw)

    print(estimation.table(run_study(study, args)))
    return 0
