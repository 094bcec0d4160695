"""The ``itd-pin`` command line.

Every command gets the same handling from :func:`main` (no per-command code needed):

* errors: one line ``itd-pin: error: ...`` on stderr, never a traceback; exit status 2 for bad
  arguments (argparse errors, :data:`BAD_ARGUMENT` errors: invalid input, parameters or output
  paths), 1 for a failure during the run, 130 on Ctrl-C (``itd-pin: interrupted``), 143 on
  SIGTERM;
* output files: declare each with :func:`_output_option` instead of ``add_argument``; ``main``
  checks every declared path *before* the command runs (parent creatable and writable, not a
  folder or device, a plot extension matplotlib can write; :func:`itd_pin._io.check_output_path`)
  and runs the command inside an :class:`itd_pin._io.OutputSet`, so that everything written with
  ``itd_pin._io.write_*_atomic`` / ``itd_pin.plots.save_figure_atomic`` appears together at the
  end or not at all (an error or Ctrl-C leaves no file and no folder the run created);
* ``-`` as a path writes that document to stdout (``allow_stdout=True``); the command's own
  messages then go to stderr;
* negative numbers are values (``--amplitude -1e-3``); :func:`_number` builds ``type=``
  functions whose messages name the flag, the value and the valid range in plain numbers.

Adding a command::

    p = sub.add_parser("bode", help="...")
    p.add_argument("--points", type=_number(int, lo=2), default=200, help="...")
    _output_option(p, "--json", "json", "write the response as JSON", allow_stdout=True)
    _output_option(p, "--plot", "plot", "write the figure (PNG, PDF, SVG)")
    p.set_defaults(func=_cmd_bode)
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import signal
import sys
import warnings

from itd_pin._io import OutputSet, write_json_atomic, write_text_atomic
from itd_pin._validation import plain as _plain
from itd_pin.exceptions import (
    InvalidInputError,
    InvalidParameterError,
    ItdError,
    OutputPathError,
    RecordingError,
)

#: Errors that mean the arguments were wrong (exit status 2); any other error is a failed run (1).
BAD_ARGUMENT = (InvalidInputError, InvalidParameterError, OutputPathError, RecordingError)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``itd-pin: error: ...``, exit status 2)."""

    def error(self, message: str):
        self.exit(2, f"itd-pin: error: {_one_line(message)} (see: {self.prog} --help)\n")


class _Unbuilt:
    """A subcommand's parser that is not built: every call on it does nothing (see
    :class:`_OneCommand`)."""

    def __getattr__(self, _name):
        return lambda *args, **kwargs: self


class _OneCommand(argparse._SubParsersAction):
    """Subcommands of which only ``built`` (when set) gets its full parser: the others are
    registered by name and help alone (so usage, help and an unknown command's error list
    them all), their arguments not built (one command line parses one command; building
    every parser costs milliseconds per call)."""

    built: str | None = None

    def add_parser(self, name, **kwargs):
        if self.built is None or name == self.built:
            return super().add_parser(name, **kwargs)
        if "help" in kwargs:
            self._choices_actions.append(self._ChoicesPseudoAction(name, (), kwargs["help"]))
        self._name_parser_map[name] = _Unbuilt()
        return _Unbuilt()


def _number(kind=float, lo=None, hi=None, lo_open=False, hi_open=False, unit=""):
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
            parts.append(f"{'>' if lo_open else '>='} {_plain(lo)}{u}")
        if hi is not None:
            parts.append(f"{'<' if hi_open else '<='} {_plain(hi)}{u}")
        bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
        bad_hi = hi is not None and (value >= hi if hi_open else value > hi)
        if bad_lo or bad_hi:
            raise argparse.ArgumentTypeError(f"must be {' and '.join(parts)}, got {text}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in some messages
    return parse


def _output_option(
    p: argparse.ArgumentParser,
    flag: str,
    kind: str,
    help: str,
    default: str | None = None,
    allow_stdout: bool = False,
    metavar: str | None = None,
) -> None:
    """Declare an output path option; :func:`main` checks it before the command runs.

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


def _negative_values(argv: list[str]) -> list[str]:
    """``--flag -1e-3`` -> ``--flag=-1e-3`` (no itd-pin option looks like a number)."""
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        if _NEGATIVE.match(tok) and prev.startswith("--") and "=" not in prev and prev != "--":
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out


class _Terminated(BaseException):
    """SIGTERM, handled like Ctrl-C."""


def _on_sigterm(signum, frame):
    raise _Terminated


def _fail(message: str) -> None:
    sys.stdout.flush()
    print(f"itd-pin: {message}", file=sys.stderr, flush=True)


def _one_line(text) -> str:
    """``text`` on one line: runs of white space joined, other control characters escaped
    (a user's token may hold any character)."""
    text = " ".join(str(text).split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def run_command(args: argparse.Namespace) -> int:
    """Check the outputs of ``args``, run its command, commit or roll back; the exit status."""
    real_stdout = sys.stdout
    outputs = OutputSet(stdout=real_stdout)
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _run(args, outputs, real_stdout)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"itd-pin: warning: {_one_line(message)}", file=sys.stderr, flush=True)


def _in_cli_words(exc: ItdError, args: argparse.Namespace) -> ItdError:
    """An :class:`InvalidInputError` about a library argument, restated about the CLI flag
    that set it (the command's ``_argument_flags``, else the option of the same name)."""
    if not isinstance(exc, InvalidInputError) or exc.argument.startswith("-"):
        return exc
    flags = getattr(args, "_argument_flags", None) or {}
    flag = flags.get(exc.argument)
    if flag is None and exc.argument in vars(args):
        flag = "--" + exc.argument.replace("_", "-")
    return InvalidInputError(flag, exc.message) if flag else exc


def _run(args: argparse.Namespace, outputs: OutputSet, real_stdout) -> int:
    declared = getattr(args, "_outputs", ())
    try:
        for flag, dest, kind, allow_stdout in declared:
            outputs.expect(flag, getattr(args, dest, None), kind, allow_stdout)
        to_stdout = sum(getattr(args, dest, None) == "-" for _, dest, _, _ in declared)
        if to_stdout > 1:
            raise OutputPathError("-", "-", "only one document can go to standard output")
        with contextlib.redirect_stdout(sys.stderr) if to_stdout else contextlib.nullcontext():
            with outputs:
                status = args.func(args)
            real_stdout.flush()
        return status
    except KeyboardInterrupt:
        _fail("interrupted")
        return 130
    except _Terminated:
        _fail("terminated")
        return 143
    except ItdError as exc:
        exc = _in_cli_words(exc, args)
        _fail(f"error: {_one_line(exc)}")
        return 2 if isinstance(exc, BAD_ARGUMENT) else 1
    except BrokenPipeError:  # `itd-pin ... | head`: not an error of ours
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # keeps the interpreter exit quiet
        return 1
    except OSError as exc:
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        _fail(f"error:{where}: {_one_line(exc.strerror or exc)}")
        return 1
    except Exception as exc:  # a bug: still one line; the traceback on request
        if os.environ.get("ITD_PIN_TRACEBACK"):
            raise
        _fail(
            f"internal error: {type(exc).__name__}: {_one_line(exc)} (a bug; rerun with "
            "ITD_PIN_TRACEBACK=1 for the traceback and please report it)"
        )
        return 1


def _wrote(path) -> None:
    """Say where an output went (nothing for ``-``: the document itself is the output)."""
    if os.fspath(path) != "-":
        print(f"wrote {path}")


DASK_TIMEOUT_S = 5.0


def _dask_client(address: str):
    """A ``dask.distributed.Client`` on ``address``, or a one-line error within
    :data:`DASK_TIMEOUT_S` when no scheduler answers there."""
    import logging

    try:
        from dask.distributed import Client
    except ImportError:
        raise InvalidInputError(
            "--dask-scheduler", "needs Dask: pip install 'itd-pin[dask]'"
        ) from None
    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.client", "tornado")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:  # its own retries log tracebacks; the one line below says it all
        lg.setLevel(logging.CRITICAL)
    try:
        return Client(address, timeout=DASK_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InvalidInputError(
            "--dask-scheduler",
            f"no Dask scheduler answered at {address} within {DASK_TIMEOUT_S:g} s "
            f"({_one_line(exc) or type(exc).__name__}); start one (`dask scheduler`) and give "
            "its address, or drop --dask-scheduler to use the local process pool",
        ) from None
    finally:
        for lg, level in zip(quiet, levels, strict=True):
            lg.setLevel(level)


ROBOTS = ("itd2", "gough-stewart", "delta", "five-bar")
"""Robots known by name to ``--robot`` (any other value is a path)."""


def _robot_chain(args: argparse.Namespace):
    """The :class:`~itd_pin.ClosedChain` named or pointed to by ``--robot`` (not itd2)."""
    from pathlib import Path

    from itd_pin.model.chain import ClosedChain

    if args.robot in ROBOTS:
        return ClosedChain.example(args.robot)
    path = Path(args.robot)
    if not path.exists():
        raise InvalidInputError(
            "--robot",
            f"{args.robot!r} is neither one of {', '.join(ROBOTS)} nor an existing URDF, "
            "MJCF file or extended-URDF folder",
        )
    axes = args.task_axes.split(",") if args.task_axes else None
    actuated = args.actuated.split(",") if args.actuated else None
    return ClosedChain.load(path, actuated, args.root, tool=args.tool_frame or None, task_axes=axes)


def _no_path_options(args: argparse.Namespace) -> None:
    """Refuse the options that describe a robot file when the robot is the ITD II."""
    for dest, flag in (
        ("actuated", "--actuated"),
        ("tool_frame", "--tool-frame"),
        ("task_axes", "--task-axes"),
    ):
        if getattr(args, dest, None):
            raise InvalidInputError(flag, "describes a robot file: give --robot PATH")
    if getattr(args, "root", "fixed") != "fixed":
        raise InvalidInputError("--root", "describes a robot file: give --robot PATH")


def _robot_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot",
        default="itd2",
        help=f"{', '.join(ROBOTS)}, or PATH: a URDF with <loop>s, an extended-URDF folder "
        "(robot.urdf + robot.yaml) or an MJCF file",
    )
    p.add_argument(
        "--actuated", help="comma-separated actuated joints (PATH; default: the file's motors)"
    )
    p.add_argument("--root", choices=("fixed", "free"), default="fixed", help="PATH's root")
    p.add_argument("--tool-frame", help="PATH's tool frame (for IK and the loop)")
    p.add_argument("--task-axes", help="PATH's controlled tool axes, e.g. x,z (x y z rx ry rz)")


def _cmd_summary(args: argparse.Namespace) -> int:
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.summary import format_summary, robot_summary

    if args.robot != "itd2":
        from itd_pin.chain_summary import chain_summary, format_chain_summary

        chain = _robot_chain(args)
        n = 200 if args.samples is None else args.samples
        summary = chain_summary(chain, n_samples=n, seed=args.seed)
        print(format_chain_summary(summary))
        if args.json:
            _wrote(write_json_atomic(args.json, summary))
        return 0 if summary.get("workspace", {"ok": True})["ok"] else 1
    _no_path_options(args)
    n = 1000 if args.samples is None else args.samples
    summary = robot_summary(Robot.itd2(), n_interior=n, seed=args.seed)
    print(format_summary(summary))
    if args.json:
        _wrote(write_json_atomic(args.json, summary))
    return 0 if summary["workspace"]["ok"] else 1


def _cmd_urdf(args: argparse.Namespace) -> int:
    from itd_pin.robots.itd2.robot import Robot

    text = Robot.itd2().urdf_string(args.strut_model)
    if args.out:
        _wrote(write_text_atomic(args.out, text))
    else:
        sys.stdout.write(text)
    return 0


def _stimulus(args):
    from itd_pin import motion

    if args.stimulus == "sine":
        return motion.sine(args.axis, args.amplitude, args.frequency)
    if args.stimulus == "tremor":
        return motion.tremor(seed=args.seed)
    if args.stimulus == "tremor+drift":
        return motion.tremor(seed=args.seed) + motion.drift(seed=args.seed + 1)
    if args.stimulus == "csv":
        if not args.base_csv:
            raise InvalidInputError("--base-csv", "--stimulus csv needs --base-csv PATH")
        return motion.RecordedMotion.from_csv(args.base_csv)
    return motion.StaticPose()


def _simulate_robot(args: argparse.Namespace):
    """``(robot, hand_held, home)`` of ``simulate --robot``: the ITD II (its closed forms),
    or any chain (Pinocchio feed-forward); ``home`` is the tool's pose in the root."""
    if args.robot == "itd2":
        from itd_pin.robots.itd2.robot import Robot

        _no_path_options(args)
        robot = Robot.itd2()
        return robot, True, robot.params.tool_home_in_base
    chain = _robot_chain(args)
    if chain.tool_frame is None or not chain.task_axes:
        raise InvalidInputError("--tool-frame", "name the robot's tool frame (and --task-axes)")
    for dest, (flag, default) in _ITD_ONLY.items():
        if getattr(args, dest, default) != default:
            raise InvalidInputError(
                flag, f"applies to --robot itd2 only (got --robot {args.robot})"
            )
    hand_held = chain.root == "free"
    if not hand_held:
        for dest, (flag, default) in _HAND_HELD_ONLY.items():
            if getattr(args, dest, default) != default:
                raise InvalidInputError(
                    flag, f"{args.robot} has a fixed base: it has no base sensing"
                )
    # the tool at the reference assembly (root at the origin): its uncontrolled components
    # (a five-bar's orientation) are the mechanism's own, not an error
    return chain, hand_held, chain.tool_pose(chain.q_reference)


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from itd_pin import motion
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    robot, hand_held, home = _simulate_robot(args)
    itd = args.robot == "itd2"
    if args.stimulus is None:
        args.stimulus = "sine" if hand_held else "none"
    if not hand_held and args.stimulus != "none":
        raise InvalidInputError(
            "--stimulus", f"{args.robot} has a fixed base: the hand cannot move it (use none)"
        )
    if args.ff is None:
        args.ff = "closed_form" if itd else "pinocchio"
    if not itd and args.ff not in ("none", "pinocchio"):
        raise InvalidInputError(
            "--ff", f"--robot {args.robot} takes none or pinocchio, got {args.ff!r}"
        )
    # library argument -> the flag that set it, for error messages in the CLI's words
    args._argument_flags = {
        "amplitudes": "--amplitude",
        "frequencies": "--frequency",
        "base": "--amplitude" if args.stimulus == "sine" else "--stimulus",
        "tool": "--tool",
        "step": "--plant-step",
        "method": "--integrator",
        "feedforward": "--ff",
        "path": "--base-csv",
        "settle": "--duration",
        "t": "--duration",
    }
    nyquist = 0.5 / ControllerConfig().sample_time
    if args.stimulus == "sine" and args.frequency >= nyquist:
        raise InvalidInputError(
            "--frequency",
            f"{_plain(args.frequency)} Hz lies at or beyond the controller's Nyquist frequency "
            f"{nyquist:g} Hz (1 kHz sampling): use --frequency below {nyquist:g}",
        )
    base = _stimulus(args) if hand_held else None
    start = getattr(base, "center", np.eye(4)) @ home
    tool = (
        motion.CirclePath(start, radius=args.radius, speed=args.speed)
        if args.tool == "circle"
        else motion.StaticPose(start)
    )
    controller = ControllerConfig(
        omega=args.omega,
        feedforward=args.ff,
        gravity_compensation=not args.no_gravity_compensation,
        ff_lead=args.ff_lead,
        delay_compensation=args.delay_compensation,
    )
    base_sensor = BaseSensor.paper(args.delay) if args.noise == "paper" else BaseSensor(args.delay)
    sensors = Sensors(_base_sensing(args, base_sensor)) if hand_held else None
    plant = PlantConfig(strut_model=args.plant_struts, step=args.plant_step, method=args.integrator)
    result = _with_flag_names(
        simulate,
        robot,
        base,
        tool,
        controller,
        sensors,
        plant,
        args.duration,
        seed=args.seed,
        saturate=args.saturate,
    )
    _print_simulation(args, result, itd)
    if args.json:
        _wrote(write_json_atomic(args.json, {**result.metrics(), "settings": result.settings}))
    if args.plot:
        from itd_pin.plots import plot_simulation

        _wrote(plot_simulation(result, args.plot))
    if args.npz:
        _wrote(result.save_npz(args.npz))
    if args.csv:
        _wrote(result.save_csv(args.csv))
    return 0


def _print_simulation(args: argparse.Namespace, result, itd: bool) -> None:
    """The run's summary: settings, transfer factor, tool error, actuators vs limits."""
    import numpy as np

    metrics = result.metrics()
    transfer = metrics["transfer"]
    sensing = (
        f"delay {args.delay * 1e3:g} ms"
        if args.base_sensing == "measured"
        else f"base sensing {args.base_sensing}"
    )
    head = f"feed-forward {args.ff}, Ω = {args.omega:g} 1/s"
    if not itd:
        head = f"{args.robot}: {head}"
    if result.settings["base_sensing"] is not None:
        head += f", {sensing}"
    print(head + f", {args.duration:g} s simulated")
    if result.settings["stimulus"]:
        axis = result.settings["stimulus"]["axis"]
        factor = transfer[axis]
        print(f"transfer factor on {axis}: {factor:.4g} ({20 * np.log10(factor):.1f} dB)")
    line = (
        f"tool position error: rms {metrics['rms_m'] * 1e3:.4g} mm, "
        f"max {metrics['max_m'] * 1e3:.4g} mm"
    )
    if metrics["rms_rad"] is not None:
        line += f"; orientation rms {np.degrees(metrics['rms_rad']):.4g} deg"
    if not itd:
        line += (
            f" ({' '.join(result.task_axes)} controlled); closures <= "
            f"{metrics['max_closure_residual_m']:.1e} m"
        )
    print(line)
    if "circle" in metrics:
        c = metrics["circle"]
        print(
            f"circle: mean radial error {c['mean_m'] * 1e3:.4g} mm, std {c['std_m'] * 1e3:.4g} mm"
        )
    units = result.settings.get("actuator_units")
    print(_limits_line(metrics["limits"], result.saturated_fraction(), units))


_ITD_ONLY = {  # options only the ITD II has (its strut models): (flag, default)
    "plant_struts": ("--plant-struts", "distributed"),
}
_HAND_HELD_ONLY = {  # options of the base sensing, refused for a fixed root: (flag, default)
    "noise": ("--noise", "none"),
    "base_sensing": ("--base-sensing", "measured"),
}


def _limits_line(lim: dict, saturated: float, units: dict | None = None) -> str:
    """One line: the actuators against their limits (``units``: a chain's
    ``settings["actuator_units"]``; default the ITD II's N, m/s, m)."""
    import numpy as np

    from itd_pin.simulation.loop import format_limit

    units = units or {"force": "N", "speed": "m/s", "position": "m"}
    f_unit, v_unit = units["force"], units["speed"]
    margin = lim["stroke_margin_m"]
    if margin is None:
        stroke = "no stroke limit"
    elif units["position"] == "rad":
        stroke = f"stroke margin {np.degrees(margin):.3g} deg"
    else:
        stroke = f"stroke margin {margin * 1e3:.3g} mm"
    text = (
        f"actuators: peak force {lim['max_force_N']:.3g} {f_unit} "
        f"(limit {format_limit(lim['force_limit_N'], f_unit)}), "
        f"peak speed {lim['max_speed_m_s']:.3g} {v_unit} "
        f"(limit {format_limit(lim['speed_limit_m_s'], v_unit)}), " + stroke
    )
    if saturated:
        text += f"; force saturated in {saturated:.1%} of the samples"
    if lim["violated"]:
        text += f"; LIMIT EXCEEDED: {', '.join(lim['violated'])}"
    return text


_SENSING_FLAGS = {
    "tracker_rate": "--tracker-rate",
    "tracker_latency": "--tracker-latency",
    "tracker_position_noise": "--tracker-noise",
    "tracker_orientation_noise": "--tracker-orientation-noise",
    "tracker_dropout": "--tracker-dropout",
    "imu_rate": "--imu-rate",
    "imu": "--imu",
}
"""API argument names of the base sensing -> their command-line flags."""


def _with_flag_names(fn, *args, **kwargs):
    """Call ``fn``; a sensing error names the command-line flag instead of the argument."""
    try:
        return fn(*args, **kwargs)
    except InvalidInputError as exc:
        flag = _SENSING_FLAGS.get(exc.argument)
        if flag is None:
            raise
        message = str(exc).split(": ", 1)[1]
        raise InvalidInputError(flag, message) from None


def _base_sensing(args: argparse.Namespace, measured):
    """The ``--base-sensing`` choice with its sensor options."""
    from itd_pin.control.sensors import Imu, OpticalTracker
    from itd_pin.estimation import base_sensing

    def build():
        tracker = OpticalTracker(
            rate=args.tracker_rate,
            latency=args.tracker_latency,
            position_noise=args.tracker_noise,
            orientation_noise=args.tracker_orientation_noise,
            dropout=args.tracker_dropout,
        )
        imu = Imu.grade(args.imu, rate=args.imu_rate)
        return base_sensing(args.base_sensing, measured, imu, tracker)

    return _with_flag_names(build)


def _sensing_options(p: argparse.ArgumentParser) -> None:
    """``--base-sensing`` and the IMU / tracker options (docs/ESTIMATION.md)."""
    p.add_argument(
        "--base-sensing",
        choices=("ideal", "measured", "tracker", "estimator"),
        default="measured",
        help="base state for the controller: true (ideal), delayed true with --delay/--noise "
        "(measured, the default), optical tracker alone, or IMU + tracker Kalman filter",
    )
    p.add_argument(
        "--tracker-rate", type=_number(lo=1, unit="Hz"), default=100.0, help="[Hz] frame rate"
    )
    p.add_argument(
        "--tracker-latency",
        type=_number(lo=0, unit="s"),
        default=10e-3,
        help="[s] tracker latency (below the run's duration)",
    )
    p.add_argument(
        "--tracker-noise", type=_number(lo=0, unit="m"), default=0.05e-3, help="[m] position σ"
    )
    p.add_argument(
        "--tracker-orientation-noise",
        type=_number(lo=0, unit="rad"),
        default=0.5e-3,
        help="[rad] orientation σ",
    )
    p.add_argument(
        "--tracker-dropout",
        type=_number(lo=0, hi=1, hi_open=True),
        default=0.01,
        help="dropped-frame probability",
    )
    p.add_argument(
        "--imu", choices=("consumer", "tactical", "ideal"), default="tactical", help="IMU grade"
    )
    p.add_argument(
        "--imu-rate",
        type=_number(lo=0, lo_open=True, unit="Hz"),
        default=1000.0,
        help="[Hz] IMU sample rate (its period divides the controller sample)",
    )


def _run_study(run, args: argparse.Namespace) -> dict:
    """Run a long study (``reproduce`` or ``fidelity``) on the chosen executor."""
    if getattr(args, "dask_scheduler", None):
        executor = _dask_client(args.dask_scheduler)
    else:
        executor = "serial" if getattr(args, "serial", False) else "process"
    try:
        return run(
            args.out,
            quick=args.quick,
            executor=executor,
            json_path=args.json,
            report_path=args.report,
        )
    finally:
        if not isinstance(executor, str):
            executor.close()


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from itd_pin.experiments.report import load_results, reproduce, results_table

    if args.fit_timing:
        from itd_pin.experiments.timing_fit import fit_table, run_fit

        def fit(out, quick, executor, json_path, report_path):
            return run_fit(out, executor=executor, json_path=json_path)

        print(fit_table(_run_study(fit, args)))
        return 0
    compare = load_results(args.compare, "--compare") if args.compare else None
    fit_res = load_results(args.fit_results, "--fit-results") if args.fit_results else None

    def run(out, **kw):
        return reproduce(
            out,
            profile=args.profile,
            compare=compare,
            fit=fit_res,
            pivot_height=args.pivot_height,
            **kw,
        )

    print(results_table(_run_study(run, args), compare))
    if args.json:
        _wrote(args.json)
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from pathlib import Path

    from itd_pin.experiments import identification as ex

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
        report = ex.identify_csv(
            args.data, motor_constant=args.motor_constant, held_forces=args.held_forces
        )
        print(ex.summary(report))
    if args.plot:
        _wrote(ex.plot(report, args.plot))
    report.pop("_series", None)
    if args.json:
        _wrote(write_json_atomic(args.json, report))
    if text is not None:
        _wrote(write_text_atomic(args.report, ex.updated_doc(text, report)))
    return 0


def _cmd_fidelity(args: argparse.Namespace) -> int:
    from itd_pin.experiments import fidelity

    if args.robot == "itd2":
        _no_path_options(args)
        print(fidelity.table(_run_study(fidelity.run, args)))
        return 0
    from pathlib import Path

    from itd_pin.experiments import chain_fidelity

    chain = _robot_chain(args)  # refused before the run, in the CLI's words
    if chain.tool_frame is None or not chain.task_axes:
        raise InvalidInputError("--tool-frame", "name the robot's tool frame (and --task-axes)")
    spec = args.robot
    if args.robot not in ROBOTS:
        spec = {
            "path": str(Path(args.robot).resolve()),
            "actuated": args.actuated.split(",") if args.actuated else None,
            "root": args.root,
            "tool": args.tool_frame,
            "task_axes": args.task_axes.split(",") if args.task_axes else None,
        }

    def run(out, quick, executor, json_path, report_path):
        res = chain_fidelity.run(spec, out, quick=quick, executor=executor, json_path=json_path)
        if report_path:
            _wrote(write_text_atomic(report_path, fidelity.report(out, chain=res)))
        return res

    print(chain_fidelity.table(_run_study(run, args)))
    return 0


def _cmd_estimation_study(args: argparse.Namespace) -> int:
    from itd_pin.experiments import estimation

    print(estimation.table(_run_study(estimation.run, args)))
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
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
        _wrote(write_json_atomic(args.json, res))
    return 0


def _cmd_bode(args: argparse.Namespace) -> int:
    import numpy as np

    from itd_pin.control.controller import FEEDFORWARD_MODELS
    from itd_pin.experiments import frequency as study
    from itd_pin.motion import AXES
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.simulation.plant import PlantConfig

    axes = [a.strip() for a in args.axes.split(",") if a.strip()]
    ffs = [f.strip() for f in args.ff.split(",") if f.strip()]
    if not axes or any(a not in AXES for a in axes):
        raise InvalidInputError(
            "--axes", f"expected a comma list of {','.join(AXES)}, got {args.axes!r}"
        )
    if not ffs or any(f not in FEEDFORWARD_MODELS for f in ffs):
        raise InvalidInputError(
            "--ff", f"expected a comma list of {','.join(FEEDFORWARD_MODELS)}, got {args.ff!r}"
        )
    if args.fmax <= args.fmin:
        raise InvalidInputError(
            "--fmax", f"must be above --fmin ({args.fmin:g} Hz), got {args.fmax:g}"
        )
    delays = None
    if args.delays:
        try:
            delays = [float(d) for d in args.delays.split(",")]
        except ValueError:
            delays = [float("nan")]
        if any(not np.isfinite(d) or d < 0 for d in delays):
            raise InvalidInputError("--delays", f"expected delays >= 0 s, got {args.delays!r}")
    robot = Robot.itd2()
    plant = PlantConfig(strut_model=args.plant_struts)
    common = {
        "axes": axes,
        "feedforwards": ffs,
        "omega": args.omega,
        "point": args.point,
        "plant": plant,
    }
    freqs = np.geomspace(args.fmin, args.fmax, args.n)
    data = study.bode(robot, freqs, delay=args.delay, **common)
    worst = data["tremor_band"]["worst_transfer"]
    print(f"worst transfer over {study.TREMOR_BAND_HZ[0]:g}-{study.TREMOR_BAND_HZ[1]:g} Hz at the "
          f"{args.point} (Ω = {args.omega:g} 1/s, delay {args.delay * 1e3:g} ms):")  # fmt: skip
    for ff, per_axis in worst.items():
        cells = ", ".join(f"{a} {w['transfer']:.3g} ({w['db']:.1f} dB @ {w['frequency_hz']:.1f} Hz)"
                          for a, w in per_axis.items())  # fmt: skip
        print(f"  {'PD' if ff == 'none' else 'PD+FF ' + ff}: {cells}")
    if args.json:
        _wrote(write_json_atomic(args.json, data))
    if args.plot:
        _wrote(study.plot_bode(data, args.plot))
    if args.map_plot or args.map_json:
        wmap = study.workspace_map(robot, n=args.map_n, delay=args.delay, **common)
        for m in wmap["maps"]:
            print(f"workspace map, {m['controller']}: worst tremor-band transfer "
                  f"{m['min_transfer']:.3g}..{m['max_transfer']:.3g} over the grid")  # fmt: skip
        if args.map_json:
            _wrote(write_json_atomic(args.map_json, wmap))
        if args.map_plot:
            _wrote(study.plot_workspace_map(wmap, args.map_plot))
    if args.delay_study_plot or args.delay_study_json:
        kw = {} if delays is None else {"delays": delays}
        dstudy = study.delay_study(robot, **kw, **common)
        for c in dstudy["curves"]:
            att = ", ".join(f"{a:.1f}" for a in c["attenuation_db"])
            print(f"delay study, {c['controller']}: attenuation [dB] {att}")
        if args.delay_study_json:
            _wrote(write_json_atomic(args.delay_study_json, dstudy))
        if args.delay_study_plot:
            _wrote(study.plot_delay_study(dstudy, args.delay_study_plot))
    return 0


def _study_options(p: argparse.ArgumentParser, out: str, quick: str, report: str) -> None:
    """The options shared by the long studies (reproduce, fidelity)."""
    _output_option(p, "--out", "dir", "output folder (figures, results)", default=out)
    p.add_argument("--quick", action="store_true", help=quick)
    _output_option(p, "--json", "json", "also write the results JSON to PATH", allow_stdout=True)
    _output_option(p, "--report", "text", f"also write the generated {report}")
    p.add_argument("--dask-scheduler", metavar="ADDRESS", help="run the runs on a Dask cluster")
    p.add_argument("--serial", action="store_true", help="no process pool (debugging)")


_SEED = _number(int, lo=0)


def build_parser(command: str | None = None) -> _Parser:
    """The argument parser (exposed for documentation and tests); with ``command``, only that
    subcommand's arguments are built (the others by name and help: what parsing a command
    line that starts with ``command`` needs)."""
    from itd_pin import __version__

    parser = _Parser(
        prog="itd-pin",
        description="Dynamics and control of hand-held parallel robots (ITD II), on Pinocchio.",
    )
    parser.add_argument("--version", action="version", version=f"itd-pin {__version__}")
    sub = parser.add_subparsers(dest="command", action=_OneCommand)
    sub.built = command
    p = sub.add_parser("summary", help="summarise the default robot (the default command)")
    p.add_argument(
        "--samples",
        type=_number(int, lo=0),
        default=None,
        help="workspace samples (default 1000 interior poses; 200 IK poses for other robots)",
    )
    p.add_argument("--seed", type=_SEED, default=0, help="seed of the interior sample")
    _robot_options(p)
    _output_option(p, "--json", "json", "also write the summary as JSON", allow_stdout=True)
    p.set_defaults(func=_cmd_summary)
    p = sub.add_parser("simulate", help="run the closed loop and print the paper's metrics")
    p.add_argument(
        "--stimulus",
        choices=("sine", "tremor", "tremor+drift", "csv", "none"),
        default=None,
        help="hand motion of the base (default: sine; none for a fixed-base --robot)",
    )
    p.add_argument(
        "--axis",
        choices=("x", "y", "z", "rx", "ry", "rz"),
        default="x",
        help="axis of the sine (x, y, z: translation [m]; rx, ry, rz: rotation [rad])",
    )
    p.add_argument(
        "--amplitude", type=_number(), default=1e-3, help="[m] or [rad] (sine; may be negative)"
    )
    p.add_argument(
        "--frequency", type=_number(lo=0, lo_open=True, unit="Hz"), default=12.0, help="[Hz] (sine)"
    )
    p.add_argument(
        "--base-csv", help="recorded base motion (t,x,y,z,qx,qy,qz,qw) for --stimulus csv"
    )
    p.add_argument("--tool", choices=("hold", "circle"), default="hold", help="desired tool motion")
    p.add_argument(
        "--radius",
        type=_number(lo=0, lo_open=True, unit="m"),
        default=0.01,
        help="[m] circle radius",
    )
    p.add_argument(
        "--speed",
        type=_number(lo=0, lo_open=True, unit="m/s"),
        default=0.1,
        help="[m/s] circle feed speed",
    )
    p.add_argument(
        "--ff",
        default=None,
        help="feed-forward: none, closed_form (default), closed_form_no_velocity_terms, "
        "pinocchio_lumped, pinocchio_distributed; other robots: none, pinocchio (default)",
    )
    p.add_argument(
        "--omega",
        type=_number(lo=0, lo_open=True, unit="rad/s"),
        default=60.0,
        help="[rad/s] servo frequency",
    )
    p.add_argument(
        "--delay",
        type=_number(lo=0, unit="s"),
        default=1e-3,
        help="[s] base-sensor delay (a whole number of controller samples, shorter than the run)",
    )
    p.add_argument("--noise", choices=("none", "paper"), default="none", help="base-sensor noise")
    _sensing_options(p)
    p.add_argument(
        "--ff-lead", type=_number(unit="s"), default=0.0, help="[s] feed-forward lead (0: paper)"
    )
    p.add_argument(
        "--delay-compensation",
        type=_number(lo=0, unit="s"),
        default=0.0,
        help="[s] predict the base this far ahead (0: paper)",
    )
    p.add_argument(
        "--no-gravity-compensation", action="store_true", help="no gravity term in the servo"
    )
    p.add_argument(
        "--saturate",
        action="store_true",
        help="clip every actuator force at its limit (the ITD II's RobotParams, another "
        "robot's URDF effort), as real motors do; the error then shows the consequence",
    )
    p.add_argument(
        "--plant-struts",
        choices=("distributed", "lumped"),
        default="distributed",
        help="strut model of the simulated robot (the reproduction uses lumped: the "
        "controller's own model)",
    )
    p.add_argument(
        "--plant-step",
        type=_number(lo=0, lo_open=True, unit="s"),
        default=1e-3,
        help="[s] plant integration step (1 ms here: RK4 error ~1e-12 m, docs/PLANT.md; "
        "the library's PlantConfig default is 0.1 ms)",
    )
    p.add_argument(
        "--integrator",
        choices=("rk4", "rk3"),
        default="rk4",
        help="plant integrator (PlantConfig.method): rk4 (default; 2.9e-11 m off the 0.1 ms "
        "run at the defaults) or rk3 (3 constraintDynamics calls a step instead of 4, ~10%% "
        "faster; 6.2e-10 m; docs/CORE.md)",
    )
    p.add_argument(
        "--duration",
        type=_number(lo=0, lo_open=True, unit="s"),
        default=2.0,
        help="[s] simulated time",
    )
    p.add_argument("--seed", type=_SEED, default=0, help="seed of the sensor noise and tremor")
    _output_option(p, "--json", "json", "write the metrics as JSON", allow_stdout=True)
    _output_option(p, "--plot", "plot", "write the figure (PNG, PDF, SVG, ...)")
    _output_option(p, "--npz", "file", "write every time series (.npz)")
    _output_option(p, "--csv", "text", "write the main time series (CSV)", allow_stdout=True)
    _robot_options(p)
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("reproduce", help="run the paper's experiments (Figs. 4-9) and report")
    _study_options(p, "out/reproduce", "shorter runs, coarser sweeps (<= 60 s)", "REPRODUCTION.md")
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
        type=_number(float, lo=-0.5, hi=0.5, unit="m"),
        default=None,
        help="[m] Fig. 6: the rotation axis above the slider joints (default: the base origin)",
    )
    p.add_argument("--compare", metavar="PATH", help="the other profile's results.json (table)")
    p.add_argument("--fit-results", metavar="PATH", help="a --fit-timing fit.json (report)")
    p.set_defaults(func=_cmd_reproduce)
    p = sub.add_parser("fidelity", help="model-fidelity benchmark: feed-forward models x plants")
    _study_options(p, "out/fidelity", "reduced durations (<= 2 min)", "FIDELITY.md")
    _robot_options(p)
    p.set_defaults(func=_cmd_fidelity)
    p = sub.add_parser(
        "identify",
        help="identify dynamic parameters and friction from a recording (or a simulated one)",
    )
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
        type=_number(float, lo=0.0, lo_open=True),
        default=None,
        help="[N/A] for current columns i0..",
    )
    p.add_argument(
        "--held-forces",
        action="store_true",
        help="--data: the forces are commands held over each sample (zero-order hold)",
    )
    p.add_argument(
        "--perturb",
        type=_number(float, lo=0.0, hi=0.5),
        default=0.2,
        help="--simulate: relative mass and inertia error of the plant (seeded)",
    )
    p.add_argument(
        "--perturb-mode",
        choices=("uniform", "scale"),
        default="uniform",
        help="--simulate: 'uniform' seeded errors per body, or masses, inertias x (1 + perturb)",
    )
    p.add_argument(
        "--fig4",
        action="store_true",
        help="--simulate: also the Fig. 4 case on that plant with identified / true / nominal FF",
    )
    p.add_argument(
        "--friction",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="--simulate: actuator friction on the plant",
    )
    p.add_argument(
        "--duration",
        type=_number(float, lo=1.0),
        default=20.0,
        help="--simulate: [s] excitation recording",
    )
    p.add_argument(
        "--design-iterations",
        type=_number(int, lo=0),
        default=5,
        help="--simulate: optimiser iterations of the excitation designer",
    )
    p.add_argument(
        "--seed", type=_SEED, default=0, help="--simulate: seed (plant, excitation, noise)"
    )
    _output_option(p, "--json", "json", "write the report as JSON", allow_stdout=True)
    _output_option(
        p, "--plot", "plot", "measured vs predicted forces (held-out run / the recording)"
    )
    _output_option(p, "--report", "text", "update the results block of this IDENTIFICATION.md")
    p.set_defaults(func=_cmd_identify)
    p = sub.add_parser(
        "estimation-study",
        help="base sensing (ideal, measured, tracker, IMU + tracker estimator) vs disturbance",
    )
    _study_options(p, "out/estimation", "one latency, short runs (~1 min)", "ESTIMATION.md")
    p.set_defaults(func=_cmd_estimation_study)
    p = sub.add_parser("calibrate", help="the one calibration: slider mass against Fig. 4")
    p.add_argument(
        "--iterations",
        type=_number(int, lo=1),
        default=8,
        help="bisection steps of the slider-mass search (each one runs the Fig. 4 PD case)",
    )
    _output_option(p, "--json", "json", "also write the calibration as JSON", allow_stdout=True)
    p.set_defaults(func=_cmd_calibrate)
    p = sub.add_parser("bode", help="linearised disturbance transfer over frequency (Bode)")
    p.add_argument("--axes", default="x,y,z,rx,ry,rz", help="base axes, comma separated")
    p.add_argument("--ff", default="none,closed_form", help="controllers (feed-forward models)")
    p.add_argument("--delay", type=_number(lo=0, unit="s"), default=1e-3,
                   help="[s] base-sensor delay")  # fmt: skip
    p.add_argument("--omega", type=_number(lo=0, lo_open=True, unit="1/s"), default=60.0,
                   help="[rad/s] servo frequency")  # fmt: skip
    p.add_argument("--fmin", type=_number(lo=0, lo_open=True, unit="Hz"), default=0.1,
                   help="[Hz] lowest frequency")  # fmt: skip
    p.add_argument("--fmax", type=_number(lo=0, lo_open=True, hi=500, hi_open=True, unit="Hz"),
                   default=50.0, help="[Hz] highest frequency (below Nyquist, 500 Hz)")  # fmt: skip
    p.add_argument("--n", type=_number(int, lo=2), default=200, help="frequencies (log-spaced)")
    p.add_argument("--point", choices=("tool", "drill_tip"), default="tool")
    p.add_argument("--plant-struts", choices=("distributed", "lumped"), default="distributed")
    _output_option(p, "--plot", "plot", "write the Bode magnitude figure", metavar="PNG")
    _output_option(p, "--json", "json", "write the curves as JSON", allow_stdout=True)
    _output_option(p, "--map-plot", "plot", "workspace map: worst tremor-band transfer",
                   metavar="PNG")  # fmt: skip
    _output_option(p, "--map-json", "json", "workspace map as JSON")
    p.add_argument("--map-n", type=_number(int, lo=2), default=5,
                   help="workspace map: grid points per axis")  # fmt: skip
    _output_option(p, "--delay-study-plot", "plot", "delay study: attenuation vs delay",
                   metavar="PNG")  # fmt: skip
    _output_option(p, "--delay-study-json", "json", "delay study as JSON")
    p.add_argument("--delays", metavar="S,S,...", help="delay study delays [s] (default 0-5 ms)")
    p.set_defaults(func=_cmd_bode)
    p = sub.add_parser("urdf", help="print or write the generated URDF of the default robot")
    p.add_argument(
        "--strut-model",
        choices=("distributed", "lumped"),
        default="distributed",
        help="struts as distributed rods or as point masses at their ends",
    )
    _output_option(p, "--out", "text", "write to PATH (atomically) instead of stdout")
    p.set_defaults(func=_cmd_urdf)
    return parser


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The parsed command line (no command: ``summary``).

    Raises:
        SystemExit: ``--help`` / ``--version`` (0) or a bad argument (2, one line printed).
    """
    argv = _negative_values(argv)
    command = argv[0] if argv and not argv[0].startswith("-") else None
    parser = build_parser(command)
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(_negative_values(["summary", *argv]))
    return args


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``itd-pin``; returns the exit status (see the module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parse_args(argv)
    except SystemExit as exc:  # --help, --version, argparse errors (already printed)
        return exc.code if isinstance(exc.code, int) else 2
    except KeyboardInterrupt:
        _fail("interrupted")
        return 130
    previous = None
    with contextlib.suppress(ValueError):  # not in the main thread: leave SIGTERM alone
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return run_command(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    raise SystemExit(main())
