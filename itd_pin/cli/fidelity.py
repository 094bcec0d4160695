"""``itd-pin fidelity``: the model-fidelity benchmark, feed-forward models x plants."""

from __future__ import annotations

import argparse

from itd_pin._io import write_text_atomic
from itd_pin.cli._common import wrote
from itd_pin.cli._robot import robot_entry, robot_options, robot_spec
from itd_pin.cli._study import run_study, study_options

NAME = "fidelity"
HELP = "model-fidelity benchmark: feed-forward models x plants"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The study's options and the robot."""
    study_options(p, "out/fidelity", "reduced durations (<= 2 min)", "FIDELITY.md")
    robot_options(p)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print its table: a robot with a study of its own
    (``fidelity.register_robot_study``: the ITD II's feed-forward x plant study) runs it,
    any other chain the Pinocchio rungs (``chain_fidelity``)."""
    from itd_pin.experiments import fidelity

    entry = robot_entry(args)
    system = entry.system()  # refused before the run, in the CLI's words
    own = fidelity.robot_study(args.robot)
    if own is not None:
        study, table = own
        print(table(run_study(study, args)))
        return 0
    from itd_pin.experiments import chain_fidelity

    args._argument_flags = {"tool": "--tool-frame"}
    entry.tool_home(system)  # the chain's own refusal of a missing tool frame, before the study
    spec = robot_spec(args)

    def study(out, quick, executor, json_path, report_path):
        res = chain_fidelity.run(spec, out, quick=quick, executor=executor, json_path=json_path)
        if report_path:
            wrote(write_text_atomic(report_path, fidelity.report(out, chain=res)))
        return res

    print(chain_fidelity.table(run_study(study, args)))
    return 0
