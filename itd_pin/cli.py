"""The ``itd-pin`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from itd_pin._io import write_json_atomic, write_text_atomic
from itd_pin.exceptions import InvalidInputError, ItdError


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


def _cmd_simulate(args: argparse.Namespace) -> int:
    from itd_pin import motion
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.robot import Robot
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    robot = Robot.itd2()
    base = _stimulus(args)
    home = robot.params.tool_home_in_base
    base_center = getattr(base, "center", np.eye(4))
    start = base_center @ home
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
    plant = PlantConfig(strut_model=args.plant_struts, step=args.plant_step)
    result = simulate(
        robot, base, tool, controller, Sensors(base_sensor), plant, args.duration, seed=args.seed
    )
    metrics = result.metrics()
    transfer = metrics["transfer"]
    print(
        f"feed-forward {args.ff}, Ω = {args.omega:g} 1/s, delay {args.delay * 1e3:g} ms, "
        f"{args.duration:g} s simulated"
    )
    if result.settings["stimulus"]:
        axis = result.settings["stimulus"]["axis"]
        factor = transfer[axis]
        print(f"transfer factor on {axis}: {factor:.4g} ({20 * np.log10(factor):.1f} dB)")
    print(
        f"tool position error: rms {metrics['rms_m'] * 1e3:.4g} mm, "
        f"max {metrics['max_m'] * 1e3:.4g} mm; "
        f"orientation rms {np.degrees(metrics['rms_rad']):.4g} deg"
    )
    if "circle" in metrics:
        c = metrics["circle"]
        print(
            f"circle: mean radial error {c['mean_m'] * 1e3:.4g} mm, std {c['std_m'] * 1e3:.4g} mm"
        )
    if args.json:
        print(f"wrote {write_json_atomic(args.json, {**metrics, 'settings': result.settings})}")
    if args.plot:
        from itd_pin.plots import plot_simulation

        print(f"wrote {plot_simulation(result, args.plot)}")
    if args.npz:
        print(f"wrote {result.save_npz(args.npz)}")
    if args.csv:
        print(f"wrote {result.save_csv(args.csv)}")
    return 0


def _run_study(run, args: argparse.Namespace) -> dict:
    """Run a long study (``reproduce`` or ``fidelity``) on the chosen executor."""
    if getattr(args, "dask_scheduler", None):
        from dask.distributed import Client

        executor = Client(args.dask_scheduler)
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
    from itd_pin.experiments.report import reproduce, results_table

    print(results_table(_run_study(reproduce, args)))
    if args.json:
        print(f"wrote {args.json}")
    return 0


def _cmd_fidelity(args: argparse.Namespace) -> int:
    from itd_pin.experiments import fidelity

    print(fidelity.table(_run_study(fidelity.run, args)))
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
        print(f"wrote {write_json_atomic(args.json, res)}")
    return 0


def _study_options(p: argparse.ArgumentParser, out: str, quick: str, report: str) -> None:
    """The options shared by the long studies (reproduce, fidelity)."""
    p.add_argument("--out", default=out, help="output folder (figures, results)")
    p.add_argument("--quick", action="store_true", help=quick)
    p.add_argument("--json", metavar="PATH", help="also write the results JSON to PATH")
    p.add_argument("--report", metavar="PATH", help=f"also write the generated {report}")
    p.add_argument("--dask-scheduler", metavar="ADDRESS", help="run the runs on a Dask cluster")
    p.add_argument("--serial", action="store_true", help="no process pool (debugging)")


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
    p = sub.add_parser("simulate", help="run the closed loop and print the paper's metrics")
    p.add_argument(
        "--stimulus",
        choices=("sine", "tremor", "tremor+drift", "csv", "none"),
        default="sine",
        help="hand motion of the base",
    )
    p.add_argument("--axis", choices=("x", "y", "z", "rx", "ry", "rz"), default="x")
    p.add_argument("--amplitude", type=float, default=1e-3, help="[m] or [rad] (sine)")
    p.add_argument("--frequency", type=float, default=12.0, help="[Hz] (sine)")
    p.add_argument(
        "--base-csv", help="recorded base motion (t,x,y,z,qx,qy,qz,qw) for --stimulus csv"
    )
    p.add_argument("--tool", choices=("hold", "circle"), default="hold", help="desired tool motion")
    p.add_argument("--radius", type=float, default=0.01, help="[m] circle radius")
    p.add_argument("--speed", type=float, default=0.1, help="[m/s] circle feed speed")
    p.add_argument(
        "--ff",
        default="closed_form",
        help="feed-forward: none, closed_form, closed_form_no_velocity_terms, "
        "pinocchio_lumped, pinocchio_distributed",
    )
    p.add_argument("--omega", type=float, default=60.0, help="[rad/s] servo frequency")
    p.add_argument("--delay", type=float, default=1e-3, help="[s] base-sensor delay")
    p.add_argument("--noise", choices=("none", "paper"), default="none", help="base-sensor noise")
    p.add_argument("--ff-lead", type=float, default=0.0, help="[s] feed-forward lead (0: paper)")
    p.add_argument(
        "--delay-compensation",
        type=float,
        default=0.0,
        help="[s] predict the base this far ahead (0: paper)",
    )
    p.add_argument("--no-gravity-compensation", action="store_true")
    p.add_argument("--plant-struts", choices=("distributed", "lumped"), default="distributed")
    p.add_argument(
        "--plant-step",
        type=float,
        default=1e-3,
        help="[s] plant integration step (1 ms here: RK4 error ~1e-12 m, docs/PLANT.md; "
        "the library's PlantConfig default is 0.1 ms)",
    )
    p.add_argument("--duration", type=float, default=2.0, help="[s] simulated time")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="PATH", help="write the metrics as JSON")
    p.add_argument("--plot", metavar="PATH", help="write the figure (PNG)")
    p.add_argument("--npz", metavar="PATH", help="write every time series (.npz)")
    p.add_argument("--csv", metavar="PATH", help="write the main time series (CSV)")
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("reproduce", help="run the paper's experiments (Figs. 4-9) and report")
    _study_options(p, "out/reproduce", "shorter runs, coarser sweeps (<= 60 s)", "REPRODUCTION.md")
    p.set_defaults(func=_cmd_reproduce)
    p = sub.add_parser("fidelity", help="model-fidelity benchmark: feed-forward models x plants")
    _study_options(p, "out/fidelity", "reduced durations (<= 2 min)", "FIDELITY.md")
    p.set_defaults(func=_cmd_fidelity)
    p = sub.add_parser("calibrate", help="the one calibration: slider mass against Fig. 4")
    p.add_argument("--iterations", type=int, default=8)
    p.add_argument("--json", metavar="PATH")
    p.set_defaults(func=_cmd_calibrate)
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
