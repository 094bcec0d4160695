"""The ``itd-pin`` command line."""

from __future__ import annotations

import argparse
import sys

from itd_pin._io import write_json_atomic, write_text_atomic
from itd_pin.exceptions import ItdError


def _cmd_summary(args: argparse.Namespace) -> int:
    from itd_pin.robot import Robot
    from itd_pin.summary import format_summary, robot_summary

    summary = robot_summary(Robot.itd2(), n_interior=args.samples, seed=args.seed)
    print(format_summary(summary))
    if args.json:
        path = write_json_atomic(args.json, summary)
        print(f"\nwrote {path}")
    return 0 if summary["workspace"]["ok"] else 1


def _cmd_urdf(args: argparse.Namespace) -> int:
    from itd_pin.robot import Robot

    text = Robot.itd2().urdf_string(args.strut_model)
    if args.out:
        print(f"wrote {write_text_atomic(args.out, text)}")
    else:
        sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = argparse.ArgumentParser(
        prog="itd-pin",
        description="Dynamics and control of hand-held parallel robots (ITD II), on Pinocchio.",
    )
    sub = parser.add_subparsers(dest="command")
    p = sub.add_parser("summary", help="summarise the default robot (the default command)")
    p.add_argument("--samples", type=int, default=1000, help="interior workspace samples")
    p.add_argument("--seed", type=int, default=0, help="seed of the interior sample")
    p.add_argument("--json", metavar="PATH", help="also write the summary as JSON")
    p.set_defaults(func=_cmd_summary)
    p = sub.add_parser("urdf", help="print or write the generated URDF of the default robot")
    p.add_argument("--strut-model", choices=("distributed", "lumped"), default="distributed")
    p.add_argument("--out", metavar="PATH", help="write to PATH (atomically) instead of stdout")
    p.set_defaults(func=_cmd_urdf)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``itd-pin``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["summary", *(argv or [])])
    if getattr(args, "samples", 1) < 0:
        parser.error(f"--samples must be >= 0, got {args.samples}")
    try:
        return args.func(args)
    except ItdError as exc:
        print(f"itd-pin: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
