"""The hand's motion evaluated once per run: :mod:`itd_pin.simulation.hand`'s
:class:`~itd_pin.simulation.hand.SampledMotion`, and the runs that evaluate it once
(:func:`~itd_pin.simulation.loop.simulate`, :meth:`Plant.simulate
<itd_pin.simulation.plant.Plant.simulate>`, on either backend)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation import loop
from itd_pin.simulation.hand import SampledMotion
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig
from itd_pin.state import BodyState, root_coordinates


def tool_at_home(robot):
    return motion.StaticPose(robot.params.tool_home_in_base)


class Counted:
    """A motion that counts its evaluations: ``state`` always, ``states`` (one batch) when
    the wrapped motion has it."""

    def __init__(self, inner, batched: bool) -> None:
        self.inner, self.max_frequency = inner, inner.max_frequency
        self.calls = {"state": 0, "states": 0}
        if batched:
            self.states = self._states

    def state(self, t):
        self.calls["state"] += 1
        return self.inner.state(t)

    def _states(self, times):
        self.calls["states"] += 1
        return self.inner.states(times)


@pytest.mark.parametrize("backend", ["compiled", "python"])
@pytest.mark.parametrize("batched", [True, False])
def test_the_hands_motion_is_evaluated_once_per_run(robot, batched, backend):
    """simulate() evaluates the base motion once, on either backend: one states() call for
    the plant's half-step grid, the sensing's instants (t - delay) and t = 0 together (was
    three: the grid, the sensing, the initial state; the Python plant's steps evaluated
    their own stages); a motion without states() once per instant."""
    base = Counted(motion.sine("x", 1e-3, 12.0), batched)
    n, substeps = 50, 4  # 1 ms samples, 0.25 ms plant steps
    plant = PlantConfig(step=2.5e-4, backend=backend)
    simulate(robot, base, tool_at_home(robot), plant=plant, duration=0.05)
    instants = (2 * n * substeps + 1) + (n + 1)  # the half-step grid, the sensed samples
    assert base.calls == (
        {"state": 0, "states": 1} if batched else {"state": instants, "states": 0}
    )


@pytest.mark.parametrize("batched", [True, False])
def test_a_run_in_chunks_evaluates_each_instant_once(robot, batched, monkeypatch):
    """simulate() in chunks (issue 26: the grid and the plan of one chunk at a time): the
    first chunk's grid with its sensing's instants in one call, each later chunk's grid in
    one more and its sensing's instants in another (the plan's: the chunk's samples, the
    next chunk's first and the controller's ``plan_overlap`` samples before them); a motion
    without states() once per instant, but for the plans' overlaps."""
    monkeypatch.setattr(loop, "CHUNK", 16)
    base = Counted(motion.sine("x", 1e-3, 12.0), batched)
    n, substeps = 50, 4
    simulate(robot, base, tool_at_home(robot), plant=PlantConfig(step=2.5e-4), duration=0.05)
    chunks = -(-n // 16)
    overlap = 2  # the default controller's: no delay, two backward differences
    # each chunk's grid shares its first instant with the previous chunk's last; each later
    # chunk's plan re-reads the overlap and the sample the chunk before ended on
    instants = (2 * n * substeps + 1) + (chunks - 1) + (n + 1) + (chunks - 1) * (overlap + 1)
    assert base.calls == (
        {"state": 0, "states": 2 * chunks - 1} if batched else {"state": instants, "states": 0}
    )


@pytest.mark.parametrize("batched", [True, False])
def test_the_hand_evaluated_once_is_what_each_part_evaluated(robot, batched):
    """What the run hands on (loop._setup: the compiled plant's root grid, the sensing's
    measured states, the initial state) is bit for bit what each evaluated for itself."""
    base = motion.sine("x", 1e-3, 12.0)
    raw = base if batched else Counted(base, False)
    sensors = Sensors(BaseSensor(2e-3))
    run = loop._setup(
        robot, raw, tool_at_home(robot), None, sensors, PlantConfig(step=2.5e-4), 0.05, 0,
        None, False,
    )  # fmt: skip
    grid_times = 1.25e-4 * np.arange(2 * run.n * run.substeps + 1)
    for kept, own in zip(
        loop._chunk_grid(run, 0, run.n), run.plant.base_grid(raw, grid_times), strict=True
    ):
        assert np.array_equal(kept, own)
    rng = np.random.default_rng
    a, b = (
        sensors.base.measure(run.hand, run.times, rng(1)),
        sensors.base.measure(raw, run.times, rng(1)),
    )
    for name in ("pose", "twist", "acceleration"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
        assert np.array_equal(getattr(run.hand.state(0.0), name), getattr(raw.state(0.0), name))


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_plant_simulate_evaluates_the_hand_once_and_reads_its_rows(robot, backend):
    """Plant.simulate on either backend: one states() call for the run's half-step grid (the
    Python steps evaluated their own stages before: 2 state() calls a step); the steps read
    the grid's rows, so a run handed the motion or its rows is the same run, bit for bit."""
    from itd_pin.simulation.plant import Plant

    pl = Plant(robot, PlantConfig(step=1e-3, backend=backend))
    base = Counted(motion.sine("x", 1e-3, 12.0), True)
    q0, v0 = pl.initial_state(tool_at_home(robot).state(0.0), base.inner.state(0.0))
    force = np.full(6, 0.3)
    res = pl.simulate(base, force, 0.02, q0, v0)
    assert base.calls == {"state": 0, "states": 1} and res.ok
    grid = pl.base_grid(base.inner, pl.grid_times(5))
    q, v, _ = pl.advance(q0, v0, 0.0, force, None, 5, grid)
    assert np.array_equal(q, res.q[5]) and np.array_equal(v, res.v[5])


class _BadAfter:
    """A motion without states() whose twist is NaN after ``t_bad`` [s]."""

    max_frequency = 2.0

    def __init__(self, t_bad: float) -> None:
        self.t_bad, self.calls = t_bad, 0

    def state(self, t):
        self.calls += 1
        twist = np.zeros(6)
        if t > self.t_bad:
            twist[0] = np.nan
        return BodyState(np.eye(4), twist, np.zeros(6))


def test_the_kept_instants_are_served_and_any_others_evaluated():
    """``states`` of exactly one of the instants is its slice of the one evaluation (no new
    call); other instants, and ``state`` away from t = 0, ask the motion; every other
    attribute is the motion's."""
    base = Counted(motion.sine("x", 1e-3, 12.0), True)
    grid, sensed = 1e-4 * np.arange(11), 1e-3 * np.arange(3) - 1e-3
    hand = SampledMotion(base, grid, None, sensed)
    assert base.calls == {"state": 0, "states": 1} and hand.batched
    for times in (grid, sensed):
        kept = hand.states(times)
        own = base.inner.states(times)
        assert np.array_equal(kept.pose, own.pose) and np.array_equal(kept.twist, own.twist)
    assert base.calls["states"] == 1
    assert np.array_equal(hand.state(0.0).acceleration, base.inner.state(0.0).acceleration)
    assert base.calls == {"state": 0, "states": 1}
    hand.states(grid[:5])  # not one of the instants: evaluated
    hand.state(1e-4)
    assert base.calls == {"state": 1, "states": 2}
    assert hand.max_frequency == 12.0
    kept = hand.root_coordinates(grid)
    for a, b in zip(kept, root_coordinates(base.inner.states(grid)), strict=True):
        assert np.array_equal(a, b)


def test_a_failed_evaluation_keeps_nothing_and_each_caller_asks_the_motion():
    """An invalid state anywhere: nothing is kept (``samples`` None), ``states`` and
    ``root_coordinates`` evaluate the motion and raise in the motion's words."""
    base = _BadAfter(5e-4)
    grid = 1e-4 * np.arange(11)
    hand = SampledMotion(base, grid)
    assert hand.samples is None and not hand.batched
    assert base.calls == 7  # the evaluation stopped at the first invalid state (t = 6e-4 s)
    early = hand.states(grid[:5])  # valid instants still served, evaluated now
    assert early.batch_size == 5 and base.calls == 12
    with pytest.raises(InvalidInputError, match="twist"):
        hand.root_coordinates(grid)
