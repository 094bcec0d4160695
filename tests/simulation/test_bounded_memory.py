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


def _peak(robot, every: int, duration: float) -> float:
    """[B] tracemalloc's peak over a run of ``duration`` [s] (the ITD II, a shaken base,
    ideal sensing with the paper's delay: the base measured chunk by chunk), above what
    the process held before it (the caches warmed by a short run first)."""
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    base = motion.sine("x", 1e-3, 5.0)
    simulate(robot, base, tool, duration=0.05, record_every=every)  # caches
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        result = simulate(robot, base, tool, duration=duration, record_every=every)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    samples = round(duration * 1e3) + 1
    assert result.time.size == (samples if every == 1 else -(-(samples - 1) // every) + 1)
    return peak - start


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
    peaks = {k: _peak(robot, k, 10.0) for k in (1, 100)}
    chain = robot.closed_chain(None)
    nq, nv, na = chain.model.nq, chain.model.nv, chain.n_actuated
    samples = 10_001
    held_at_1 = nq + nv + 1 + 2 * na + 38 + 2 * na
    held_at_100 = METRIC_FLOATS + 5 * na
    recorded = footprint(nq, nv, na, 100).per_recorded * (samples // 100 + 1)
    bound = 8.0 * ((held_at_1 - held_at_100) * samples - recorded)
    assert bound > 5e6  # 7 MB: what the test can see
    assert peaks[1] - peaks[100] >= bound, (peaks, bound)


@pytest.mark.slow
def test_the_peak_at_fixed_k_grows_only_by_what_the_metrics_read(robot, monkeypatch):
    """The plan made chunk by chunk (issue 26): at K = 1000 a run of 40 s (40 001 samples)
    peaks above one of 10 s by no more than the arithmetic's full-rate share of the 30 000
    more samples (``footprint(...).per_sample``: the time, what the metrics read, the
    feed-forward; 42 floats on the ITD II) and its 30 more recorded rows, with the
    estimate's margin; the plan of the whole run (~190 floats a sample while planning,
    54 kept) would add three times that."""
    monkeypatch.setattr(loop, "CHUNK", 1000)
    peaks = {d: _peak(robot, 1000, d) for d in (10.0, 40.0)}
    chain = robot.closed_chain(None)
    nq, nv, na = chain.model.nq, chain.model.nv, chain.n_actuated
    print_ = footprint(nq, nv, na, 1000, 1, False, False)
    assert print_.per_sample == 1 + METRIC_FLOATS + 5 * na
    grown = peaks[40.0] - peaks[10.0]
    bound = 1.5 * print_.bytes(30_000, 30, 0)
    assert 2 * bound < 8.0 * 190 * 30_000  # the whole plan's share would not fit
    assert grown <= bound, (peaks, bound)
