"""``simulate(record_every=K)``: the series keep every K-th controller sample (and the
last), the same run's samples bit for bit, and the metrics stay the full-rate signal's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation import loop
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig
from itd_pin.simulation.result import SimulationResult

SERIES = (*SimulationResult._ARRAYS, "q")


def _run(robot, every=None, **kw):
    weak = dataclasses.replace(robot.params, actuator_force_limit=3.0)  # saturates
    tool = motion.CirclePath(robot.params.tool_home_in_base, 2e-3, 0.05, 0.05)
    extra = {} if every is None else {"record_every": every}
    return simulate(
        robot, motion.sine("x", 1e-3, 5.0), tool, ControllerConfig(omega=40.0),
        Sensors(BaseSensor(1e-3)), PlantConfig(chain_options={"params": weak}, step=1e-3),
        0.25, saturate=True, **extra, **kw,
    )  # fmt: skip


@pytest.fixture(scope="module")
def full(robot):
    with pytest.warns(Warning):
        return _run(robot)


def test_record_every_1_is_the_default_run_bit_for_bit(robot, full):
    with pytest.warns(Warning):
        one = _run(robot, 1)
    for name in SERIES:
        assert np.array_equal(getattr(one, name), getattr(full, name)), name
    assert one.full_rate is None and "record_every" not in one.settings
    assert one.metrics() == full.metrics() and one.settings == full.settings


@pytest.mark.parametrize("every", [7, 50, 251])
def test_decimated_series_are_the_full_runs_rows_and_metrics_its_own(
    robot, full, every, monkeypatch
):
    monkeypatch.setattr(loop, "CHUNK", 64)  # the loop in 4 chunks (the full run in one)
    with pytest.warns(Warning) as caught:
        dec = _run(robot, every)
    n = full.time.size  # 251 samples: 0.25 s at 1 ms
    rows = sorted({*range(0, n, every), n - 1})
    for name in SERIES:
        assert np.array_equal(getattr(dec, name), getattr(full, name)[rows]), name
    for name, comp in dec.ff_components.items():
        assert np.array_equal(comp, full.ff_components[name][rows]), name
    assert dec.time.size == len(rows) and dec.time[0] == 0.0 and dec.time[-1] == full.time[-1]
    # the printed numbers: the full-rate signal's, exactly
    assert dec.metrics() == full.metrics()
    assert dec.metrics()["circle"] == full.metrics()["circle"]
    assert dec.saturated_fraction() == full.saturated_fraction() > 0
    assert dec.settings == {**full.settings, "record_every": every}
    assert any("saturated" in str(w.message) for w in caught)


@pytest.mark.parametrize("chunk", [1, 64, 250])
def test_the_loop_in_chunks_is_the_run_in_one_bit_for_bit(robot, full, chunk, monkeypatch):
    """The chunk size changes nothing: the hand's grid rows, the plan's rows and the states
    handed on at each chunk's end are the one-chunk run's (a chunk of 250 leaves one
    sample for the second; the Python loop below holds the sample-by-sample path)."""
    monkeypatch.setattr(loop, "CHUNK", chunk)
    with pytest.warns(Warning):
        one = _run(robot, 1)
    for name in SERIES:
        assert np.array_equal(getattr(one, name), getattr(full, name)), name
    assert one.metrics() == full.metrics()


def test_decimated_arrays_are_k_times_smaller(robot, full):
    with pytest.warns(Warning):
        dec = _run(robot, 50)
    size = sum(getattr(full, name).nbytes for name in SERIES)
    assert sum(getattr(dec, name).nbytes for name in SERIES) * 40 < size


@pytest.mark.parametrize("bad", [0, -1, 1.5, 2.0, True, "2"])
def test_a_bad_record_every_is_refused_by_name(robot, bad):
    with pytest.raises(InvalidInputError, match=r"record_every.*integer >= 1"):
        _run(robot, bad)


def test_cli_record_every_writes_the_rows_and_prints_the_full_rate_summary(tmp_path, capsys):
    from itd_pin.cli import main

    out = {}
    for every in (1, 10):
        path = tmp_path / f"k{every}.csv"
        argv = ["simulate", "--duration", "0.2", "--csv", str(path)]
        assert main([*argv, "--record-every", str(every)]) == 0
        printed = capsys.readouterr().out
        out[every] = (printed.splitlines()[:-1], path.read_text().splitlines())
    (lines1, csv1), (lines10, csv10) = out[1], out[10]
    assert lines10 == lines1 and len(lines1) >= 3  # the summary (not the "wrote" line)
    rows = sorted({*range(0, len(csv1) - 1, 10), len(csv1) - 2})
    assert csv10 == [csv1[0], *(csv1[1 + r] for r in rows)]
