"""``itd-pin reproduce``: the paper's experiments (Figs. 4-9) and their report."""

from __future__ import annotations

import argparse

from itd_pin.cli._common import number, wrote
from itd_pin.cli._study import run_study, study_options

NAME = "reproduce"
HELP = "run the paper's experiments (Figs. 4-9) and report"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The study's options, the timing profile (or its fit), Fig. 6's pivot, comparisons."""
    study_options(p, "out/reproduce", "shorter runs, coarser sweeps (<= 60 s)", "REPRODUCTION.md")
    p.add_argument(
        "--profile",
        choices=("paper", "device"),
        default="paper",
        help="loop timing: the structure fitted to the paper, or every base signal one "
        "sample late (docs/REPRODUCTION.md)",
    )
    p.add_argument(
        "--fit-timing",
        action="store_true",
        help="instead: fit the timing structure to the paper (fit.json, fit.md in --out)",
    )
    p.add_argument(
        "--pivot-height",
        type=number(float, lo=-0.5, hi=0.5, unit="m"),
        default=None,
        help="[m] Fig. 6: the rotation axis above the slider joints (default: the base origin)",
    )
    p.add_argument("--compare", metavar="PATH", help="the other profile's results.json (table)")
    p.add_argument("--fit-results", metavar="PATH", help="a --fit-timing fit.json (report)")


def run(args: argparse.Namespace) -> int:
    """Run the reproduction (or the timing fit) and print its table."""
    from itd_pin.experiments.report import load_results, reproduce, results_table

    if args.fit_timing:
        from itd_pin.experiments.timing_fit_report import fit_table, run_fit

        def fit(out, quick, executor, json_path, report_path):
            return run_fit(out, executor=executor, json_path=json_path)

        print(fit_table(run_study(fit, args)))
        return 0
    compare = load_results(args.compare, "--compare") if args.compare else None
    fit_res = load_results(args.fit_results, "--fit-results") if args.fit_results else None

    def study(out, **kw):
        return reproduce(
            out,
            profile=args.profile,
            compare=compare,
            fit=fit_res,
            pivot_height=args.pivot_height,
            **kw,
        )

    print(results_table(run_study(study, args), compare))
    if args.json:
        wrote(args.json)
    return 0
