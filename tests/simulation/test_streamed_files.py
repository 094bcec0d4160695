"""Issue 26: ``SimulationResult.save_csv``/``save_npz`` stream to a temporary file beside
the target (the CSV in blocks of rows, the NPZ array by array), renamed at the end: the
CSV's bytes are what the whole-text writer gave, the NPZ's arrays the result's, and a
failure or Ctrl-C in the middle leaves the user's file as it was and nothing beside it."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.exceptions import OutputWriteError
from itd_pin.motion import AXES
from itd_pin.simulation import result as result_module
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.result import SimulationResult


@pytest.fixture(scope="module")
def run(robot):
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    return simulate(robot, motion.sine("x", 1e-3, 5.0), tool, duration=0.25)


def _whole_text_csv(res: SimulationResult) -> bytes:
    """The CSV as the writer before issue 26 made it: one np.savetxt of every row."""
    n_a = res.actuator_q.shape[1]
    cols = ["t", *(f"err_{a}" for a in AXES), *(f"base_{a}" for a in ("x", "y", "z"))]
    for prefix in ("q", "q_d", "F", "F_ff"):
        cols += [f"{prefix}{i}" for i in range(n_a)]
    data = np.column_stack(
        [res.time, res.tool_error, res.base_in_world[:, :3, 3], res.actuator_q, res.q_d,
         res.force, res.force_ff]
    )  # fmt: skip
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    return buf.getvalue().encode("utf-8")


@pytest.mark.parametrize("block", [7, 251, 4096])
def test_the_streamed_csv_is_the_whole_text_byte_for_byte(run, tmp_path, monkeypatch, block):
    monkeypatch.setattr(result_module, "CSV_ROWS", block)  # 36 blocks, one, one
    path = run.save_csv(tmp_path / "run.csv")
    assert path.read_bytes() == _whole_text_csv(run)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


def test_the_streamed_npz_holds_the_results_arrays(run, tmp_path):
    path = run.save_npz(tmp_path / "run.npz")
    back = SimulationResult.load_npz(path)
    for name in SimulationResult._ARRAYS:
        assert np.array_equal(getattr(back, name), getattr(run, name)), name
    for name, part in run.ff_components.items():
        assert np.array_equal(back.ff_components[name], part), name
    assert back.settings == json.loads(json.dumps(run.settings))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]


def _fail_on(call: int, error: BaseException, folder, seen: list):
    """A stand-in that raises ``error`` on its ``call``-th call, else calls through; when it
    raises, ``seen`` gets the sizes of the temporary files in ``folder``."""
    calls = []

    def wrap(real):
        def inner(*args, **kwargs):
            calls.append(1)
            if len(calls) == call:
                seen.extend(p.stat().st_size for p in folder.glob(".*.tmp"))
                raise error
            return real(*args, **kwargs)

        return inner

    return wrap


@pytest.mark.parametrize("error", [KeyboardInterrupt(), OSError(28, "No space left on device")])
@pytest.mark.parametrize("kind", ["csv", "npz"])
def test_a_failure_midway_leaves_the_old_file_and_nothing_else(
    run, tmp_path, monkeypatch, kind, error
):
    """Ctrl-C (or a full disk) after part of the file was written (it is on disk, in a
    temporary file beside the target: streamed, not held whole): the existing file is
    untouched, no temporary file is left, a full disk is one OutputWriteError."""
    target = tmp_path / f"run.{kind}"
    target.write_bytes(b"the user's file")
    seen: list = []
    wrap = _fail_on(3, error, tmp_path, seen)
    if kind == "csv":
        monkeypatch.setattr(result_module, "CSV_ROWS", 50)  # the third of six blocks fails
        monkeypatch.setattr(result_module.np, "savetxt", wrap(np.savetxt))
        write = run.save_csv
    else:  # the third array of the archive fails
        fmt = np.lib.format
        monkeypatch.setattr(fmt, "write_array", wrap(fmt.write_array))
        write = run.save_npz
    expected = KeyboardInterrupt if isinstance(error, KeyboardInterrupt) else OutputWriteError
    with pytest.raises(expected):
        write(target)
    assert len(seen) == 1 and seen[0] > 0, seen  # the first part was on disk already
    assert target.read_bytes() == b"the user's file"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]
