"""The stepping engine, :mod:`itd_pin.simulation.engine`: the one block policy (the states
checked every :data:`~itd_pin.simulation.engine.CHECK_EVERY` samples on the compiled plant,
every sample on the Python one), the one clip, each sample's rows of the half-step grid.

The engine's drivers against the step-by-step reference (the same run, failures at the
same state) are ``tests/simulation/test_simulate_loop.py``'s."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import BodyState, motion
from itd_pin.simulation import engine, loop
from itd_pin.simulation.engine import _sample_rows, check_block, clip_forces
from itd_pin.simulation.plant import Plant, PlantConfig


def test_the_block_policy_is_the_engines():
    """One block constant for both runs: the old names read it, with a warning naming it."""
    from itd_pin.simulation import plant as plant_module

    for module, old in ((plant_module, "CHECK_BLOCK"), (loop, "CHECK_EVERY")):
        with pytest.warns(DeprecationWarning, match="engine.CHECK_EVERY"):
            assert getattr(module, old) == engine.CHECK_EVERY


def _checked_blocks(monkeypatch, plant: Plant, n_steps: int) -> tuple[list[int], list[int]]:
    """The sizes of the chain's ``check_states`` calls and of the stroke checks over a
    ``Plant.simulate`` run of ``n_steps`` steps (one step a sample), in order."""
    sizes, strokes = [], []
    check, violation = plant.chain.check_states, plant.stroke_violation

    def counted_check(q, t):
        sizes.append(len(q))
        return check(q, t)

    def counted_stroke(q):
        strokes.append(len(q))
        return violation(q)

    monkeypatch.setattr(plant.chain, "check_states", counted_check)
    monkeypatch.setattr(plant, "stroke_violation", counted_stroke)
    robot = plant.robot
    base = motion.sine("x", 1e-3, 5.0)
    home = BodyState.at_rest(robot.params.tool_home_in_base)
    q0, v0 = plant.initial_state(home, base.state(0))
    hold = robot.actuator_forces(home, BodyState.at_rest(np.eye(4))).total  # the static forces
    act_q, act_v = plant.chain.actuated_q, plant.chain.actuated_v

    def forces(t, q, v):  # a stiff PD about the start keeps every actuator inside its stroke
        return hold - 3000.0 * (q[act_q] - q0[act_q]) - 60.0 * v[act_v]

    res = plant.simulate(base, forces, n_steps * plant.config.step, q0, v0)
    assert res.ok and res.q.shape[0] == n_steps + 1
    return sizes, strokes


@pytest.mark.parametrize("every", [engine.CHECK_EVERY, 7])
def test_the_compiled_plant_is_checked_every_check_every_samples(robot, monkeypatch, every):
    """On the compiled plant the states are checked in blocks of CHECK_EVERY samples (the
    chain's check_states over the block's states, the stroke over its samples' ends),
    then the rest; with BLOCK_CHECKS off, and on the Python plant, after every sample."""
    monkeypatch.setattr(engine, "CHECK_EVERY", every)
    n = 2 * every + 3
    compiled = Plant(robot, PlantConfig(step=1e-3))
    assert check_block(compiled) == every
    assert _checked_blocks(monkeypatch, compiled, n) == ([every, every, 3],) * 2
    monkeypatch.setattr(engine, "BLOCK_CHECKS", False)
    assert check_block(compiled) == 1
    assert _checked_blocks(monkeypatch, compiled, 9) == ([1] * 9,) * 2
    monkeypatch.setattr(engine, "BLOCK_CHECKS", True)
    python = Plant(robot, PlantConfig(step=1e-3, backend="python"))
    assert check_block(python) == 1
    assert _checked_blocks(monkeypatch, python, 5) == ([1] * 5,) * 2


def test_the_closed_loop_is_checked_in_blocks_of_check_every_samples(robot, monkeypatch):
    """simulate() on the compiled plant (the native block loop and sample by sample): the
    chain's check_states sees each block of 7 samples' 2 plant steps at once."""
    monkeypatch.setattr(engine, "CHECK_EVERY", 7)
    plant = Plant(robot, PlantConfig(step=5e-4))
    sizes = []
    check = plant.chain.check_states
    monkeypatch.setattr(
        plant.chain, "check_states", lambda q, t: sizes.append(len(q)) or check(q, t)
    )
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    for native in (True, False):
        monkeypatch.setattr(loop, "_NATIVE_LOOP", native)
        sizes.clear()
        simulate_run = loop.simulate(robot, motion.sine("x", 1e-3, 5.0), tool, plant=plant,
                                     duration=0.016)  # fmt: skip
        assert simulate_run.time.size == 17 and sizes == [14, 14, 4], native


def test_clip_forces_bounds_each_actuator_at_its_own_limit():
    """Inside the bounds a force is untouched, bit for bit; outside it is the bound, with
    its sign; an infinite limit never clips."""
    limit = np.array([1.0, 2.5, np.inf])
    force = np.array([[0.3, -2.4, 1e9], [1.5, -3.0, -1e9], [-1.0, 2.5, 0.0]])
    out = clip_forces(force, limit)
    assert out.tolist() == [[0.3, -2.4, 1e9], [1.0, -2.5, -1e9], [-1.0, 2.5, 0.0]]
    assert np.array_equal(out[0], force[0]) and force[1, 0] == 1.5  # the input untouched


def test_each_samples_rows_are_its_slice_of_the_grid_sharing_its_ends():
    """Sample k's rows of the half-step grid are rows 2 k s .. 2 (k + 1) s (s steps each);
    its last row is the next sample's first, views that cannot be written."""
    n, s = 4, 3
    g = np.arange((2 * n * s + 1) * 2, dtype=float).reshape(-1, 2)
    rows = _sample_rows(g, n, s)
    assert rows.shape == (n, 2 * s + 1, 2)
    for k in range(n):
        assert np.array_equal(rows[k], g[2 * k * s : 2 * (k + 1) * s + 1])
    assert np.array_equal(rows[0, -1], rows[1, 0]) and np.shares_memory(rows, g)
    with pytest.raises(ValueError):
        rows[0, 0, 0] = 1.0
