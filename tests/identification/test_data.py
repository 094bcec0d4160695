"""Recordings (itd_pin.identification.data): bad input refused with its cause, CSV columns
read by name and unit."""

from __future__ import annotations

import numpy as np
import pytest


def test_recording_bad_input_is_refused_with_the_cause(tmp_path):
    from itd_pin.exceptions import RecordingError
    from itd_pin.identification.data import Recording

    t = np.arange(200) * 1e-3
    q = np.zeros((200, 6))
    f = np.ones((200, 6))
    causes = {}
    for key, call in {
        "too_short": lambda: Recording(t[:10], q[:10], f[:10]),
        "time_not_increasing": lambda: Recording(np.r_[t[:50], t[49:199]], q, f),
        "nan": lambda: Recording(t, np.where(np.arange(200)[:, None] == 70, np.nan, q), f),
        "units": lambda: Recording(t, q + 25.0, f),
        "motor_constant": lambda: Recording.from_arrays(t, q, currents=f, motor_constant=0.0),
    }.items():
        with pytest.raises(RecordingError) as exc:
            call()
        causes[key] = exc.value.cause
    assert causes == {k: k for k in causes}
    path = tmp_path / "rec.csv"
    path.write_text("t,q0_mm,F0\n" + "\n".join(f"{x},0,1" for x in t))
    with pytest.raises(RecordingError, match=r"q0_mm.*'m'") as exc:
        Recording.from_csv(path)
    assert exc.value.cause == "units"
    path.write_text("t,q99999999999,F0\n" + "\n".join(f"{x},0,1" for x in t))
    with pytest.raises(RecordingError, match="only 3 columns") as exc:  # no 1e11-long scan
        Recording.from_csv(path)
    assert exc.value.cause == "missing_column"
    path.write_text("t,q0,q1,F0\n" + "\n".join(f"{x},0,0,1" for x in t))
    with pytest.raises(RecordingError, match="1 F columns for 2"):
        Recording.from_csv(path)
    cols = ",".join([f"q{i}" for i in range(6)] + [f"i{i}" for i in range(6)])
    path.write_text(f"t,{cols}\n" + "\n".join(f"{x}," + ",".join(["0"] * 6 + ["2"] * 6) for x in t))
    rec = Recording.from_csv(path, motor_constant=1.5)
    np.testing.assert_allclose(rec.forces, 3.0)


def test_a_recording_is_read_in_blocks_and_a_bad_line_named(tmp_path):
    """The reader parses the file in blocks as it goes (``ROWS_PER_BLOCK``): across block
    boundaries and blank lines the array is numpy's own parse, bit for bit, and the first
    bad cell is named by its file and line."""
    from itd_pin.exceptions import RecordingError
    from itd_pin.identification import data as recording_data

    rng = np.random.default_rng(0)
    values = rng.standard_normal((3 * recording_data.ROWS_PER_BLOCK + 17, 3))
    lines = ["t,q0,F0"] + [",".join(repr(float(x)) for x in row) for row in values]
    lines.insert(5000, "")  # a blank line in the second block
    path = tmp_path / "rec.csv"
    path.write_text("\n".join(lines) + "\n")
    header, parsed = recording_data._read_csv(path)
    assert header == ["t", "q0", "F0"]
    np.testing.assert_array_equal(parsed, values)
    lines[9001] = lines[9001].replace(",", ",x", 1)  # line 9002 of the file
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=r"rec.csv:9002: 'x.*' is not a number"):
        recording_data._read_csv(path)
