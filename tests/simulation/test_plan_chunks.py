"""simulate() makes the controller's plan chunk by chunk (issue 26, bounded resources):
the plan of each chunk of :data:`~itd_pin.simulation.loop.CHUNK` samples, from the desired
tool and the measured base of its samples and the ``plan_overlap`` samples before them, the
generic chain's IK chains started from the previous chunk's solutions, is bit for bit the
whole run's one batch (``Controller.plan``)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.feedforward import pinocchio as ff_pinocchio
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.model.chain import ClosedChain
from itd_pin.simulation import loop
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig
from itd_pin.simulation.result import SimulationResult

SERIES = (*SimulationResult._ARRAYS, "q")
DURATION = 0.25  # 251 samples at 1 ms

# the timing paths every chunk must carry: path delays (a FIFO of 2 and 3 samples with the
# computation delay), delay compensation, the lead and the compensated hold's half sample
# (two chained extrapolations), gravity from the reference path (a third IK chain)
TIMING = {
    "reference_delay": 1e-3,
    "feedforward_delay": 2e-3,
    "computation_delay": 1e-3,
    "delay_compensation": 2e-3,
    "ff_lead": 1e-3,
    "gravity_path": "reference",
    "hold": "compensated",
}


def _case(name: str):
    chain = ClosedChain.example(name)
    home = chain.workspace.home
    base = motion.sine("x", 1e-3, 5.0) if chain.root == "free" else None
    tool = motion.CirclePath(home, radius=2e-3, speed=0.05)
    return chain, base, tool


def _run(name: str, noise: float = 0.0):
    chain, base, tool = _case(name)
    sensing = BaseSensor(1e-3, accel_noise=noise, gyro_noise=noise / 5)
    sensors = Sensors(sensing) if base is not None else None
    return simulate(
        chain, base, tool, ControllerConfig(**TIMING), sensors, PlantConfig(step=1e-3),
        DURATION,
    )  # fmt: skip


CASES = [("gough-stewart", 0.0), ("gough-stewart", 0.05), ("delta", 0.0)]


@pytest.fixture(scope="module")
def one_chunk():
    """Each case run in one chunk (the run is shorter than CHUNK)."""
    assert DURATION / 1e-3 < loop.CHUNK
    return {case: _run(*case) for case in CASES}


@pytest.mark.slow
@pytest.mark.parametrize("chunk", [1, 64, 250])
@pytest.mark.parametrize("case", CASES, ids=["hand-held", "hand-held-noisy", "fixed-root"])
def test_the_plan_in_chunks_is_the_plan_in_one_bit_for_bit(one_chunk, case, chunk, monkeypatch):
    """A hand-held Gough-Stewart (its base measured chunk by chunk, and with accelerometer
    noise, drawn for the whole run in one generator's order) and a fixed-root Delta, a
    moving tool (an IK per sample), every timing path: chunks of 1, 64 and 250 samples (250
    leaves one for the second) give the one-chunk run's every series."""
    monkeypatch.setattr(loop, "CHUNK", chunk)
    run = _run(*case)
    full = one_chunk[case]
    for name in SERIES:
        assert np.array_equal(getattr(run, name), getattr(full, name)), name
    assert run.metrics() == full.metrics()


def test_plan_rows_are_the_plans_rows_bit_for_bit():
    """Controller.plan_rows of samples k0 .. k1 - 1 from the inputs' rows
    k0 - plan_overlap .., the IK chains warm-started from the previous chunk's solutions,
    equals the rows of Controller.plan of the whole batch."""
    chain, base, tool = _case("gough-stewart")
    ctrl = Controller(chain, ControllerConfig(**TIMING))
    times = np.arange(40) * 1e-3
    lead = ctrl.config.feedforward_lead
    tool_s, tool_l = motion.sample(tool, times), motion.sample(tool, times + lead)
    measured = BaseSensor(1e-3).measure(base, times, np.random.default_rng(0))
    whole = ctrl.plan(tool_s, measured, tool_l)
    warm = ff_pinocchio.WarmStarts()
    bounds = [0, 7, 8, 23, 40]
    for k0, k1 in itertools.pairwise(bounds):
        a = max(0, k0 - ctrl.plan_overlap)
        warm.tail = 0
        with ff_pinocchio.warm_starts(warm):
            part = ctrl.plan_rows(tool_s[a:k1], measured[a:k1], tool_l[a:k1], k0 - a)
        warm.next_chunk()
        for name in ("q_d", "qd_d", "mass_matrix", "feedforward"):
            assert np.array_equal(getattr(part, name), getattr(whole, name)[k0:k1]), name
    assert ctrl.plan_overlap == 2 + 1 + 2  # the feed-forward's FIFO (2 + 1) + 2 differences
