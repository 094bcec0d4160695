"""``itd-pin simulate``: run the closed loop and print the paper's metrics."""

from __future__ import annotations

import argparse
import math

from itd_pin._io import write_json_atomic
from itd_pin._validation import plain
from itd_pin.cli._common import SEED, check_finite, number, output_option, wrote
from itd_pin.cli._robot import (
    q_guess_option,
    robot_entry,
    robot_options,
    variants_help,
)
from itd_pin.cli._sensing import SENSING_FLAGS, SENSING_OPTIONS, base_sensing, sensing_options
from itd_pin.exceptions import InvalidInputError
from itd_pin.numerics.formulations import FORMULATIONS
from itd_pin.simulation.integrators import INTEGRATORS, integrator_names

NAME = "simulate"
HELP = "run the closed loop and print the paper's metrics"

_HAND_HELD_ONLY = {  # options of the base sensing, refused for a fixed root: (flag, default)
    "base_sensing": ("--base-sensing", "measured"),
    **SENSING_OPTIONS,
}


MAX_DELAY = 1.0
"""[s] the longest --delay, --ff-lead and --delay-compensation (the loop's delays are
milliseconds; a longer one is not a sensor's, and 1e308 overflows the sample count)."""
MAX_DURATION = 1e6
"""[s] the longest --duration (its plan and record must fit --memory-budget as well)."""
MAX_AMPLITUDE = 1.0
"""[m] or [rad] the largest |--amplitude| (a hand's motion is millimetres)."""
MAX_RADIUS = 1.0
"""[m] the largest --radius."""
MAX_SPEED = 10.0
"""[m/s] the fastest --speed."""
MAX_OMEGA = 1e4
"""[rad/s] the largest --omega (the sampled servo is unstable well below: Ω·T < 2)."""
MAX_RECORD_EVERY = 1_000_000
"""The largest --record-every."""
DEFAULT_MEMORY_MB = 2000.0
"""[MB] --memory-budget's default."""
PEAK_FACTOR = 1.5
"""The run's estimated peak over its arrays as :func:`~itd_pin.simulation._record.footprint`
counts them (tracemalloc's peak of the ITD II's 60 s CLI run, the plan made chunk by
chunk: 0.76 of the count at K = 1, 1.14 at K = 100; the factor covers the allocator's
slack and the transients not counted; tests/cli/test_contract.py holds the estimate above
a run's peak)."""


def _record_every(text: str) -> int:
    """--record-every's type: an integer from 1 to :data:`MAX_RECORD_EVERY` (the range
    said for any other text: ``1.5``, ``1e20``)."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not 1 <= value <= MAX_RECORD_EVERY:
        raise argparse.ArgumentTypeError(
            f"must be an integer >= 1 and <= {MAX_RECORD_EVERY}, got {text}"
        )
    return value


def _integrator_help() -> str:
    """``--integrator``'s help: each registered tableau's summary, the first the default
    (their errors at the defaults: docs/CORE.md)."""
    names = integrator_names()
    listed = "; ".join(
        f"{name}{' (default)' if name == names[0] else ''}: {INTEGRATORS[name].summary}"
        for name in names
    )
    return f"plant integrator (PlantConfig.method): {listed}; errors: docs/CORE.md".replace(
        "%", "%%"
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The hand and tool motion, the controller and its sensing, the plant, the outputs and
    the robot."""
    _motion_options(p)
    _controller_options(p)
    _plant_options(p)
    output_option(p, "--json", "json", "write the metrics as JSON", allow_stdout=True)
    output_option(p, "--plot", "plot", "write the figure (PNG, PDF, SVG, ...)")
    output_option(p, "--npz", "file", "write every time series (.npz)")
    output_option(p, "--csv", "text", "write the main time series (CSV)", allow_stdout=True)
    robot_options(p)
    q_guess_option(p)


def _motion_options(p: argparse.ArgumentParser) -> None:
    """The hand's motion of the base (``--stimulus``) and the desired tool motion."""
    p.add_argument(
        "--stimulus",
        choices=("sine", "tremor", "tremor+drift", "csv", "none"),
        default=None,
        help="hand motion of the base (default: sine; none for a fixed-base --robot)",
    )
    p.add_argument(
        "--axis",
        choices=("x", "y", "z", "rx", "ry", "rz"),
        default=None,
        help="axis of the sine (x, y, z: translation [m]; rx, ry, rz: rotation [rad]; default x)",
    )
    p.add_argument(
        "--amplitude",
        type=number(lo=-MAX_AMPLITUDE, hi=MAX_AMPLITUDE),
        default=None,
        help="[m] or [rad] (sine; may be negative; default 1e-3)",
    )
    p.add_argument(
        "--frequency",
        type=number(lo=0, lo_open=True, unit="Hz"),
        default=None,
        help="[Hz] (sine; default 12; below the controller's Nyquist frequency, 500 Hz)",
    )
    p.add_argument(
        "--base-csv", help="recorded base motion (t,x,y,z,qx,qy,qz,qw) for --stimulus csv"
    )
    p.add_argument(
        "--tool",
        choices=("hold", "circle", "csv"),
        default="hold",
        help="desired tool motion: hold its home pose, a circle, or a trajectory file (--tool-csv)",
    )
    p.add_argument(
        "--tool-csv",
        metavar="PATH",
        help="--tool csv: the tool's trajectory in the world: a header t,x,y,z ([s], [m]; "
        "the orientation held) or t,x,y,z,qx,qy,qz,qw, one sample a line; it may move the "
        "tool along the robot's task axes only, within its workspace, and must last "
        "--duration",
    )
    p.add_argument(
        "--radius",
        type=number(lo=0, lo_open=True, hi=MAX_RADIUS, unit="m"),
        default=None,
        help="[m] circle radius (--tool circle; default 0.01)",
    )
    p.add_argument(
        "--speed",
        type=number(lo=0, lo_open=True, hi=MAX_SPEED, unit="m/s"),
        default=None,
        help="[m/s] circle feed speed (--tool circle; default 0.1)",
    )


def _controller_options(p: argparse.ArgumentParser) -> None:
    """The controller: feed-forward, servo, base sensing and its compensation."""
    p.add_argument(
        "--ff",
        default=None,
        help="feed-forward: a name the feed-forward registry offers for the robot "
        "(itd_pin.control.feedforward.names(robot); default: the robot's own; none: the PD "
        "alone); another name is refused with the robot's list",
    )
    p.add_argument(
        "--omega",
        type=number(lo=0, lo_open=True, hi=MAX_OMEGA, unit="rad/s"),
        default=60.0,
        help="[rad/s] servo frequency",
    )
    p.add_argument(
        "--delay",
        type=number(lo=0, hi=MAX_DELAY, unit="s"),
        default=None,
        help="[s] base-sensor delay (a whole number of controller samples, shorter than the "
        "run; default 1e-3)",
    )
    p.add_argument(
        "--noise", choices=("none", "paper"), default=None, help="base-sensor noise (default none)"
    )
    sensing_options(p)
    p.add_argument(
        "--ff-lead",
        type=number(lo=0, hi=MAX_DELAY, unit="s"),
        default=0.0,
        help="[s] feed-forward lead (0: paper)",
    )
    p.add_argument(
        "--delay-compensation",
        type=number(lo=0, hi=MAX_DELAY, unit="s"),
        default=0.0,
        help="[s] predict the base this far ahead (0: paper)",
    )
    p.add_argument(
        "--no-gravity-compensation", action="store_true", help="no gravity term in the servo"
    )


def _plant_options(p: argparse.ArgumentParser) -> None:
    """The simulated robot: saturation, strut model, integration, duration, seed."""
    p.add_argument(
        "--saturate",
        action="store_true",
        help="clip every actuator force at its limit (the ITD II's RobotParams, another "
        "robot's URDF effort), as real motors do; the error then shows the consequence",
    )
    p.add_argument(
        "--plant-struts",
        "--variant",
        dest="plant_struts",
        default=None,
        help=lambda: (
            variants_help() + "; the reproduction uses lumped: the controller's own "
            "model (--variant: the same)"
        ),
    )
    p.add_argument(
        "--plant-step",
        type=number(lo=0, lo_open=True, unit="s"),
        default=1e-3,
        help="[s] plant integration step (default 1 ms, the library's PlantConfig.step: "
        "with RK4 it errs 2.9e-11 m on the tool over the default 2 s run against 0.1 ms, "
        "docs/PLANT.md)",
    )
    p.add_argument(
        "--integrator",
        choices=integrator_names(),
        default=integrator_names()[0],
        help=_integrator_help,
    )
    p.add_argument(
        "--formulation",
        choices=FORMULATIONS,
        default=None,
        help="each plant stage's forward dynamics (PlantConfig.formulation): "
        "constraint_dynamics (Pinocchio's constraintDynamics, the oracle) or reduced "
        "(Maggi's form, the same accelerations to 1e-10 relative, cheaper compiled); "
        "default: the library's, reduced where the compiled plant steps (a hand-held "
        "root), constraint_dynamics where the steps run in Python (docs/PLANT.md)",
    )
    p.add_argument(
        "--duration",
        type=number(lo=0, lo_open=True, hi=MAX_DURATION, unit="s"),
        default=2.0,
        help="[s] simulated time (its plan and record must fit --memory-budget)",
    )
    p.add_argument(
        "--memory-budget",
        type=number(lo=1, hi=1e6, unit="MB"),
        default=DEFAULT_MEMORY_MB,
        help=f"[MB] the most memory the run may take (estimated before the run: "
        f"{PEAK_FACTOR:g}x its plan, record and loop chunk's arrays, and the estimator's "
        f"per IMU sample; default {DEFAULT_MEMORY_MB:g})",
    )
    p.add_argument(
        "--record-every",
        type=_record_every,
        default=1,
        metavar="K",
        help=f"keep every K-th controller sample (and the last) for --npz, --csv and "
        f"--plot: files and record K times smaller, and the run's memory less by the "
        f"record's share (the plan is made chunk by chunk; what the metrics read stays "
        f"full-rate); the printed metrics are every sample's (1 to {MAX_RECORD_EVERY}, "
        f"default 1)",
    )
    p.add_argument("--seed", type=SEED, default=0, help="seed of the sensor noise and tremor")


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
        from itd_pin._io import check_input_path

        check_input_path("--base-csv", args.base_csv)  # before reading it
        return motion.RecordedMotion.from_csv(args.base_csv)
    return motion.StaticPose()


_MODE_OPTIONS = {  # dest: (flag, default, the mode's dest and flag, the modes it applies to)
    "axis": ("--axis", "x", "stimulus", ("sine",)),
    "amplitude": ("--amplitude", 1e-3, "stimulus", ("sine",)),
    "frequency": ("--frequency", 12.0, "stimulus", ("sine",)),
    "base_csv": ("--base-csv", None, "stimulus", ("csv",)),
    "radius": ("--radius", 0.01, "tool", ("circle",)),
    "speed": ("--speed", 0.1, "tool", ("circle",)),
    "tool_csv": ("--tool-csv", None, "tool", ("csv",)),
}
"""The options of one mode (``--stimulus sine``, ``--tool circle``): given with another
mode they would be ignored, so they are refused; else their default is filled in."""


def _mode_options(args: argparse.Namespace) -> None:
    """Refuse an option that the chosen ``--stimulus`` / ``--tool`` ignores; fill in the
    defaults of the others."""
    for dest, (flag, default, mode, modes) in _MODE_OPTIONS.items():
        value = getattr(args, dest)
        if value is not None and getattr(args, mode) not in modes:
            chosen = getattr(args, mode)
            raise InvalidInputError(
                flag,
                f"applies to --{mode} {' or '.join(modes)} only, not --{mode} {chosen}: "
                "drop it or choose that mode",
            )
        if value is None:
            setattr(args, dest, default)


IMU_FLOATS = 24 * 24 + 3 * 3 + 3 + 3 + 15 + 4 * 3
"""Floats the estimator keeps per IMU sample (``estimation/_propagation.py``: the 24 x 24
error covariance, the attitude, position, velocity, the 15 sensor states, the specific
force, the measured and integrated rates)."""
IMU_PEAK_FACTOR = 1.5
"""The run's peak memory over the estimator's per-sample arrays (tracemalloc: 1.06 at a
10 kHz IMU, the record's share taken out; tests/cli/test_contract.py holds it)."""


def _record_bytes(args: argparse.Namespace, chain, every: int | None = None) -> float:
    """[B] the run's estimated peak memory: :data:`PEAK_FACTOR` times its arrays as
    :func:`~itd_pin.simulation._record.footprint` counts them (what the metrics read and,
    with a base sensing measured whole, the measured base, for every controller sample,
    the record for every ``--record-every``-th one (``every``: another than the flag's),
    the loop's chunk of :data:`~itd_pin.simulation.loop.CHUNK` samples, its plan
    included), plus, for ``--base-sensing
    estimator``, :data:`IMU_PEAK_FACTOR` times the filter's arrays (:data:`IMU_FLOATS` per
    IMU sample at ``--imu-rate``). Measured (tracemalloc, the ITD II at 60 s, the plan
    made chunk by chunk): 105 MB at K = 1 (estimated 207 MB), 42 MB at K = 100
    (estimated 56 MB)."""
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.simulation._record import footprint
    from itd_pin.simulation.loop import CHUNK

    every = every or getattr(args, "record_every", 1) or 1
    ts = ControllerConfig().sample_time
    step = getattr(args, "plant_step", None) or ts
    substeps = max(1, round(ts / step))
    samples = args.duration / ts + 1
    print_ = footprint(
        chain.model.nq, chain.model.nv, chain.n_actuated, every, substeps,
        chain.owner is None, _whole_base(args, chain),
    )  # fmt: skip
    recorded = samples / every + 1 if every > 1 else 0.0
    need = PEAK_FACTOR * print_.bytes(samples, recorded, min(samples, CHUNK))
    if getattr(args, "base_sensing", None) == "estimator":
        rate = getattr(args, "imu_rate", None) or SENSING_OPTIONS["imu_rate"][1]
        need += IMU_PEAK_FACTOR * 8.0 * IMU_FLOATS * (args.duration * rate + 1)
    return need


def _whole_base(args: argparse.Namespace, chain) -> bool:
    """Whether the run measures its base for the whole run at once (``footprint``'s
    ``whole_base``): a hand-held chain whose ``--base-sensing`` is not an ideal
    ``BaseSensor`` (``ideal``, or ``measured`` without ``--noise paper``:
    ``loop.chunked_sensing``, which the run measures chunk by chunk)."""
    if chain.root != "free":
        return False
    kind = getattr(args, "base_sensing", None) or "measured"
    return not (kind == "ideal" or (kind == "measured" and getattr(args, "noise", None) != "paper"))


def _megabytes(size: float) -> str:
    """``size`` [B] in MB, or GB from 1 GB."""
    return f"{size / 1e9:.3g} GB" if size >= 1e9 else f"{size / 1e6:.3g} MB"


def _check_memory(args: argparse.Namespace, chain) -> None:
    """Refuse a ``--duration`` whose run would not fit ``--memory-budget`` (before any
    work: ``--duration 1e4`` would grow to gigabytes); the message says how long a run
    fits, and the ``--record-every`` that would make this one fit where one does."""
    need = _record_bytes(args, chain)
    budget = args.memory_budget * 1e6
    if need <= budget:
        return
    every = getattr(args, "record_every", 1) or 1
    most = _most_duration(args, chain, budget)
    fix = f"simulate at most {most:.3g} s"
    fits = _fitting_record_every(args, chain, budget, every)
    if fits is not None:
        fix += f", record every {fits}th sample (--record-every {fits})"
    raise InvalidInputError(
        "--duration",
        f"{plain(args.duration)} s would need about {_megabytes(need)} of memory for "
        f"its plan and record{'' if every == 1 else f' at --record-every {every}'}, beyond "
        f"--memory-budget {plain(args.memory_budget)} MB: {fix}, or raise --memory-budget",
    )


def _most_duration(args: argparse.Namespace, chain, budget: float) -> float:
    """[s] the longest run that fits ``budget`` [B] at the flags' decimation (bisection:
    the estimate grows with the duration), three digits rounded down."""
    lo, hi = 0.0, float(args.duration)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _record_bytes(argparse.Namespace(**{**vars(args), "duration": mid}), chain) <= budget:
            lo = mid
        else:
            hi = mid
    if lo <= 0.0:
        return 0.0
    scale = 10.0 ** (math.floor(math.log10(lo)) - 2)
    return math.floor(lo / scale) * scale


def _fitting_record_every(args, chain, budget: float, every: int) -> int | None:
    """The smallest ``--record-every`` above ``every`` (a power of ten) whose run fits
    ``budget`` [B], or ``None`` (the full-rate share alone does not fit: what the metrics
    read, a base measured whole)."""
    k = 10 ** math.ceil(math.log10(every + 1))
    while k <= MAX_RECORD_EVERY:
        if _record_bytes(args, chain, k) <= budget:
            return k
        k *= 10
    return None


def _circle_start(args: argparse.Namespace, chain, start):
    """The circle's start pose: ``start`` when the chain controls its x-y plane (the
    circle's, :class:`~itd_pin.motion.CirclePath`); for a chain that controls no rotation
    (a five-bar: x and z), ``start`` turned so that its x-y plane is that of the first two
    controlled translations (its orientation is not controlled, so the target is the same);
    else refused.

    Raises:
        InvalidInputError: About ``--tool``: the chain cannot follow a circle.
    """
    import numpy as np

    from itd_pin.model.chain import AXES

    translational = [i for i in chain.task_axes if i < 3]
    rotational = [i for i in chain.task_axes if i >= 3]
    selector = np.zeros((3, 3))
    selector[translational, translational] = 1.0
    plane = np.asarray(start)[:3, :2]  # the tool's x and y axes in the world
    if np.abs(plane - selector @ plane).max() <= 1e-9:
        return start
    if not rotational and len(translational) >= 2:
        turned = np.array(start, dtype=float)
        rotation = np.zeros((3, 3))
        rotation[translational[0], 0] = rotation[translational[1], 1] = 1.0
        rotation[:, 2] = np.cross(rotation[:, 0], rotation[:, 1])
        turned[:3, :3] = rotation
        return turned
    controlled = " ".join(AXES[i] for i in chain.task_axes)
    raise InvalidInputError(
        "--tool",
        f"a circle lies in the tool's x-y plane, which {args.robot} does not control (its "
        f"task axes: {controlled}; a chain that controls no rotation takes any two "
        "translations): use --tool hold",
    )


def _simulate_robot(args: argparse.Namespace):
    """``(system, hand_held, home)`` of ``simulate --robot`` (its registry entry's); ``home``
    is the tool's pose in the root; what the robot does not have is refused, and a run
    whose record would not fit the memory budget."""
    entry = robot_entry(args)
    system = entry.system()
    args._chain = entry.chain(system)
    _check_memory(args, args._chain)
    args.plant_struts = entry.variant(args.plant_struts)  # the entry's check and default
    args._chain_options = entry.chain_options(args.plant_struts)
    if not entry.hand_held:
        for dest, (flag, default) in _HAND_HELD_ONLY.items():
            if getattr(args, dest, None) not in (None, default):
                raise InvalidInputError(
                    flag, f"{args.robot} has a fixed base: it has no base sensing"
                )
    # a chain's tool at the reference assembly (root at the origin): its uncontrolled
    # components (a five-bar's orientation) are the mechanism's own, not an error
    return system, entry.hand_held, entry.tool_home(system)


def _tool_motion(args: argparse.Namespace, start):
    """The desired tool motion of ``--tool`` from the tool's start pose (world)."""
    from itd_pin import motion

    if args.tool == "circle":
        return motion.CirclePath(start, radius=args.radius, speed=args.speed)
    if args.tool == "csv":
        if not args.tool_csv:
            raise InvalidInputError("--tool-csv", "--tool csv needs --tool-csv PATH")
        from itd_pin.cli._trajectory import tool_trajectory

        return tool_trajectory(args.tool_csv, start, args._chain, args.robot, args.duration)
    return motion.StaticPose(start)


def _argument_flags(args: argparse.Namespace, hand_held: bool = True) -> dict[str, str]:
    """Library argument -> the flag that set it, for error messages in the CLI's words (a
    fixed root's ``base`` is ``--stimulus``: the library refuses any motion of it)."""
    if not hand_held:
        base = "--stimulus"
    elif args.tool == "circle":
        base = "--radius"
    else:
        base = "--amplitude" if args.stimulus == "sine" else "--stimulus"
    return {
        "amplitudes": "--amplitude",
        "frequencies": "--frequency",
        "base": base,
        # the base motion's frequency against the controller's Nyquist frequency
        "base.frequency": {"sine": "--frequency", "csv": "--base-csv"}.get(
            args.stimulus, "--stimulus"
        ),
        "tool": "--tool-frame",  # the library's tool= is the chain's tool frame
        "step": "--plant-step",
        "method": "--integrator",
        "feedforward": "--ff",
        "strut_model": "--plant-struts",
        "variant": "--plant-struts",
        "path": "--base-csv",
        "settle": "--duration",
        "t": "--duration",
        **SENSING_FLAGS,
    }


def run(args: argparse.Namespace) -> int:
    """Build the run from the flags, simulate it, print and write the results."""
    import numpy as np

    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import Sensors
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    args._argument_flags = _argument_flags(args)
    robot, hand_held, home = _simulate_robot(args)
    if args.stimulus is None:
        args.stimulus = "sine" if hand_held else "none"
    _mode_options(args)
    args._argument_flags = _argument_flags(args, hand_held)  # --stimulus is known now
    # a fixed root's --stimulus none is no motion; any other the library refuses (base=)
    base = None if not hand_held and args.stimulus == "none" else _stimulus(args)
    start = getattr(base, "center", np.eye(4)) @ home
    if args.tool == "circle":
        start = _circle_start(args, args._chain, start)
    tool = _tool_motion(args, start)
    controller = ControllerConfig(
        omega=args.omega,
        feedforward=args.ff,
        gravity_compensation=not args.no_gravity_compensation,
        ff_lead=args.ff_lead,
        delay_compensation=args.delay_compensation,
    )
    sensors = Sensors(base_sensing(args)) if hand_held else None
    options = args._chain_options  # the entry's options for --plant-struts
    plant = PlantConfig(
        chain_options=options,
        step=args.plant_step,
        method=args.integrator,
        formulation=args.formulation,
    )
    result = simulate(
        robot, base, tool, controller, sensors, plant, args.duration,
        seed=args.seed, saturate=args.saturate, record_every=args.record_every,
    )  # fmt: skip
    _print_simulation(args, result)
    if args.json:
        wrote(write_json_atomic(args.json, {**result.metrics(), "settings": result.settings}))
    if args.plot:
        from itd_pin.plots import plot_simulation

        wrote(plot_simulation(result, args.plot))
    if args.npz:
        wrote(result.save_npz(args.npz))
    if args.csv:
        wrote(result.save_csv(args.csv))
    return 0


def _print_simulation(args: argparse.Namespace, result) -> None:
    """The run's summary: settings, transfer factor, tool error, actuators vs limits (and,
    for a chain the result describes itself, ``settings["task_axes"]``: a chain of no robot
    object of its own, the robot's name, its controlled axes and its closures)."""
    import numpy as np

    chain = "task_axes" in result.settings  # the ITD II (its robot's own chain) prints less

    metrics = result.metrics()
    transfer = metrics["transfer"]
    lim = metrics["limits"]
    printed = [transfer, metrics["rms_m"], metrics["max_m"], metrics["rms_rad"]]
    printed += [metrics.get("circle"), lim["max_force"], lim["max_speed"]]
    check_finite(printed, "the run's result")
    head = f"feed-forward {result.settings['feedforward']}, Ω = {args.omega:g} 1/s"
    if chain:
        head = f"{args.robot}: {head}"
    if result.settings["base_sensing"] is not None:
        head += f", {_sensing_words(result.settings)}"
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
    if chain:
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


def _sensing_words(settings: dict) -> str:
    """The base sensing in the run's own settings (its member's ``settings()["kind"]`` and
    the pure delay ``delay_s``): the kind unless it is the CLI's default, the delay when
    there is one (``delay 1 ms``; ``base sensing tracker``)."""
    kind = settings["base_sensing"].get("kind")
    words = [] if kind == _HAND_HELD_ONLY["base_sensing"][1] else [f"base sensing {kind}"]
    if settings["delay_s"]:
        words.append(f"delay {settings['delay_s'] * 1e3:g} ms")
    return ", ".join(words) or f"base sensing {kind}"


def _limits_line(lim: dict, saturated: float, units: dict | None = None) -> str:
    """One line: the actuators against their limits (``units``: a chain's
    ``settings["actuator_units"]``; default the ITD II's N, m/s, m)."""
    import numpy as np

    from itd_pin.simulation.loop import format_limit

    units = units or {"force": "N", "speed": "m/s", "position": "m"}
    f_unit, v_unit = units["force"], units["speed"]
    margin = lim["position_margin"]
    prismatic = units["position"] == "m"  # a stroke; a revolute joint's position limits
    if margin is None:
        stroke = "no stroke limit" if prismatic else "no position limit"
    elif units["position"] == "rad":
        stroke = f"position margin {np.degrees(margin):.3g} deg"
    else:
        stroke = f"stroke margin {margin * 1e3:.3g} mm"
    text = (
        f"actuators: peak force {lim['max_force']:.3g} {f_unit} "
        f"(limit {format_limit(lim['force_limit'], f_unit)}), "
        f"peak speed {lim['max_speed']:.3g} {v_unit} "
        f"(limit {format_limit(lim['speed_limit'], v_unit)}), " + stroke
    )
    if saturated:
        text += f"; force saturated in {saturated:.1%} of the samples"
    if lim["violated"]:
        text += f"; LIMIT EXCEEDED: {', '.join(lim['violated'])}"
    return text
