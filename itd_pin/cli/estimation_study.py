"""``itd-pin estimation-study``: base sensing (ideal, measured, tracker, estimator) against
the disturbance."""

from __future__ import annotations

import argparse

from itd_pin.cli._study import run_study, study_options

NAME = "estimation-study"
HELP = "base sensing (ideal, measured, tracker, IMU + tracker estimator) vs disturbance"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The study's options."""
    study_options(p, "out/estimation", "one latency, short runs (~1 min)", "ESTIMATION.md")


def run(args: argparse.Namespace) -> int:
    """Run the study and print its table."""
    from itd_pin.experiments import estimation

    print(estimation.table(run_study(estimation.run, args)))
    return 0
