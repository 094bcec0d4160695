"""What every command shares: the parser, the error handling and the output set.

* :class:`Parser`: argparse with one-line errors (``itd-pin: error: ...``, exit status 2);
  :class:`OneCommand` builds only the parsed command's arguments (the others by name and help);
* :func:`number`: ``type=`` functions whose messages name the flag, the value and the valid
  range in plain numbers; :func:`negative_values`: ``--amplitude -1e-3`` is a value;
* :func:`output_option`: declare an output path, checked before the command runs;
* :func:`run_command`: runs a parsed command inside an :class:`itd_pin._io.OutputSet` and turns
  every failure into one line and an exit status (2 bad arguments, 1 failed run, 130 Ctrl-C,
  143 SIGTERM).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sys
import tempfile
import warnings

from itd_pin._io import OutputSet
from itd_pin._validation import plain
from itd_pin.exceptions import (
    InvalidInputError,
    InvalidParameterError,
    ItdError,
    OutputPathError,
    RecordingError,
)

#: Errors that mean the arguments were wrong (exit status 2); any other error is a failed run (1).
BAD_ARGUMENT = (InvalidInputError, InvalidParameterError, OutputPathError, RecordingError)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``itd-pin: error: ...``, exit status 2); a help text may
    be a callable (called when the help is printed)."""

    def format_help(self) -> str:
        """The help; a callable help text is called now (a text read from the registries,
        e.g. what every robot offers, then costs nothing when the command only runs)."""
        for action in self._actions:
            if callable(action.help):
                action.help = action.help()
        return super().format_help()

    def error(self, message: str):
        self.exit(2, f"itd-pin: error: {one_line(message)} (see: {self.prog} --help)\n")


class _Unbuilt:
    """A subcommand's parser that is not built (see :class:`OneCommand`): it only holds the
    command's name in the parser's choices."""


class OneCommand(argparse._SubParsersAction):
    """Subcommands of which only ``built`` (when set) gets its full parser: the others are
    registered by name and help alone (so usage, help and an unknown command's error list
    them all), their arguments not built (one command line parses one command; building
    every parser costs milliseconds per call)."""

    built: str | None = None

    def add_parser(self, name, **kwargs) -> argparse.ArgumentParser | None:
        """The command's parser, or ``None`` when it is not the one to build."""
        if self.built is None or name == self.built:
            return super().add_parser(name, **kwargs)
        if "help" in kwargs:
            self._choices_actions.append(self._ChoicesPseudoAction(name, (), kwargs["help"]))
        self._name_parser_map[name] = _Unbuilt()
        return None


def number(kind=float, lo=None, hi=None, lo_open=False, hi_open=False, unit=""):
    """An argparse ``type`` for a finite number in a range; its error says the range in plain
    numbers (argparse prefixes the flag: ``argument --frequency: must be > 0 [Hz], got 0``).

    Args:
        kind: ``float`` or ``int``.
        lo, hi: Bounds (``None``: unbounded).
        lo_open, hi_open: Whether the bound itself is excluded.
        unit: Unit text shown with the range (``"Hz"``).
    """
    u = f" {unit}" if unit else ""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if kind is float and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
        parts = []
        if lo is not None:
            parts.append(f"{'>' if lo_open else '>='} {plain(lo)}{u}")
        if hi is not None:
            parts.append(f"{'<' if hi_open else '<='} {plain(hi)}{u}")
        bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
        bad_hi = hi is not None and (value >= hi if hi_open else value > hi)
        if bad_lo or bad_hi:
            raise argparse.ArgumentTypeError(f"must be {' and '.join(parts)}, got {text}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in some messages
    return parse


SEED = number(int, lo=0)
"""The ``type`` of every ``--seed``."""


def output_option(
    p: argparse.ArgumentParser,
    flag: str,
    kind: str,
    help: str,
    default: str | None = None,
    allow_stdout: bool = False,
    metavar: str | None = None,
) -> None:
    """Declare an output path option; :func:`run_command` checks it before the command runs.

    Args:
        p: The sub-command's parser.
        flag: The option (``"--json"``).
        kind: ``"json"``, ``"text"``, ``"file"``, ``"plot"`` or ``"dir"``
            (see :func:`itd_pin._io.check_output_path`).
        help: Help text (``"; '-' for stdout"`` is added when ``allow_stdout``).
        default: Default path (``None``: no output unless given).
        allow_stdout: Whether ``-`` writes the document to standard output.
        metavar: Shown in the help (default ``PATH``, ``DIR`` for folders).
    """
    action = p.add_argument(
        flag,
        default=default,
        metavar=metavar or ("DIR" if kind == "dir" else "PATH"),
        help=help + ("; '-' for stdout" if allow_stdout else ""),
    )
    outputs = p.get_default("_outputs")
    if outputs is None:
        outputs = []
        p.set_defaults(_outputs=outputs)
    outputs.append((flag, action.dest, kind, allow_stdout))


# a negative number is a value, also in exponent notation (argparse takes "-1e-3" for an option)
_NEGATIVE = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def negative_values(argv: list[str]) -> list[str]:
    """``--flag -1e-3`` -> ``--flag=-1e-3`` (no itd-pin option looks like a number)."""
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        if _NEGATIVE.match(tok) and prev.startswith("--") and "=" not in prev and prev != "--":
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out


class Terminated(BaseException):
    """SIGTERM, handled like Ctrl-C."""


def on_sigterm(signum, frame):
    """The SIGTERM handler: :class:`Terminated` unwinds the run like Ctrl-C."""
    raise Terminated


def fail(message: str) -> None:
    """Print ``itd-pin: message`` on stderr (after what the command printed)."""
    sys.stdout.flush()
    print(f"itd-pin: {message}", file=sys.stderr, flush=True)


def one_line(text) -> str:
    """``text`` on one line: runs of white space joined, other control characters escaped
    (a user's token may hold any character)."""
    text = " ".join(str(text).split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def check_finite(values: object, what: str) -> None:
    """Never print a NaN or an infinity as a result: any non-finite number in ``values``
    (numbers, arrays, dicts and lists of them) fails the run (exit status 1), naming
    ``what``.

    Raises:
        ItdError: A number in ``values`` is NaN or infinite.
    """
    stack = [values]
    while stack:
        value = stack.pop()
        if isinstance(value, dict):
            stack.extend(value.values())
        elif isinstance(value, (list, tuple)):
            stack.extend(value)
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise ItdError(f"{what} is not finite ({value}): a numerical failure")
        elif hasattr(value, "dtype") and getattr(value.dtype, "kind", "") in "fc":
            if not all(math.isfinite(abs(x)) for x in value.ravel().tolist()):
                raise ItdError(f"{what} is not finite: a numerical failure")


def wrote(path) -> None:
    """Say where an output went (nothing for ``-``: the document itself is the output)."""
    if os.fspath(path) != "-":
        print(f"wrote {path}")


def run_command(args: argparse.Namespace) -> int:
    """Check the outputs of ``args``, run its command, commit or roll back; the exit status.

    The warnings of the run (each once) are printed when it ends, one line each, after what
    it printed; a run that fails prints its error line alone (exactly one stderr line)."""
    real_stdout = sys.stdout
    outputs = OutputSet(stdout=real_stdout)
    held: list[str] = []

    def hold(message, category, filename, lineno, file=None, line=None) -> None:
        text = f"itd-pin: warning: {one_line(message)}"
        if text not in held:
            held.append(text)

    with warnings.catch_warnings():
        warnings.showwarning = hold
        status, failed = _run(args, outputs, real_stdout)
    if not failed:
        for text in held:
            print(text, file=sys.stderr, flush=True)
    return status


@contextlib.contextmanager
def native_stderr():
    """Capture what C and C++ code writes to file descriptor 2 (urdfdom's ``Error: ...``
    lines, which bypass ``sys.stderr``) while the block runs; yields a list that holds the
    captured lines once the block ends (the CLI folds them into its one line)."""
    lines: list[str] = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2: nothing to capture
        yield lines
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read(1 << 16).decode("utf-8", "replace")
            lines.extend(line.strip() for line in text.splitlines() if line.strip())


def in_cli_words(exc: ItdError, args: argparse.Namespace) -> ItdError:
    """An :class:`InvalidInputError` about a library argument, restated about the CLI flag
    that set it (the command's ``_argument_flags``: ``"argument.aspect"`` for the error's
    :attr:`~itd_pin.exceptions.InvalidInputError.aspect`, else ``"argument"``; else the
    option of the same name); the
    message's ``argument=`` mentions of such arguments become their flags too (``pass tool=
    and task_axes=`` -> ``pass --tool-frame and --task-axes``)."""
    if not isinstance(exc, InvalidInputError) or exc.argument.startswith("-"):
        return exc
    flags = getattr(args, "_argument_flags", None) or {}

    def flag_of(argument: str) -> str | None:
        if argument in flags:
            return flags[argument]
        return "--" + argument.replace("_", "-") if argument in vars(args) else None

    aspect = getattr(exc, "aspect", None)
    flag = flags.get(f"{exc.argument}.{aspect}") if aspect else None
    flag = flag or flag_of(exc.argument)
    if flag is None:
        return exc
    message = re.sub(
        r"\b([a-z_]+)=(?=[\s,.;:)]|$)",
        lambda m: flag_of(m.group(1)) or m.group(0),
        exc.message,
    )
    return InvalidInputError(flag, message)


def _progress():
    """Every sweep of the command reports its cases with an estimate of the time left
    (:func:`itd_pin.experiments.executor.show_progress`: a bar on a terminal, plain lines
    on stdout for a log); imported when a command runs (parsing stays light)."""
    from itd_pin.experiments.executor import show_progress

    return show_progress()


def _run(args: argparse.Namespace, outputs: OutputSet, real_stdout) -> tuple[int, bool]:
    """``(exit status, whether the run failed with an error line)``."""
    declared = getattr(args, "_outputs", ())
    try:
        for flag, dest, kind, allow_stdout in declared:
            outputs.expect(flag, getattr(args, dest, None), kind, allow_stdout)
        to_stdout = sum(getattr(args, dest, None) == "-" for _, dest, _, _ in declared)
        if to_stdout > 1:
            raise OutputPathError("-", "-", "only one document can go to standard output")
        with contextlib.redirect_stdout(sys.stderr) if to_stdout else contextlib.nullcontext():
            with outputs, _progress():
                status = args.func(args)
            real_stdout.flush()
        return status, False
    except KeyboardInterrupt:
        fail("interrupted")
        return 130, True
    except Terminated:
        fail("terminated")
        return 143, True
    except ItdError as exc:
        exc = in_cli_words(exc, args)
        fail(f"error: {one_line(exc)}")
        return 2 if isinstance(exc, BAD_ARGUMENT) else 1, True
    except BrokenPipeError:  # `itd-pin ... | head`: not an error of ours
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # keeps the interpreter exit quiet
        return 1, True
    except OSError as exc:
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        fail(f"error:{where}: {one_line(exc.strerror or exc)}")
        return 1, True
    except Exception as exc:  # a bug: still one line; the traceback on request
        if os.environ.get("ITD_PIN_TRACEBACK"):
            raise
        fail(
            f"internal error: {type(exc).__name__}: {one_line(exc)} (a bug; rerun with "
            "ITD_PIN_TRACEBACK=1 for the traceback and please report it)"
        )
        return 1, True
