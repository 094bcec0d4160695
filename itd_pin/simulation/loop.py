"""The closed loop of the paper's Fig. 3 for any closed chain: sensors → controller → hold → plant.

:func:`simulate` runs it on a :class:`~itd_pin.model.chain.ClosedChain` or on a
robot that provides one (the ITD II's ``Robot``: ``closed_chain(config)`` for
the plant, ``control_model()`` for the controller's closed forms), and returns
a :class:`SimulationResult` with the time series and the paper's metrics
(transfer factors, RMS, max, circle-test error, actuator limits).

The loop, one short step each (docs/LOOPS.md):

1. :func:`_setup` — validate the arguments, build controller, sensors and plant;
2. :func:`_plan` — the desired tool motion, the measured base motion, and from
   them the references and feed-forward of every sample (the base does not
   depend on the actuators: one batch);
3. :func:`_loop` — every controller sample (:func:`_control`): the actuator encoders →
   PD + feed-forward (``Controller.pd_law``) → saturation at the actuator limits
   (:func:`~itd_pin.simulation.engine.clip_forces`) → the plant over one sample, forces
   held; the state recorded;
4. :func:`_result` — the time series (poses and actuators from the recorded
   states), settings and metrics.

Step 3 runs on the stepping engine (:mod:`itd_pin.simulation.engine`), the one driver
of :meth:`Plant.simulate <itd_pin.simulation.plant.Plant.simulate>` too: the states in
arrays allocated once per run and checked in blocks of
:data:`~itd_pin.simulation.engine.CHECK_EVERY` samples at the first failing state's
time (bit for bit a check after every sample), and, with
ideal encoders on the compiled plant, each block in one compiled call
(``closed_loop_into``; equal to the sample-by-sample loop to rounding).
``tests/simulation/test_simulate_loop.py`` holds the three together.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from itd_pin.compiled import log3_batch
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.sensors import Sensors
from itd_pin.exceptions import (
    ActuatorLimitWarning,
    AssemblyError,
    InvalidInputError,
    ItdError,
    SingularityError,
    StrokeLimitError,
    UnreachablePoseError,
)
from itd_pin.model.chain import ClosedChain
from itd_pin.motion import AXES, CirclePath, Motion, MultiSine
from itd_pin.simulation import engine as _engine
from itd_pin.simulation._checks import (
    TOL,
    check_base,
    check_base_timing,
    check_simulate_arguments,
    check_timing,
    diverged,
    outside_workspace,
)
from itd_pin.simulation.engine import NoBar, Stepper, check_block, clip_forces
from itd_pin.simulation.hand import SampledMotion
from itd_pin.simulation.plant import IntegrationError, Plant, PlantConfig, plant_chain
from itd_pin.simulation.result import (
    SimulationResult,
    actuator_units,
    format_limit,
    limit_settings,
)
from itd_pin.state import BodyState


def _stimulus(base) -> dict | None:
    """Axis, amplitude and frequency of a single-sinusoid base motion (else ``None``)."""
    if not isinstance(base, MultiSine):
        return None
    active = np.argwhere(base.amplitudes != 0)
    if active.shape[0] != 1:
        return None
    j, k = active[0]
    return {
        "axis": AXES[k],
        "amplitude": float(base.amplitudes[j, k]),
        "frequency": float(base.frequencies[j, k]),
    }


def _pose_error(actual: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """(n, 6) error of actual vs desired: position [m], rotation vector [rad], world axes."""
    out = np.empty((actual.shape[0], 6))
    out[:, :3] = actual[:, :3, 3] - desired[:, :3, 3]
    # the products in one batched call (the same per-matrix products), then pin.log3 of
    # each in one compiled call
    out[:, 3:] = log3_batch(actual[:, :3, :3] @ np.swapaxes(desired[:, :3, :3], 1, 2))
    return out


@dataclass(eq=False)
class _Run:
    """One simulation's validated parts (what :func:`_setup` builds)."""

    robot: object
    base: object
    tool: object
    ctrl: Controller
    sens: Sensors
    plant: Plant
    n: int  # controller samples run (n + 1 recorded)
    substeps: int  # plant steps per controller sample
    times: np.ndarray  # (n + 1,) [s] sample times
    rngs: list
    settle: float | None
    saturate: bool
    base_delay: float
    seed: int
    grid: tuple | None = None  # the hand's motion on the plant's half-step grid
    hand: SampledMotion | None = None  # the hand's motion evaluated once (_sample_hand)


@dataclass(eq=False)
class _Record:
    """The per-sample series of a run: the plant's state at every sample (``q``, ``v``:
    (n + 1, nq), (n + 1, nv)), the closure residual after each sample's last step
    (``res``), the forces held from each sample on (``f``, ``fpd``)."""

    q: np.ndarray
    v: np.ndarray
    res: np.ndarray
    f: np.ndarray
    fpd: np.ndarray


_NATIVE_LOOP = True  # False: the compiled loop sample by sample from Python (tests)


def simulate(
    robot: ClosedChain | object,
    base: Motion | None,
    tool: Motion,
    controller: Controller | ControllerConfig | None = None,
    sensors: Sensors | None = None,
    plant: Plant | PlantConfig | None = None,
    duration: float = 1.0,
    seed: int = 0,
    settle: float | None = None,
    progress: bool | None = None,
    saturate: bool = False,
    record_every: int = 1,
) -> SimulationResult:
    """Run the closed loop: sampled PD + feed-forward on the plant, base moved by the hand.

    Args:
        robot: the controller's model: a :class:`~itd_pin.model.chain.ClosedChain`
            (Pinocchio feed-forward), or a robot that provides its chain and its control
            model (``closed_chain(config)``, ``control_model()``: the ITD II's ``Robot``
            with its closed forms). The plant may differ: ``plant``.
        base: the hand's motion of the base (``state(t) -> BodyState``, world); ``None``
            for a chain whose root is fixed in the world.
        tool: the desired tool motion in the world (same protocol).
        controller: a :class:`Controller` or its config (default: Ω = 60 1/s, the robot's
            default feed-forward: the ITD II's closed form, a chain's Pinocchio model).
        sensors: :class:`Sensors` (default: one sample of delay, no noise).
        plant: a :class:`Plant` or its config (default: the robot's own chain; the ITD II:
            distributed struts, no friction).
        duration: [s] simulated time (at least one controller sample).
        seed: seed of every random draw (sensor noise); same seed, same run.
        settle: [s] start of the steady state for the metrics (default: a third of the run).
        progress: show a progress bar (default: only on a terminal).
        saturate: model real actuators: every force is clipped at the plant chain's
            force limit (``ActuatorLimits.force``: the ITD II's
            ``RobotParams.actuator_force_limit``, a URDF's ``effort``; the tracking error
            shows the consequence). Either way the run tracks force, speed and stroke
            against the plant's limits (:meth:`SimulationResult.limits`) and warns
            (:class:`ActuatorLimitWarning`) when one is exceeded.
        record_every: keep every ``record_every``-th controller sample in the result's
            series (t = 0, K·T, 2K·T, ... and the last sample, always), so that they take
            about ``record_every`` times less memory (not the run's peak: its inputs
            and states are full-rate). The physics is the same run's, and
            :meth:`~itd_pin.simulation.result.SimulationResult.metrics` (and the limit
            warning) are the full-rate signal's, the same numbers as with
            ``record_every=1``; the series' own methods with another ``settle`` read the
            recorded samples.

    Raises:
        InvalidInputError: bad settings (the message says which and why).
        ItdError: the plant failed (stroke, divergence, invalid trajectory).
    """
    every = _record_every(record_every)
    run = _setup(robot, base, tool, controller, sensors, plant, duration, seed, settle, saturate)
    tool_states, plan = _plan(run)
    pl = run.plant
    q, v = pl.initial_state(tool_states[0], run.hand.state(0.0) if pl.hand_held else None)
    with _progress_bar(run.n, progress) as bar:
        rec = _loop(run, plan, q, v, bar)
    if every == 1:
        result = _result(run, tool_states, plan, rec)
        _warn_limits(result, pl.chain)
        return result
    full = _metrics_only(run, tool_states, plan, rec)
    _warn_limits(full, pl.chain)
    return _decimated(run, tool_states, plan, rec, full, every)


def _record_every(value) -> int:
    """``record_every`` checked: an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInputError("record_every", f"expected an integer >= 1, got {value!r}")
    return int(value)


def _recorded_rows(m: int, every: int) -> np.ndarray:
    """Rows 0, K, 2K, ... of ``m`` samples and the last one."""
    rows = np.arange(0, m, every)
    return rows if rows[-1] == m - 1 else np.append(rows, m - 1)


def _decimated(run: _Run, tool_states, plan, rec: _Record, full, every: int):
    """The result of ``record_every=every``: the rows of :func:`_recorded_rows` of every
    series (bit for bit those of the full-rate result), the full-rate run's metrics and
    saturated share kept beside them (``SimulationResult.full_rate``)."""
    rows = _recorded_rows(rec.q.shape[0], every)
    sub = _Record(rec.q[rows], rec.v[rows], rec.res[rows], rec.f[rows], rec.fpd[rows])
    result = _result(run, tool_states, plan, sub, rows=rows)
    result.settings["record_every"] = every
    kept = {"metrics": full.metrics(), "saturated_fraction": full.saturated_fraction()}
    return replace(result, full_rate=kept)


def _loop(run: _Run, plan, q, v, bar) -> _Record:
    """Step 3: every sample sense → control → clip → the plant's steps (the force held),
    on the stepping engine (:class:`~itd_pin.simulation.engine.Stepper`: the states in
    arrays allocated once, checked in blocks of
    :func:`~itd_pin.simulation.engine.check_block` samples on the compiled plant, a
    failure raised at the first failing state's time).

    With ideal encoders on the compiled plant and no computation delay (the encoders
    read late: :func:`_control`) each block runs in one compiled call
    (``closed_loop_into``: the PD's sums in column order, numpy's BLAS in its own, so
    equal to the sample-by-sample loop to rounding); otherwise sample by sample from
    Python (:func:`_control`; the block size changes nothing, bit for bit).
    """
    pl, n = run.plant, run.n
    engine = Stepper(
        pl, n, run.substeps, run.ctrl.config.sample_time, check_block(pl), _stroke_hint,
        base_motion=run.base, grid=run.grid, bar=bar,
    )  # fmt: skip
    fpd = np.empty((n + 1, pl.n_actuated))
    block = None
    if run.sens.actuators.ideal and _NATIVE_LOOP and not run.ctrl.config.computation_samples:
        clip = pl.chain.limits.force if run.saturate else None
        block = pl.closed_loop_block(engine, plan, run.ctrl.pd_gains, clip, fpd)
    native = block is not None
    if native:
        failure = engine.drive_native(block, q, v)
    else:
        control = _control(run, plan, fpd)
        failure = engine.drive(control, q, v)
    if failure is not None:
        if isinstance(failure.error, IntegrationError):
            raise diverged(failure.error, run.ctrl.config) from failure.error
        raise failure.error
    qs, vs, res = engine.states(q, v, 0.0)
    if not native:  # the force at the last sample, for the record
        engine.F[n] = control(n, qs[-1], vs[-1])
    return _Record(qs, vs, res, engine.F, fpd)


def _control(run: _Run, plan, fpd: np.ndarray):
    """The controller of sample ``k``: ``control(k, q, v) -> force`` from the plant's state:
    the actuators' encoders, PD + feed-forward (``Controller.pd_law``), the clip at the
    actuators' limit with ``saturate`` (the PD part recorded in ``fpd``)."""
    pl, encoders, rng = run.plant, run.sens.actuators, run.rngs[1]
    ideal = encoders.ideal
    law, ff = run.ctrl.pd_law(plan), plan.feedforward
    limit = pl.chain.limits.force if run.saturate else None
    late = run.ctrl.config.computation_samples  # the PD reads the encoders this late
    readings: list = []

    def control(k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        qa, va = pl.actuators(q, v)
        if not ideal:
            qa, va = encoders.measure(qa, va, rng)
        if late:  # a FIFO, the first reading standing in until it fills (as the plan's)
            readings.append((qa, va))
            qa, va = readings[max(len(readings) - 1 - late, 0)]
        f_pd = law(k, qa, va)
        fpd[k] = f_pd
        force = f_pd + ff[k]
        return force if limit is None else clip_forces(force, limit)

    return control


def _stroke_hint(t: float) -> str:
    """The closed loop's hint on a stroke end at ``t`` [s]."""
    return f"at t = {t:.4f} s in closed loop"


def _setup(robot, base, tool, controller, sensors, plant, duration, seed, settle, saturate):
    """Validate the arguments and build the controller, the sensors and the plant."""
    check_simulate_arguments(robot, tool, controller, sensors, plant, duration, seed)
    pl = plant if isinstance(plant, Plant) else Plant(robot, plant)
    check_base(base, pl.hand_held)
    ctrl = controller if isinstance(controller, Controller) else Controller(robot, controller)
    sens = sensors or Sensors()
    ts, h = ctrl.config.sample_time, pl.config.step
    base_delay = sens.base.delay  # [s] the pure delay (0 where the sensing models its own)
    check_timing(ts, h, base_delay, duration, settle)
    if pl.hand_held:
        check_base_timing(base, float(duration), ts, base_delay)
    pl.check_motion(base)
    n = int(np.floor(duration / ts + TOL))
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    run = _Run(
        robot, base, tool, ctrl, sens, pl, n, round(ts / h), np.arange(n + 1) * ts, rngs,
        settle, bool(saturate), base_delay, seed,
    )  # fmt: skip
    if pl.hand_held:
        _sample_hand(run)
    return run


def _sample_hand(run: _Run) -> None:
    """The hand's motion evaluated once for the run (:class:`SampledMotion`): at the plant's
    half-step grid (``Plant.grid_times``; ``run.grid``: its root's coordinates, which the
    steps read), the base sensing's sample instants and t = 0, in one call; ``run.hand``
    serves it to the sensing and the initial state."""
    grid_times = run.plant.grid_times(run.n * run.substeps)
    sample_times = getattr(run.sens.base, "sample_times", None)
    sensed = sample_times(run.base, run.times) if callable(sample_times) else None
    run.hand = SampledMotion(run.base, grid_times, sensed)
    if grid_times is not None:
        try:
            run.grid = run.plant.base_grid(run.hand, grid_times)
        except ItdError:
            run.grid = None  # an invalid sample is reported by the step that reaches it


def _plan(run: _Run):
    """The desired tool states, the measured base, and the controller's plan from them."""
    times, ctrl = run.times, run.ctrl

    def batch(motion, name, offset=0.0):
        if callable(getattr(motion, "states", None)):  # one vectorised evaluation
            states = motion.states(times + offset if offset else times)
            if not isinstance(states, BodyState):
                raise InvalidInputError(name, "states(times) must return a BodyState")
            return states
        states = [motion.state(float(t) + offset) for t in times]
        for s in states[:1]:
            if not isinstance(s, BodyState):
                raise InvalidInputError(name, "state(t) must return a BodyState")
        return BodyState.stack(states)

    tool_states = batch(run.tool, "tool")
    base_measured = (
        run.sens.base.measure(run.hand, times, run.rngs[0]) if run.plant.hand_held else None
    )
    lead = ctrl.config.feedforward_lead
    tool_lead = batch(run.tool, "tool", lead) if lead > 0 else None
    try:
        plan = ctrl.plan(tool_states, base_measured, tool_lead)
    except (UnreachablePoseError, StrokeLimitError, SingularityError, AssemblyError) as exc:
        raise outside_workspace(exc, times, run.plant.hand_held) from exc
    return tool_states, plan


class _progress_bar:
    """A tqdm bar over the samples when ``show`` (default: on a terminal), else nothing."""

    def __init__(self, n: int, show: bool | None) -> None:
        self.n = n
        self.show = sys.stderr.isatty() if show is None else show
        self.bar = None

    def __enter__(self):
        if not self.show:
            return NoBar()
        from tqdm import tqdm

        self.bar = tqdm(total=self.n, desc="simulate", unit="sample", leave=False)
        return self.bar

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.close()


def _result(run: _Run, tool_states: BodyState, plan, rec: _Record, rows=None) -> SimulationResult:
    """The recorded series (poses and actuators from the recorded states, in one pass),
    the settings and the metrics' inputs. ``rows``: the samples ``rec`` holds (default: the
    first ``len(rec.q)``)."""
    pl = run.plant
    m = rec.q.shape[0]
    rows = slice(0, m) if rows is None else rows
    tool_in_world, base_in_world = pl.pose_series(rec.q)
    desired = tool_states.pose[rows]
    return _series(run, plan, rec, rows, tool_in_world, base_in_world, desired, rec.q)


POSE_CHUNK = 4096
"""Samples whose poses :func:`_metrics_only` reads at a time (the full-rate run's poses
are never held whole: 32 floats a sample)."""


def _metrics_only(run: _Run, tool_states: BodyState, plan, rec: _Record) -> SimulationResult:
    """Every sample's result as far as its metrics read it: the tool error (the rows'
    poses in chunks of :data:`POSE_CHUNK`, each row as :func:`_result` computes it), the
    tool's positions for the circle test, the actuators and forces; no poses kept."""
    pl = run.plant
    m = rec.q.shape[0]
    error, position = np.empty((m, 6)), np.zeros((m, 4))
    for lo in range(0, m, POSE_CHUNK):
        hi = min(lo + POSE_CHUNK, m)
        tool, _ = pl.pose_series(rec.q[lo:hi])
        error[lo:hi] = _pose_error(tool, tool_states.pose[lo:hi])
        position[lo:hi, :3] = tool[:, :3, 3]
    # an (m, 4, 4) view whose every column is the position: [:, :3, 3] is what the circle
    # test reads of the tool's poses
    tool_view = np.lib.stride_tricks.as_strided(
        position, (m, 4, 4), (position.strides[0], position.strides[1], 0), writeable=False
    )
    eye = np.broadcast_to(np.eye(4), (m, 4, 4))
    return _series(run, plan, rec, slice(0, m), tool_view, eye, eye, None, error)


def _series(run, plan, rec, rows, tool_in_world, base_in_world, desired, q, tool_error=None):
    """The :class:`SimulationResult` of the sample ``rows`` that ``rec`` holds."""
    actuator_q, actuator_qd = run.plant.actuator_series(rec.q, rec.v)
    if tool_error is None:
        tool_error = _pose_error(tool_in_world, desired)
    return SimulationResult(
        time=run.times[rows],
        tool_in_world=tool_in_world,
        tool_desired=desired,
        base_in_world=base_in_world,
        tool_error=tool_error,
        actuator_q=actuator_q,
        actuator_qd=actuator_qd,
        q_d=plan.q_d[rows],
        force=rec.f,
        force_pd=rec.fpd,
        force_ff=plan.feedforward[rows],
        ff_components={k: v[rows] for k, v in plan.components.items()},
        closure_residual=rec.res,
        settings=_settings(run),
        status="ok",
        q=q,
    )


def _settings(run: _Run) -> dict:
    """What was simulated (JSON-serialisable)."""
    ctrl, pl, sens, n = run.ctrl.config, run.plant, run.sens, run.n
    ts = ctrl.sample_time
    chain = pl.chain
    settings = {
        "duration_s": float(n * ts),
        "sample_time_s": ts,
        "plant_step_s": pl.config.step,
        "plant_method": pl.config.method,
        "omega_rad_s": ctrl.omega,
        "feedforward": ctrl.feedforward,
        "ff_lead_s": ctrl.ff_lead,
        "delay_compensation_s": ctrl.delay_compensation,
        "reference_delay_s": ctrl.reference_delay,
        "feedforward_delay_s": ctrl.feedforward_delay,
        "computation_delay_s": ctrl.computation_delay,
        "gravity_path": ctrl.gravity_path,
        "hold": ctrl.hold,
        "gravity_compensation": ctrl.gravity_compensation,
        "delay_s": run.base_delay,
        **sens.base.noise(),
        "base_sensing": sens.base.settings() if pl.hand_held else None,
        "plant_chain_options": _jsonable(pl.config.chain_options),
        **_robot_settings(pl),  # the robot's own entries (the ITD II's plant_strut_model)
        "plant_friction": pl.config.friction is not None,
        "plant_params_differ": _plant_differs(run.robot, pl),
        "seed": run.seed,
        "stimulus": _stimulus(run.base),
        "settle_s": float(n * ts / 3.0) if run.settle is None else float(run.settle),
        "saturate": run.saturate,
        "actuator_limits": limit_settings(chain.limits),
    }
    if chain.owner is None:  # a chain from a file: say which, and what the metrics cover
        settings["robot"] = chain.source
        settings["task_axes"] = [AXES[i] for i in chain.task_axes]
        settings["actuator_units"] = actuator_units(chain)
    if isinstance(run.tool, CirclePath):
        settings["circle"] = {
            "start": run.tool.start.tolist(),
            "radius": run.tool.radius,
            "speed": run.tool.speed,
            "ramp": run.tool.ramp,
        }
    return settings


def _plant_differs(robot, pl: Plant) -> bool:
    """Whether the plant's mechanism is not the controller's model: the plant was built
    from another robot (``Plant.robot``: its chain's owner, else the chain) than the one
    ``robot``'s own chain belongs to (its chain at the default options). The robot decides
    what its chain options make (the ITD II: a new robot for other ``params``, the same for
    a strut model)."""
    own = plant_chain(robot, PlantConfig())
    return pl.robot is not (own if own.owner is None else own.owner)


def _jsonable(options: Mapping) -> dict:
    """``{name: value}`` of chain options, a value that is no JSON scalar by its type's name."""
    scalar = (str, int, float, bool, type(None))
    return {k: v if isinstance(v, scalar) else type(v).__name__ for k, v in options.items()}


def _robot_settings(pl: Plant) -> dict:
    """The plant's robot's own settings entries (its optional ``plant_settings(chain)``:
    the ITD II's ``plant_strut_model``); none for a chain without an owner."""
    hook = getattr(pl.robot, "plant_settings", None)
    return dict(hook(pl.chain)) if callable(hook) else {}


def _warn_limits(result: SimulationResult, chain: ClosedChain) -> None:
    """An :class:`ActuatorLimitWarning` when the run exceeded the plant chain's force or
    speed limits or saturated: the actuators by their joint names, in their own units
    (:func:`actuator_units`: metres or radians by joint kind)."""
    lim = result.limits()
    saturated = result.saturated_fraction()
    if not lim["violated"] and not saturated:
        return
    units = actuator_units(chain)
    f_unit, v_unit = units["force"], units["speed"]
    force_limit = format_limit(lim["force_limit"], f_unit)
    names = np.asarray(chain.actuated)

    def which(peaks: np.ndarray, limit: np.ndarray, slack: float = 1.0) -> str:
        return ", ".join(names[peaks > limit * slack])

    parts = []
    if "force" in lim["violated"]:
        over = which(np.abs(result.force).max(axis=0), chain.limits.force, 1 + 1e-12)
        parts.append(f"peak force {lim['max_force']:.3g} {f_unit} > limit {force_limit} ({over})")
    if "speed" in lim["violated"]:
        over = which(np.abs(result.actuator_qd).max(axis=0), chain.limits.velocity)
        parts.append(
            f"peak actuator speed {lim['max_speed']:.3g} {v_unit} > limit "
            f"{format_limit(lim['speed_limit'], v_unit)} ({over})"
        )
    if saturated:
        parts.append(f"force saturated at ±{force_limit} in {saturated:.1%} of the samples")
    hint = (
        "the tracking error includes the saturation"
        if saturated
        else "real actuators could not do this (saturate=True models them)"
    )
    warnings.warn(f"actuator limits: {'; '.join(parts)}; {hint}", ActuatorLimitWarning, 3)


def __getattr__(name: str):
    if name == "CHECK_EVERY":  # the block policy is the engine's
        warnings.warn(
            "itd_pin.simulation.loop.CHECK_EVERY is deprecated; use "
            "itd_pin.simulation.engine.CHECK_EVERY",
            DeprecationWarning,
            stacklevel=2,
        )
        return _engine.CHECK_EVERY
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ItdError", "SimulationResult", "actuator_units", "format_limit", "simulate"]
