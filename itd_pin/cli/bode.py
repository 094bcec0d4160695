"""``itd-pin bode``: the linearised disturbance transfer over frequency, its workspace map
and delay study (docs/FREQUENCY.md)."""

from __future__ import annotations

import argparse

from itd_pin._io import write_json_atomic
from itd_pin.cli._common import check_finite, number, output_option, wrote
from itd_pin.cli._robot import hand_held_entry, robot_options, variants_help
from itd_pin.exceptions import InvalidInputError

NAME = "bode"
HELP = "linearised disturbance transfer over frequency (Bode)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The controllers, the frequencies, the map and the delay study with their outputs."""
    p.add_argument("--axes", default="x,y,z,rx,ry,rz", help="base axes, comma separated")
    p.add_argument(
        "--ff",
        default=None,
        help="controllers (feed-forward names; default: none and the robot's own)",
    )
    p.add_argument("--delay", type=number(lo=0, hi=1, unit="s"), default=1e-3,
                   help="[s] base-sensor delay")  # fmt: skip
    p.add_argument("--omega", type=number(lo=0, lo_open=True, hi=1e4, unit="1/s"), default=60.0,
                   help="[rad/s] servo frequency")  # fmt: skip
    p.add_argument("--fmin", type=number(lo=0, lo_open=True, hi=500, hi_open=True, unit="Hz"),
                   default=0.1, help="[Hz] lowest frequency")  # fmt: skip
    p.add_argument("--fmax", type=number(lo=0, lo_open=True, hi=500, hi_open=True, unit="Hz"),
                   default=50.0, help="[Hz] highest frequency (below Nyquist, 500 Hz)")  # fmt: skip
    p.add_argument("--n", type=number(int, lo=2, hi=100_000), default=200,
                   help="frequencies (log-spaced)")  # fmt: skip
    p.add_argument("--point", default="tool",  # the library checks it (analysis.output_points)
                   help="where the tool deviation is taken: tool (default) or another of the "
                   "robot's output points (itd_pin.analysis.output_points)")  # fmt: skip
    p.add_argument("--plant-struts", "--variant", dest="plant_struts", default=None,
                   help=lambda: variants_help() + " (--variant: the same)")  # fmt: skip
    output_option(p, "--plot", "plot", "write the Bode magnitude figure", metavar="PNG")
    output_option(p, "--json", "json", "write the curves as JSON", allow_stdout=True)
    output_option(p, "--map-plot", "plot", "workspace map: worst tremor-band transfer",
                  metavar="PNG")  # fmt: skip
    output_option(p, "--map-json", "json", "workspace map as JSON")
    p.add_argument("--map-n", type=number(int, lo=2, hi=100), default=5,
                   help="workspace map: grid points per axis")  # fmt: skip
    output_option(p, "--delay-study-plot", "plot", "delay study: attenuation vs delay",
                  metavar="PNG")  # fmt: skip
    output_option(p, "--delay-study-json", "json", "delay study as JSON")
    p.add_argument("--delays", metavar="S,S,...", help="delay study delays [s] (default 0-5 ms)")
    robot_options(p)


_ARGUMENT_FLAGS = {
    "feedforward": "--ff",
    "n": "--map-n",
    "strut_model": "--plant-struts",
    "variant": "--plant-struts",
}
"""Library arguments whose flag is not ``--`` + their name (for
:func:`~itd_pin.cli._common.in_cli_words`: the library checks the axis and feed-forward
names, the CLI does not repeat it)."""


def _lists(args: argparse.Namespace) -> tuple[list[str], list[str], list[float] | None]:
    """``(axes, feed-forwards, delays)`` from their comma lists; ``--fmax`` above ``--fmin``
    refused here (the library checks the names, and the delays: before the curves are
    computed, since the delay study runs last)."""
    from itd_pin.experiments.frequency import check_delays

    axes = [a.strip() for a in args.axes.split(",") if a.strip()]
    ffs = [f.strip() for f in (args.ff or "").split(",") if f.strip()]
    if args.fmax <= args.fmin:
        raise InvalidInputError(
            "--fmax", f"must be above --fmin ({args.fmin:g} Hz), got {args.fmax:g}"
        )
    delays = None
    if args.delays:
        delays = check_delays(args.delays.split(","))
    return axes, ffs, delays


def run(args: argparse.Namespace) -> int:
    """The Bode curves (and, when asked, the map and the delay study): print and write."""
    import numpy as np

    from itd_pin.experiments import frequency as study
    from itd_pin.simulation.plant import PlantConfig

    args._argument_flags = _ARGUMENT_FLAGS
    axes, ffs, delays = _lists(args)
    # before its home pose is checked against a workspace of a chain it does not apply to
    entry = hand_held_entry(args, "bode (the tool's response to the hand moving the base)")
    robot = entry.system()
    if args.ff is None:  # the PD alone and the robot's own feed-forward
        ffs = ["none", entry.default_feedforward(robot)]
    # the robot's own options for its variant (its entry's check; default its first)
    plant = PlantConfig(chain_options=entry.chain_options(args.plant_struts))
    common = {
        "axes": axes,
        "feedforwards": ffs,
        "omega": args.omega,
        "point": args.point,
        "plant": plant,
    }
    home = entry.tool_home(robot)  # the tool's home pose in the root
    freqs = np.geomspace(args.fmin, args.fmax, args.n)
    data = study.bode(robot, freqs, delay=args.delay, tool_in_base=home, **common)
    worst = data["tremor_band"]["worst_transfer"]
    check_finite(worst, "the linearised transfer")
    print(f"worst transfer over {study.TREMOR_BAND_HZ[0]:g}-{study.TREMOR_BAND_HZ[1]:g} Hz at the "
          f"{args.point} (Ω = {args.omega:g} 1/s, delay {args.delay * 1e3:g} ms):")  # fmt: skip
    for ff, per_axis in worst.items():
        cells = ", ".join(f"{a} {w['transfer']:.3g} ({w['db']:.1f} dB @ {w['frequency_hz']:.1f} Hz)"
                          for a, w in per_axis.items())  # fmt: skip
        print(f"  {study.controller_label(ff)}: {cells}")
    if args.json:
        wrote(write_json_atomic(args.json, data))
    if args.plot:
        wrote(study.plot_bode(data, args.plot))
    if args.map_plot or args.map_json:
        _workspace_map(args, study, robot, common)
    if args.delay_study_plot or args.delay_study_json:
        _delay_study(args, study, robot, {**common, "tool_in_base": home}, delays)
    return 0


def _workspace_map(args: argparse.Namespace, study, robot, common: dict) -> None:
    wmap = study.workspace_map(robot, n=args.map_n, delay=args.delay, **common)
    for m in wmap["maps"]:
        print(f"workspace map, {m['controller']}: worst tremor-band transfer "
              f"{m['min_transfer']:.3g}..{m['max_transfer']:.3g} over the grid")  # fmt: skip
    if args.map_json:
        wrote(write_json_atomic(args.map_json, wmap))
    if args.map_plot:
        wrote(study.plot_workspace_map(wmap, args.map_plot))


def _delay_study(args: argparse.Namespace, study, robot, common: dict, delays) -> None:
    kw = {} if delays is None else {"delays": delays}
    dstudy = study.delay_study(robot, **kw, **common)
    for c in dstudy["curves"]:
        att = ", ".join(f"{a:.1f}" for a in c["attenuation_db"])
        print(f"delay study, {c['controller']}: attenuation [dB] {att}")
    if args.delay_study_json:
        wrote(write_json_atomic(args.delay_study_json, dstudy))
    if args.delay_study_plot:
        wrote(study.plot_delay_study(dstudy, args.delay_study_plot))
