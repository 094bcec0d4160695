"""``itd-pin identify``: dynamic parameters and friction from a recording (or a simulated
one)."""

from __future__ import annotations

import argparse

from itd_pin._io import write_json_atomic, write_text_atomic
from itd_pin.cli._common import SEED, number, output_option, wrote
from itd_pin.cli._robot import DEFAULT_ROBOT, robot_entry, robot_options
from itd_pin.exceptions import InvalidInputError, RecordingError

NAME = "identify"
HELP = "identify dynamic parameters and friction from a recording (or a simulated one)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The source (``--data`` or ``--simulate``), their options, the outputs."""
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--data", metavar="CSV", help="recording: t [s], q0.. [m], F0.. [N] or i0.. [A]"
    )
    src.add_argument(
        "--simulate", action="store_true",
        help="record an excitation run on a perturbed plant, identify, validate on a held-out run",
    )  # fmt: skip
    p.add_argument(
        "--motor-constant",
        type=number(float, lo=0.0, lo_open=True, hi=1e6),
        default=None,
        help="--data: [N/A] for current columns i0..",
    )
    p.add_argument(
        "--held-forces",
        action="store_true",
        default=None,
        help="--data: the forces are commands held over each sample (zero-order hold)",
    )
    _simulate_options(p)
    output_option(p, "--json", "json", "write the report as JSON", allow_stdout=True)
    output_option(
        p, "--plot", "plot", "measured vs predicted forces (held-out run / the recording)"
    )
    output_option(p, "--report", "text", "update the results block of this IDENTIFICATION.md")
    robot_options(p)  # --data: the robot recorded; --simulate: the ITD II's excitation only


def _simulate_options(p: argparse.ArgumentParser) -> None:
    """The options of ``--simulate``: the perturbed plant and its excitation run."""
    p.add_argument(
        "--perturb",
        type=number(float, lo=0.0, hi=0.5),
        default=None,
        help="--simulate: relative mass and inertia error of the plant (seeded; default 0.2)",
    )
    p.add_argument(
        "--perturb-mode",
        choices=("uniform", "scale"),
        default=None,
        help="--simulate: 'uniform' seeded errors per body (default), or masses, inertias x "
        "(1 + perturb)",
    )
    p.add_argument(
        "--fig4",
        action="store_true",
        default=None,
        help="--simulate: also the Fig. 4 case on that plant with identified / true / nominal FF",
    )
    p.add_argument(
        "--friction",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="--simulate: actuator friction on the plant (default: on)",
    )
    p.add_argument(
        "--duration",
        type=number(float, lo=1.0, hi=3600.0, unit="s"),
        default=None,
        help="--simulate: [s] excitation recording (default 20)",
    )
    p.add_argument(
        "--design-iterations",
        type=number(int, lo=0, hi=1000),
        default=None,
        help="--simulate: optimiser iterations of the excitation designer (default 5)",
    )
    p.add_argument(
        "--seed",
        type=SEED,
        default=None,
        help="--simulate: seed (plant, excitation, noise; default 0)",
    )


_SOURCE_OPTIONS = {  # dest: (flag, default, whether it belongs to --simulate)
    "motor_constant": ("--motor-constant", None, False),
    "held_forces": ("--held-forces", False, False),
    "perturb": ("--perturb", 0.2, True),
    "perturb_mode": ("--perturb-mode", "uniform", True),
    "fig4": ("--fig4", False, True),
    "friction": ("--friction", True, True),
    "duration": ("--duration", 20.0, True),
    "design_iterations": ("--design-iterations", 5, True),
    "seed": ("--seed", 0, True),
}
"""The options of one source, ``--data`` or ``--simulate``: given with the other they
would be ignored, so they are refused; else their default is filled in."""


def _source_options(args: argparse.Namespace) -> None:
    """Refuse an option of the other source; fill in the defaults."""
    for dest, (flag, default, of_simulate) in _SOURCE_OPTIONS.items():
        value = getattr(args, dest)
        if value is not None and of_simulate != bool(args.simulate):
            needs, given = ("--simulate", "--data") if of_simulate else ("--data", "--simulate")
            raise InvalidInputError(flag, f"applies to {needs} only, not {given}: drop it")
        if value is None:
            setattr(args, dest, default)


def _data_error(exc: RecordingError, path: str) -> InvalidInputError:
    """A recording's refusal about ``--data``: the file (and the line or the column)."""
    text = str(exc).split(": ", 1)[-1]
    if exc.column not in ("path", "motor_constant") and exc.column not in text:
        text = f"column {exc.column}: {text}"
    if str(path) not in text:
        text = f"{path}: {text}"
    flag = "--motor-constant" if exc.column == "motor_constant" else "--data"
    return InvalidInputError(flag, text)


def _recorded_chain(args: argparse.Namespace):
    """The chain of ``--robot`` for ``--data`` (``None``: the ITD II, its own closed forms);
    ``--simulate`` refused for another robot (its excitation designer is the ITD II's).

    Raises:
        InvalidInputError: About ``--robot``.
    """
    entry = robot_entry(args)
    if args.robot == DEFAULT_ROBOT:
        return None
    if args.simulate:
        raise InvalidInputError(
            "--robot",
            f"identify --simulate designs an excitation from the {DEFAULT_ROBOT}'s closed forms "
            f"(robots/itd2/excitation.py), which {args.robot} lacks: record an excitation of "
            f"it and give --data CSV --robot {args.robot}",
        )
    return entry.chain(entry.system())


def run(args: argparse.Namespace) -> int:
    """Identify (from the recording or a simulated one); print, plot, write the report."""
    from pathlib import Path

    from itd_pin.experiments import identification as ex

    _source_options(args)
    args._argument_flags = {"recording": "--data"}  # its axes against the robot's actuators
    chain = _recorded_chain(args)
    text = None
    if args.report:  # checked before the run (minutes long), not after it
        if not (args.simulate and args.fig4):
            raise InvalidInputError("--report", "needs --simulate --fig4 (the quoted results)")
        try:
            text = Path(args.report).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InvalidInputError(
                "--report", f"{args.report}: cannot read the document to update ({exc})"
            ) from None
    if args.simulate:
        report = ex.simulate_identification(
            perturb=args.perturb, friction=args.friction, seed=args.seed,
            duration=args.duration, design_iterations=args.design_iterations,
            perturb_mode=args.perturb_mode, fig4=args.fig4,
        )  # fmt: skip
        print(ex.summary(report))
    else:
        from itd_pin._io import check_input_path

        check_input_path("--data", args.data)  # before reading it
        try:
            report = ex.identify_csv(
                args.data,
                motor_constant=args.motor_constant,
                held_forces=args.held_forces,
                chain=chain,
            )
        except RecordingError as exc:
            raise _data_error(exc, args.data) from exc
        print(ex.summary(report))
    if args.plot:
        wrote(ex.plot(report, args.plot))
    report.pop("_series", None)
    if args.json:
        wrote(write_json_atomic(args.json, report))
    if text is not None:
        wrote(write_text_atomic(args.report, ex.updated_doc(text, report)))
    return 0
