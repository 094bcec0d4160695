"""``--robot`` and the options that describe a robot file (summary, simulate, fidelity):
the names are those of the robot registry (:mod:`itd_pin.registry`), any other value a
path in one of its formats."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from itd_pin.exceptions import InvalidInputError

DEFAULT_ROBOT = "itd2"
"""``--robot``'s default (the robot of the paper), listed first in the help."""

_PATH_OPTIONS = (
    ("actuated", "--actuated"),
    ("tool_frame", "--tool-frame"),
    ("task_axes", "--task-axes"),
    ("spherical_named", "--spherical-named"),
)


def _registry():
    """:mod:`itd_pin.registry` with the robot layer's robots registered (importing
    :mod:`itd_pin.robots` registers them)."""
    import itd_pin.registry
    import itd_pin.robots  # registers the robot layer's robots

    return itd_pin.registry


def robot_names() -> tuple[str, ...]:
    """The registered robots, :data:`DEFAULT_ROBOT` first."""
    return tuple(sorted(_registry().robot_names(), key=lambda n: n != DEFAULT_ROBOT))


def registered(name: str):
    """The :class:`~itd_pin.registry.RobotEntry` registered as ``name``."""
    return _registry().robot_entry(name)


def variants_help(what: str = "the simulated robot") -> str:
    """The help of a variant option (``--plant-struts``, ``urdf --strut-model``): each
    robot's variants (its registry entry's ``variants``), the first its default."""
    offers = [
        f"{n}: {e.variants[0]} (default){''.join(', ' + m for m in e.variants[1:])}"
        for n in robot_names()
        if (e := registered(n)).variants
    ]
    return f"variant of {what}, one its --robot offers (" + "; ".join(offers) + ")"


_FILE_ARGUMENTS = {
    "path": "--robot",
    "robot": "--robot",
    "actuated": "--actuated",
    "root": "--root",
    "tool": "--tool-frame",
    "tool_frame": "--tool-frame",
    "task_axes": "--task-axes",
    "q_guess": "--q-guess",
    "spherical_named": "--spherical-named",
}
"""The loader's arguments -> the flags that set them."""


def robot_entry(args: argparse.Namespace):
    """The :class:`~itd_pin.registry.RobotEntry` named or pointed to by ``--robot``; a
    registered name refuses the options of a robot file.

    A robot file is checked before it is read (:func:`itd_pin._io.check_input_path`: a
    regular file or an extended-URDF folder, at most 100 MB), and whatever its loader
    raises is a bad argument (exit status 2), in the flags' words; what a C++ parser
    writes to stderr (urdfdom's ``Error:`` lines) is captured: folded into the error, or,
    when the loader went on regardless (urdfdom drops a ``mass="nan"``), the error itself.

    Raises:
        InvalidInputError: About ``--robot`` or the option at fault.
    """
    q_guess = q_guess_values(args)
    if args.robot in robot_names():
        no_path_options(args)
        entry = registered(args.robot)
        return entry if q_guess is None else _reassembled(entry, q_guess)
    from itd_pin._io import check_input_path
    from itd_pin.cli._common import native_stderr
    from itd_pin.exceptions import ItdError

    if Path(args.robot).exists():  # else the registry's refusal lists the names too
        check_input_path("--robot", args.robot, folder=True)
    try:
        with native_stderr() as native:
            entry = _registry().resolve_robot(
                args.robot,
                actuated=args.actuated.split(",") if args.actuated else None,
                root=args.root,
                tool=args.tool_frame or None,
                task_axes=args.task_axes.split(",") if args.task_axes else None,
                **({} if q_guess is None else {"q_guess": q_guess}),
                **_given(args, "spherical_named"),
            )
    except (ItdError, OSError) as exc:
        raise _file_error(exc, native) from exc
    errors = [line for line in native if line.lower().startswith("error")]
    if errors:
        raise InvalidInputError(
            "--robot", f"{args.robot}: the URDF parser reported: {_native_text(errors)}"
        )
    return entry


def _given(args: argparse.Namespace, dest: str) -> dict:
    """``{dest: value}`` when the command has the option and it was given, else ``{}``."""
    value = getattr(args, dest, None)
    return {} if value is None else {dest: value}


def q_guess_option(p: argparse.ArgumentParser) -> None:
    """``--q-guess``: the assembly's start of a chain (its branch)."""
    p.add_argument(
        "--q-guess",
        metavar="VALUES|PATH",
        help="the chain's assembly starts here and takes the assembly nearest it (the "
        "assembly branch; the run starts there, its tool held at that pose): the model's nq "
        "configuration coordinates, comma separated, or a file of them (text: commas or "
        "white space, '#' comments; or .npy); default the model's neutral configuration",
    )


def q_guess_values(args: argparse.Namespace):
    """``--q-guess`` as a float array (``None`` when not given); its length is the chain's
    check (the flag's error names ``nq``).

    Raises:
        InvalidInputError: About ``--q-guess``: not numbers (a file's line named), not
            finite, or a file that is no regular file of at most 100 MB.
    """
    import numpy as np

    text = getattr(args, "q_guess", None)
    if text is None:
        return None
    if Path(text).exists():
        from itd_pin._io import check_input_path

        check_input_path("--q-guess", text)
        if text.endswith(".npy"):
            try:
                values = np.load(text, allow_pickle=False)
            except (OSError, ValueError) as exc:
                raise InvalidInputError("--q-guess", f"{text}: not a .npy array ({exc})") from None
            values = np.asarray(values, dtype=float).ravel()
        else:
            values = np.array(_numbers_of_file(text), dtype=float)
    else:
        values = np.array(_numbers(text, f"{text!r} (no such file)"), dtype=float)
    if values.size == 0:
        raise InvalidInputError("--q-guess", f"{text}: no values")
    if not np.all(np.isfinite(values)):
        raise InvalidInputError("--q-guess", f"{text}: the values must be finite")
    return values


def _numbers(text: str, where: str) -> list[float]:
    """The numbers of ``text`` (separated by commas or white space)."""
    out = []
    for cell in text.replace(",", " ").split():
        try:
            out.append(float(cell))
        except ValueError:
            raise InvalidInputError("--q-guess", f"{where}: {cell!r} is not a number") from None
    return out


def _numbers_of_file(path: str) -> list[float]:
    """The numbers of a text file, read line by line (``#`` starts a comment)."""
    out: list[float] = []
    try:
        with open(path, encoding="utf-8") as fh:
            for line, text in enumerate(fh, start=1):
                out += _numbers(text.split("#", 1)[0], f"{path}:{line}")
    except UnicodeDecodeError:
        raise InvalidInputError("--q-guess", f"{path}: not a text file (nor .npy)") from None
    return out


def _reassembled(entry, q_guess):
    """``entry``'s chain assembled from ``q_guess`` (the assembly nearest it), as an entry
    of the same name; a robot of its own closed forms (the ITD II) refused.

    Raises:
        InvalidInputError: About ``--q-guess``.
    """
    from itd_pin.model.chain import AXES, ClosedChain
    from itd_pin.registry import RobotEntry

    chain = entry.system()
    if not isinstance(chain, ClosedChain):
        raise InvalidInputError(
            "--q-guess",
            f"{entry.name} assembles by its own closed forms, not from a start: --q-guess "
            "applies to a chain (an example or a robot file)",
        )
    if q_guess.size != chain.nq:
        raise InvalidInputError(
            "--q-guess",
            f"expected the {chain.nq} configuration coordinates of {entry.name} (nq), got "
            f"{q_guess.size} values",
        )
    from itd_pin.exceptions import AssemblyError

    try:
        chain = ClosedChain(
            chain.clm, chain.actuated, chain.root, chain.tool, [AXES[i] for i in chain.task_axes],
            q_guess=q_guess, source=chain.source, workspace=chain.workspace, limits=chain.limits,
        )  # fmt: skip
    except AssemblyError as exc:
        raise InvalidInputError("--q-guess", f"no assembly from it: {exc}") from None
    return RobotEntry(
        entry.name, entry.description, lambda: chain, entry.hand_held, entry.variants,
        entry.urdf, entry.home, variant_kind=entry.variant_kind,
        variant_option=entry.variant_option,
    )  # fmt: skip


def robot_spec(args: argparse.Namespace) -> str | dict:
    """``--robot`` as a picklable spec for a study's jobs
    (:func:`itd_pin.experiments.chain_fidelity.load`): a registered name, or the robot
    file's path (absolute: the workers may run elsewhere) and its options."""
    if args.robot in robot_names():
        return args.robot
    return {
        "path": str(Path(args.robot).resolve()),
        "actuated": args.actuated.split(",") if args.actuated else None,
        "root": args.root,
        "tool": args.tool_frame,
        "task_axes": args.task_axes.split(",") if args.task_axes else None,
    }


def hand_held_entry(args: argparse.Namespace, study: str):
    """:func:`robot_entry`, refused unless its root is hand-held (``study``: what needs the
    hand's motion of the base, in the user's words).

    Raises:
        InvalidInputError: About ``--robot``: a fixed root, named with the robots that apply.
    """
    entry = robot_entry(args)
    if not entry.hand_held:
        others = ", ".join(n for n in robot_names() if registered(n).hand_held)
        raise InvalidInputError(
            "--robot",
            f"{args.robot} has a fixed base: {study} needs a hand-held robot ({others}, or a "
            "robot file with --root free)",
        )
    return entry


def _native_text(lines: list[str]) -> str:
    """The first of a C++ parser's lines, without its ``Error:`` prefix."""
    first = lines[0]
    return first.split(":", 1)[1].strip() if first.lower().startswith("error") else first


def _file_error(exc: BaseException, native: list[str]) -> InvalidInputError:
    """A robot file's loading error as a bad argument about the flag at fault."""
    if isinstance(exc, OSError):
        where = exc.filename or ""
        return InvalidInputError("--robot", f"{where}: {exc.strerror or exc}")
    argument = getattr(exc, "argument", "path")
    flag = argument if argument.startswith("-") else _FILE_ARGUMENTS.get(argument, "--robot")
    message = getattr(exc, "message", None) or str(exc)
    message = re.sub(r"^(\S+): \1: ", r"\1: ", message)  # the path said once
    if native and native[0].lower().startswith("error"):
        message += f" (the URDF parser: {_native_text(native)})"
    return InvalidInputError(flag, message)


def _formats() -> str:
    """The robot file formats (:func:`~itd_pin.model.formats.describe_formats`)."""
    from itd_pin.model.formats import describe_formats

    _registry()  # the robot layer may register formats too
    text = describe_formats()
    return text[:1].lower() + text[1:]


def no_path_options(args: argparse.Namespace) -> None:
    """Refuse the options that describe a robot file when ``--robot`` names a robot."""
    for dest, flag in _PATH_OPTIONS:
        if getattr(args, dest, None):
            raise InvalidInputError(flag, "describes a robot file: give --robot PATH")
    if getattr(args, "root", "fixed") != "fixed":
        raise InvalidInputError("--root", "describes a robot file: give --robot PATH")


def robot_options(p: argparse.ArgumentParser) -> None:
    """``--robot`` and the options of a robot file (``--actuated``, ``--root``, ...)."""
    p.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        help=f"{', '.join(robot_names())}, or PATH: {_formats()}",
    )
    p.add_argument(
        "--actuated", help="comma-separated actuated joints (PATH; default: the file's motors)"
    )
    p.add_argument("--root", choices=("fixed", "free"), default="fixed", help="PATH's root")
    p.add_argument("--tool-frame", help="PATH's tool frame (for IK and the loop)")
    p.add_argument("--task-axes", help="PATH's controlled tool axes, e.g. x,z (x y z rx ry rz)")
    p.add_argument(
        "--spherical-named",
        metavar="TEXT",
        help="PATH an extended URDF: its revolute joints whose names contain TEXT are "
        "spherical joints (the convention's naming rule, e.g. spherical) where its "
        "robot.yaml does not re-type them",
    )
