"""``itd-pin calibrate``: the one calibration, the slider mass against Fig. 4."""

from __future__ import annotations

import argparse

from itd_pin._io import write_json_atomic
from itd_pin.cli._common import number, output_option, wrote

NAME = "calibrate"
HELP = "the one calibration: slider mass against Fig. 4"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``--iterations`` and ``--json``."""
    p.add_argument(
        "--iterations",
        type=number(int, lo=1, hi=60),
        default=8,
        help="bisection steps of the slider-mass search (each one runs the Fig. 4 PD case)",
    )
    output_option(p, "--json", "json", "also write the calibration as JSON", allow_stdout=True)


def run(args: argparse.Namespace) -> int:
    """Search the slider mass; print the scan and the result."""
    from itd_pin.experiments.calibration import calibrate_slider_mass

    res = calibrate_slider_mass(iterations=args.iterations)
    for mass, transfer in res["scan"]:
        print(f"slider mass {mass * 1e3:7.1f} g -> Fig. 4 PD-only transfer {transfer:.4f}")
    print(
        f"calibrated slider mass {res['slider_mass_kg'] * 1e3:.1f} g "
        f"(tool {res['tool_mass_kg'] * 1e3:.0f} g,"
        f" ratio {res['ratio']:.3f}): transfer {res['transfer']:.4f} (paper 0.3)"
    )
    if args.json:
        wrote(write_json_atomic(args.json, res))
    return 0
