"""The closed loop of the paper's Fig. 3 for any closed chain: sensors → controller → hold → plant.

:func:`simulate` runs it on a :class:`~itd_pin.model.chain.ClosedChain` or on a
robot that provides one (the ITD II's ``Robot``: ``closed_chain(config)`` for
the plant, ``control_model()`` for the controller's closed forms), and returns
a :class:`SimulationResult` with the time series and the paper's metrics
(transfer factors, RMS, max, circle-test error, actuator limits).

The loop, one short step each (docs/LOOPS.md):

1. :func:`_setup` — validate the arguments, build controller, sensors and plant;
2. :class:`_PlanStream` — the desired tool motion, the measured base motion, and from
   them the references and feed-forward of every sample (the base does not depend on
   the actuators), one chunk's at a time, bit for bit the whole run's one batch;
3. :func:`_loop` — in chunks of :data:`CHUNK` samples (the plan, the hand's motion on the
   plant's grid and the steps' states one chunk's at a time), every controller sample
   (:func:`_control`): the actuator encoders →
   PD + feed-forward (``Controller.pd_law``) → saturation at the actuator limits
   (:func:`~itd_pin.simulation.engine.clip_forces`) → the plant over one sample, forces
   held; the states handed to the record as each chunk ends
   (:mod:`~itd_pin.simulation._record`: every sample, or with ``record_every`` the
   recorded ones and what the metrics read of the others);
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

(Over 500 lines: one run's steps, setup, plan, chunked loop, record and result, each
short; the settings are :mod:`~itd_pin.simulation._settings`'.)
"""

from __future__ import annotations

import copy
import sys
import warnings
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from itd_pin.control.controller import Controller, ControllerConfig, Plan
from itd_pin.control.feedforward.pinocchio import WarmStarts, warm_starts
from itd_pin.control.sensing.measured import BaseSensor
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
from itd_pin.motion import Motion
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
from itd_pin.simulation._record import DecimatedRecord, FullRecord, Kept, Record, pose_error
from itd_pin.simulation._settings import run_settings as _settings
from itd_pin.simulation.engine import NoBar, Stepper, check_block, clip_forces
from itd_pin.simulation.hand import SampledMotion
from itd_pin.simulation.plant import IntegrationError, Plant, PlantConfig
from itd_pin.simulation.result import (
    SimulationResult,
    actuator_units,
    format_limit,
)
from itd_pin.state import BodyState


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
    hand: SampledMotion | None = None  # the hand's motion evaluated once (_sample_hand)
    first_grid: tuple | None = None  # the first chunk's grid (_chunk_grid), kept by _plan
    base_start: BodyState | None = None  # the hand's state at t = 0 (kept by _plan)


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
            about ``record_every`` times less memory, and the run's peak less by the
            record's share (the loop and the plan run in chunks of :data:`CHUNK`
            samples; what the metrics read stays full-rate, and a base sensing with
            random draws is measured whole: ``_record.footprint`` counts them). The
            physics is the same run's, bit for bit, and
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
    stream = _PlanStream(run)
    first_tool, _ = stream.rows(0, min(CHUNK, run.n) + 1)
    pl = run.plant
    q, v = pl.initial_state(first_tool[0], run.base_start)
    del first_tool
    shape = (pl.model.nq, pl.model.nv, pl.n_actuated)
    if every == 1:
        sink = FullRecord(run.n, *shape)
    else:
        sink = DecimatedRecord(run.n, every, *shape, pl)
    with _progress_bar(run.n, progress) as bar:
        _loop(run, stream, q, v, bar, sink)
    if every == 1:
        result = _result(run, sink.kept, sink.record)
        _warn_limits(result, pl.chain)
        return result
    full = _metrics_only(run, sink)
    _warn_limits(full, pl.chain)
    return _decimated(run, sink, full, every)


def _record_every(value) -> int:
    """``record_every`` checked: an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInputError("record_every", f"expected an integer >= 1, got {value!r}")
    return int(value)


def _decimated(run: _Run, sink: DecimatedRecord, full, every: int):
    """The result of ``record_every=every``: the rows of
    :func:`~itd_pin.simulation._record.recorded_rows` of every series (bit for bit those of
    the full-rate result), the full-rate run's metrics and saturated share kept beside
    them (``SimulationResult.full_rate``)."""
    result = _result(run, sink.kept, sink.record, rows=sink.rows)
    result.settings["record_every"] = every
    kept = {"metrics": full.metrics(), "saturated_fraction": full.saturated_fraction()}
    return replace(result, full_rate=kept)


CHUNK = 4000
"""Controller samples a closed-loop run plans and steps at a time (:func:`_loop`): the
plan, the hand's motion on the plant's grid and the steps' states are those of one chunk,
so that a run's memory is its record, not its length times the plan and the plant's
state."""


def _loop(run: _Run, stream, q, v, bar, sink) -> None:
    """Step 3, in chunks of :data:`CHUNK` samples: every sample sense → control → clip → the
    plant's steps (the force held), on the stepping engine
    (:class:`~itd_pin.simulation.engine.Stepper`: one per chunk, its states checked in
    blocks of :func:`~itd_pin.simulation.engine.check_block` samples on the compiled plant,
    a failure raised at the first failing state's time); each chunk's plan made as it
    starts (``stream``: :class:`_PlanStream`, its samples and the next chunk's first), its
    samples handed to ``sink.add(k0, q, v, res, f, fpd, desired, plan)`` (rows ``k0 ..``),
    the final state's last.

    With ideal encoders on the compiled plant and no computation delay (the encoders
    read late: :func:`_control`) each block runs in one compiled call
    (``closed_loop_into``: the PD's sums in column order, numpy's BLAS in its own, so
    equal to the sample-by-sample loop to rounding); otherwise sample by sample from
    Python (:func:`_control`; the block and chunk sizes change nothing, bit for bit: the
    chunk's grid rows and plan rows are the run's, the encoders' noise is drawn sample
    after sample from one generator).
    """
    pl, n = run.plant, run.n
    ideal = run.sens.actuators.ideal and _NATIVE_LOOP and not run.ctrl.config.computation_samples
    clip = pl.chain.limits.force if run.saturate else None
    fpd_out = [None, 0, None]  # the chunk's PD record, its first sample, its plan
    control, r, last = None, 0.0, None
    desired = rows = None
    for k0 in range(0, n, CHUNK):
        c = min(CHUNK, n - k0)
        desired, rows = stream.rows(k0, k0 + c + 1)
        desired = desired.pose
        engine = _chunk_stepper(run, k0, c, bar)
        fpd = np.empty((c + 1, pl.n_actuated))
        block = None
        if ideal:
            block = pl.closed_loop_block(engine, rows, run.ctrl.pd_gains, clip, fpd)
        if block is not None:
            failure = engine.drive_native(block, q, v)
            last = (engine.F[c].copy(), fpd[c].copy())  # the force at the chunk's end state
        else:
            control = control or _control(run, fpd_out)
            fpd_out[:] = fpd, k0, rows
            failure = engine.drive(_shifted(control, k0), q, v)
            last = None
        if failure is not None:
            if isinstance(failure.error, IntegrationError):
                raise diverged(failure.error, run.ctrl.config) from failure.error
            raise failure.error
        qs, vs, res = engine.states(q, v, r)
        sink.add(k0, qs[:-1], vs[:-1], res[:-1], engine.F[:c], fpd[:c], desired[:c], rows, c)
        q, v, r = qs[-1].copy(), vs[-1].copy(), float(res[-1])
    c = n - (n - 1) // CHUNK * CHUNK if n else 0  # the last chunk's row of sample n
    if last is None:  # the force at the last sample, for the record
        fpd = np.empty((1, pl.n_actuated))
        fpd_out[:] = fpd, n, _plan_rows(rows, c, c + 1)
        last = (control(n, q, v), fpd[0])
    sink.add(
        n, q[None], v[None], np.array([r]), last[0][None], last[1][None], desired[c : c + 1],
        _plan_rows(rows, c, c + 1, parts=True), 1,
    )  # fmt: skip


class _PlanStream:
    """The controller's plan made chunk by chunk (:meth:`rows`), bit for bit the rows of
    the whole run's one batch
    (:meth:`Controller.plan <itd_pin.control.controller.Controller.plan>`):

    * the desired tool and the measured base at the chunk's samples and the
      :attr:`~itd_pin.control.controller.Controller.plan_overlap` samples before them (the
      past the delays and extrapolations read: ``Controller.plan_rows``);
    * the generic chain's IK chains started from the previous chunk's solutions
      (:class:`~itd_pin.control.feedforward.pinocchio.WarmStarts`);
    * the measured base of a sensing without random draws or state (an ideal
      :class:`~itd_pin.control.sensing.measured.BaseSensor`: the true motion at
      ``t − delay``) measured chunk by chunk; any other (noise drawn in arrays, a tracker,
      an estimator) measured for the whole run once, as today, and held (its random draws
      in their order: chunked draws would change the sequence).
    """

    def __init__(self, run: _Run) -> None:
        self.run = run
        self.warm = WarmStarts()
        self.measured = None  # the whole run's measured base (a sensing not chunked)
        self._first = None

    def rows(self, k0: int, k1: int):
        """``(desired tool states, Plan)`` of samples ``k0 .. k1 - 1``."""
        run = self.run
        if k0 == 0 and self._first is not None and len(self._first[0]) == k1:
            return self._first
        ctrl = run.ctrl
        a = max(0, k0 - ctrl.plan_overlap)
        times = run.times[a:k1]
        tool = _batch(run.tool, "tool", times)
        measured = None
        if run.plant.hand_held:
            measured = self._measured(a, k1, times)
        lead = ctrl.config.feedforward_lead
        tool_lead = _batch(run.tool, "tool", times, lead) if lead > 0 else None
        self.warm.tail = 1 if k1 <= run.n else 0  # the next chunk's first sample is k1 - 1
        try:
            with warm_starts(self.warm):
                plan = ctrl.plan_rows(tool, measured, tool_lead, k0 - a)
        except (UnreachablePoseError, StrokeLimitError, SingularityError, AssemblyError) as exc:
            raise outside_workspace(exc, run.times[k0:k1], run.plant.hand_held) from exc
        self.warm.next_chunk()
        out = (tool[k0 - a :], plan)
        if k0 == 0:
            self._first = out
        return out

    def _measured(self, a: int, k1: int, times: np.ndarray) -> BodyState:
        """The measured base at ``times`` (samples ``a .. k1 - 1``)."""
        run = self.run
        if not chunked_sensing(run.sens.base) and self.measured is None:
            self.measured = run.sens.base.measure(run.hand, run.times, run.rngs[0])
        if a == 0:
            measured = (
                self.measured[:k1]
                if self.measured is not None
                else run.sens.base.measure(run.hand, times, run.rngs[0])
            )
            if run.base_start is None:
                # what the loop reads of the kept states: t = 0 and the first chunk's grid;
                # the rest let go before the plan is made
                run.base_start = copy.deepcopy(run.hand.state(0.0))  # not a view of them all
                run.first_grid = _chunk_grid(run, 0, min(CHUNK, run.n))
                run.hand.forget()
            return measured
        if self.measured is not None:
            return self.measured[a:k1]
        return run.sens.base.measure(run.hand, times, run.rngs[0])


def chunked_sensing(sensing) -> bool:
    """Whether the loop measures ``sensing``'s base chunk by chunk (:class:`_PlanStream`):
    an ideal :class:`~itd_pin.control.sensing.measured.BaseSensor` (the true motion at
    ``t − delay``, no random draw); any other is measured whole."""
    return type(sensing) is BaseSensor and sensing.ideal


def _batch(motion, name: str, times: np.ndarray, offset: float = 0.0) -> BodyState:
    """``motion``'s states at ``times + offset`` [s], batched."""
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


def _shifted(control, k0: int):
    """``control`` of the run's samples for a chunk's engine, which counts from 0 at ``k0``."""
    return lambda k, q, v: control(k0 + k, q, v)


def _chunk_stepper(run: _Run, k0: int, c: int, bar) -> Stepper:
    """The :class:`~itd_pin.simulation.engine.Stepper` of samples ``k0 .. k0 + c - 1``: the
    hand's motion on their part of the plant's half-step grid (:func:`_chunk_grid`), the
    states' times the run's own (``k · T + j · h``, as one run from t = 0 computes them)."""
    pl, s, ts = run.plant, run.substeps, run.ctrl.config.sample_time
    grid = run.first_grid if k0 == 0 and run.first_grid is not None else _chunk_grid(run, k0, c)
    engine = Stepper(
        pl, c, s, ts, check_block(pl), _stroke_hint, base_motion=run.base, grid=grid,
        bar=bar, start=k0 * ts,
    )  # fmt: skip
    engine.times = (np.arange(k0, k0 + c) * ts)[:, None] + pl.config.step * np.arange(1, s + 1)
    return engine


def _chunk_grid(run: _Run, k0: int, c: int):
    """The hand's motion (``Plant.base_grid`` of ``run.hand``) at the half-step grid's rows
    of samples ``k0 .. k0 + c - 1``: ``step / 2 · (2 k0 s .. 2 (k0 + c) s)``, the values of
    ``Plant.grid_times`` of the whole run at those rows; ``None`` for a fixed root, or where
    the motion is invalid (the step that reaches the sample reports it)."""
    if not run.plant.hand_held:
        return None
    try:
        return run.plant.base_grid(run.hand, _grid_times(run, k0, c))
    except ItdError:
        return None


def _grid_times(run: _Run, k0: int, c: int) -> np.ndarray:
    """[s] the half-step grid's instants of samples ``k0 .. k0 + c - 1``."""
    s = run.substeps
    return 0.5 * run.plant.config.step * np.arange(2 * k0 * s, 2 * (k0 + c) * s + 1)


def _plan_rows(plan: Plan, k0: int, k1: int, parts: bool = False) -> Plan:
    """The plan's samples ``k0 .. k1 - 1`` (views; its components with ``parts``)."""
    return Plan(
        q_d=plan.q_d[k0:k1], qd_d=plan.qd_d[k0:k1], mass_matrix=plan.mass_matrix[k0:k1],
        feedforward=plan.feedforward[k0:k1],
        components={k: c[k0:k1] for k, c in plan.components.items()} if parts else {},
    )  # fmt: skip


def _control(run: _Run, fpd_out: list):
    """The controller of sample ``k``: ``control(k, q, v) -> force`` from the plant's state:
    the actuators' encoders, PD + feed-forward (``Controller.pd_law``), the clip at the
    actuators' limit with ``saturate`` (``fpd_out = [array, k0, plan]``: the chunk's plan
    from sample ``k0`` on, and its PD part recorded at row ``k - k0`` of the array)."""
    pl, encoders, rng = run.plant, run.sens.actuators, run.rngs[1]
    ideal = encoders.ideal
    limit = pl.chain.limits.force if run.saturate else None
    late = run.ctrl.config.computation_samples  # the PD reads the encoders this late
    readings: deque = deque(maxlen=late + 1)  # the last late + 1 readings
    bound = [None, None, None]  # the plan the law is bound to, the law, its feed-forward

    def control(k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        fpd, k0, plan = fpd_out
        if bound[0] is not plan:
            bound[:] = plan, run.ctrl.pd_law(plan), plan.feedforward
        qa, va = pl.actuators(q, v)
        if not ideal:
            qa, va = encoders.measure(qa, va, rng)
        if late:  # a FIFO, the first reading standing in until it fills (as the plan's)
            readings.append((qa, va))
            qa, va = readings[max(len(readings) - 1 - late, 0)]
        f_pd = bound[1](k - k0, qa, va)
        fpd[k - k0] = f_pd
        force = f_pd + bound[2][k - k0]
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
    """The hand's motion evaluated once for the run (:class:`SampledMotion`): at the first
    chunk's part of the plant's half-step grid (:func:`_chunk_grid`), the base sensing's
    sample instants and t = 0 (the grid's first instant), in one call; ``run.hand`` serves
    them to the first chunk's steps, the sensing and the initial state, and evaluates each
    later chunk's grid when it comes (every instant once)."""
    sample_times = getattr(run.sens.base, "sample_times", None)
    c = min(CHUNK, run.n)
    times = run.times[: c + 1] if chunked_sensing(run.sens.base) else run.times
    sensed = sample_times(run.base, times) if callable(sample_times) else None
    run.hand = SampledMotion(run.base, _grid_times(run, 0, c), sensed)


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


def _result(run: _Run, kept: Kept, rec: Record, rows=None):
    """The recorded series (poses and actuators from the recorded states, in one pass),
    the settings and the metrics' inputs. ``rows``: the samples ``rec`` and ``kept`` (the
    desired tool poses and the plan's rows) hold (default: the first ``len(rec.q)``)."""
    pl = run.plant
    m = rec.q.shape[0]
    rows = slice(0, m) if rows is None else rows
    tool_in_world, base_in_world = pl.pose_series(rec.q)
    actuators = pl.actuator_series(rec.q, rec.v)
    error = pose_error(tool_in_world, kept.desired)
    series = (tool_in_world, kept.desired, base_in_world, error, *actuators)
    return _series(run, kept, rows, series, rec, rec.q)


def _metrics_only(run: _Run, sink: DecimatedRecord) -> SimulationResult:
    """Every sample's result as far as its metrics read it (what ``sink`` kept as the
    chunks ended: the tool error, the tool's positions for the circle test, the actuators
    and forces, the feed-forward); no poses kept, no references (the metrics read none)."""
    m = sink.error.shape[0]
    eye = np.broadcast_to(np.eye(4), (m, 4, 4))
    series = (sink.tool_view(), eye, eye, sink.error, sink.actuator_q, sink.actuator_qd)
    rec = Record(None, None, sink.res, sink.f, sink.fpd)
    no_refs = np.broadcast_to(np.nan, sink.ff.shape)
    kept = Kept(None, no_refs, sink.ff, {})
    return _series(run, kept, slice(0, m), series, rec, None)


def _series(run, kept: Kept, rows, series, rec, q) -> SimulationResult:
    """The :class:`SimulationResult` of the sample ``rows``: ``series`` its tool, desired
    and base poses, tool error and actuator positions and velocities; ``rec`` its
    residuals and forces; ``kept`` the plan's rows."""
    tool, desired, base, error, actuator_q, actuator_qd = series
    return SimulationResult(
        time=run.times[rows],
        tool_in_world=tool,
        tool_desired=desired,
        base_in_world=base,
        tool_error=error,
        actuator_q=actuator_q,
        actuator_qd=actuator_qd,
        q_d=kept.q_d,
        force=rec.f,
        force_pd=rec.fpd,
        force_ff=kept.feedforward,
        ff_components=dict(kept.components),
        closure_residual=rec.res,
        settings=_settings(run),
        status="ok",
        q=q,
    )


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
