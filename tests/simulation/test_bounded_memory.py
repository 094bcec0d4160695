"""Issue 26, bounded resources: ``simulate()`` runs its loop in chunks and keeps, with
``record_every=K``, only the recorded samples' states, so that what the loop and the
result hold falls with K by what the arithmetic of the record says."""

from __future__ import annotations

import tracemalloc

import pytest

from itd_pin import motion
from itd_pin.simulation import loop
from itd_pin.simulation._record import METRIC_FLOATS, footprint
from itd_pin.simulation.loop import simulate


def _loop_peak(robot, every: int, duration: float, monkeypatch) -> float:
    """[B] tracemalloc's peak from the plan's end to the result, above what the run held
    when its plan was made (the plan and its inputs are full-rate at any K)."""
    plan, marks = loop._plan, []

    def planned(run):
        out = plan(run)
        tracemalloc.reset_peak()
        marks.append(tracemalloc.get_traced_memory()[0])
        return out

    monkeypatch.setattr(loop, "_plan", planned)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    base = motion.sine("x", 1e-3, 5.0)
    simulate(robot, base, tool, duration=0.05, record_every=every)  # caches
    marks.clear()
    tracemalloc.start()
    try:
        result = simulate(robot, base, tool, duration=duration, record_every=every)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert result.time.size == (duration * 1e3 + 1 if every == 1 else -(-10_000 // every) + 1)
    return peak - marks[0]


@pytest.mark.slow
def test_the_loops_peak_falls_with_record_every_by_the_records_bytes(robot, monkeypatch):
    """10 s of the ITD II (10 001 samples), the loop in chunks of 500: at K = 1 the record
    (each sample's q, v, residual, the forces and PD forces: ``nq + nv + 1 + 2 na`` floats)
    and then the result's own arrays (tool and base poses, tool error, actuators:
    ``38 + 2 na``) are all held at once; at K = 100 only what the metrics read of every
    sample (``METRIC_FLOATS + 4 na``) and the recorded rows. The peak falls by at least
    the difference times the samples, less the recorded rows' share (the old loop, with
    its full-rate states and grid, fell by 2 MB of 24 at 60 s)."""
    monkeypatch.setattr(loop, "CHUNK", 500)
    peaks = {k: _loop_peak(robot, k, 10.0, monkeypatch) for k in (1, 100)}
    chain = robot.closed_chain(None)
    nq, nv, na = chain.model.nq, chain.model.nv, chain.n_actuated
    samples = 10_001
    held_at_1 = nq + nv + 1 + 2 * na + 38 + 2 * na
    held_at_100 = METRIC_FLOATS + 4 * na
    recorded = footprint(nq, nv, na, 100).per_recorded * (samples // 100 + 1)
    bound = 8.0 * ((held_at_1 - held_at_100) * samples - recorded)
    assert bound > 5e6  # 7 MB: what the test can see
    assert peaks[1] - peaks[100] >= bound, (peaks, bound)
