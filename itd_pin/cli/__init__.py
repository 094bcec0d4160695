"""The ``itd-pin`` command line: one module per command, the shared handling in
:mod:`itd_pin.cli._common`.

Every command gets the same handling from :func:`main` (no per-command code needed):

* errors: one line ``itd-pin: error: ...`` on stderr, never a traceback; exit status 2 for bad
  arguments (argparse errors, :data:`~itd_pin.cli._common.BAD_ARGUMENT` errors: invalid input,
  parameters or output paths), 1 for a failure during the run, 130 on Ctrl-C
  (``itd-pin: interrupted``), 143 on SIGTERM; an :class:`~itd_pin.exceptions.InvalidInputError`
  about a library argument is restated about the flag that set it
  (:func:`~itd_pin.cli._common.in_cli_words`); a failed run prints its error line alone, a
  run that succeeds its warnings after its output, each once (``itd-pin: warning: ...``);
* input files (``--robot``, ``--base-csv``, ``--data``) are checked before they are read
  (:func:`itd_pin._io.check_input_path`: a regular file, at most 100 MB), and what a C++
  parser writes to stderr while a robot file loads is captured into that one line;
* output files: declare each with :func:`~itd_pin.cli._common.output_option` instead of
  ``add_argument``; ``main`` checks every declared path *before* the command runs (parent
  creatable and writable, not a folder or device, a plot extension matplotlib can write;
  :func:`itd_pin._io.check_output_path`) and runs the command inside an
  :class:`itd_pin._io.OutputSet`, so that everything written with ``itd_pin._io.write_*_atomic``
  / ``itd_pin.plots.save_figure_atomic`` appears together at the end or not at all (an error or
  Ctrl-C leaves no file and no folder the run created);
* sweeps (reproduce, fidelity, estimation-study, bode's map and delay study) report each
  finished case with the time elapsed and an estimate of the time left: a bar on a
  terminal (stderr), else one plain line a second at most on stdout (a log; stderr keeps
  the one error line);
* ``-`` as a path writes that document to stdout (``allow_stdout=True``); the command's own
  messages then go to stderr;
* negative numbers are values (``--amplitude -1e-3``); :func:`~itd_pin.cli._common.number`
  builds ``type=`` functions whose messages name the flag, the value and the valid range in
  plain numbers.

Adding a command: a module here with ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int`` (heavy imports inside ``run``: parsing must stay fast), listed in
:data:`COMMANDS`::

    NAME = "bode"
    HELP = "linearised disturbance transfer over frequency (Bode)"

    def add_arguments(p):
        p.add_argument("--points", type=number(int, lo=2), default=200, help="...")
        output_option(p, "--json", "json", "write the response as JSON", allow_stdout=True)
        output_option(p, "--plot", "plot", "write the figure (PNG, PDF, SVG)")

    def run(args):
        ...
        return 0
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys

from itd_pin.cli import (
    bode,
    calibrate,
    design,
    estimation_study,
    fidelity,
    identify,
    reproduce,
    simulate,
    summary,
    urdf,
)
from itd_pin.cli._common import (
    OneCommand,
    Parser,
    fail,
    negative_values,
    on_sigterm,
    run_command,
)

__all__ = ["COMMANDS", "build_parser", "main", "parse_args", "run_command"]

COMMANDS = (summary, simulate, reproduce, fidelity, identify, estimation_study, calibrate, bode,
            urdf, design)  # fmt: skip
"""The commands' modules, in the order ``itd-pin --help`` lists them."""


def build_parser(command: str | None = None) -> Parser:
    """The argument parser (exposed for documentation and tests); with ``command``, only that
    subcommand's arguments are built (the others by name and help: what parsing a command
    line that starts with ``command`` needs)."""
    from itd_pin import __version__

    parser = Parser(
        prog="itd-pin",
        description="Dynamics and control of hand-held parallel robots (ITD II), on Pinocchio.",
    )
    parser.add_argument("--version", action="version", version=f"itd-pin {__version__}")
    sub = parser.add_subparsers(dest="command", action=OneCommand)
    sub.built = command
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.NAME, help=cmd.HELP)
        if p is not None:
            cmd.add_arguments(p)
            p.set_defaults(func=cmd.run)
    return parser


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The parsed command line (no command: ``summary``).

    Raises:
        SystemExit: ``--help`` / ``--version`` (0) or a bad argument (2, one line printed).
    """
    argv = negative_values(argv)
    command = argv[0] if argv and not argv[0].startswith("-") else None
    parser = build_parser(command)
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(negative_values(["summary", *argv]))
    return args


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``itd-pin``; returns the exit status (see the module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parse_args(argv)
    except SystemExit as exc:  # --help, --version, argparse errors (already printed)
        return exc.code if isinstance(exc.code, int) else 2
    except KeyboardInterrupt:
        fail("interrupted")
        return 130
    previous = None
    with contextlib.suppress(ValueError):  # not in the main thread: leave SIGTERM alone
        previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        return run_command(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
