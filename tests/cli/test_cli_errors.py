"""A table of bad command lines: each exits with the right status, one line on stderr naming
what was wrong, no traceback, and leaves no file behind.

Most run through ``main(argv)`` in this process (fast); a few go through a real subprocess
(the installed entry point's own error path, the exit status the shell sees, the Dask timeout).
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from itd_pin.cli import main
from itd_pin.cli._study import DASK_TIMEOUT_S


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A folder with a binary 'CSV', a 0.1 s recording and a plain file; cwd for the run."""
    (tmp_path / "binary.csv").write_bytes(b"t,x,y,z,qx,qy,qz,qw\n\x00\xff\xfe\x01\x02")
    rows = [[t, 0, 0, 0, 0, 0, 0, 1] for t in np.arange(0, 0.1, 1e-3)]
    np.savetxt(
        tmp_path / "short.csv", rows, delimiter=",", header="t,x,y,z,qx,qy,qz,qw", comments=""
    )
    (tmp_path / "afile").write_text("user data")
    monkeypatch.chdir(tmp_path)
    return tmp_path


SIM = ["simulate", "--duration", "0.2"]
FIVE_BAR = str(Path(__file__).resolve().parents[2] / "urdf" / "five-bar.urdf")
J = "out/run.json"  # inside a folder the run would have to create
CASES = [
    # (argv, status, words in the one stderr line)
    # the library's check (experiments.frequency.check_delays), before the curves
    (["bode", "--delays", "0,-1e-3", "--json", J], 2, "--delays: expected delays >= 0 s, got 0"),
    (["bode", "--delays", "0,x", "--json", J], 2, "--delays: expected delays >= 0 s"),
    (["simulate", "--frequency", "-12"], 2, "--frequency: must be > 0 Hz, got -12"),
    (["simulate", "--frequency", "0"], 2, "--frequency: must be > 0 Hz, got 0"),
    (["simulate", "--amplitude"], 2, "--amplitude: expected one argument"),
    (["simulate", "--duration", "nan"], 2, "--duration: must be a finite number"),
    (["simulate", "--seed=-1"], 2, "--seed: must be >= 0, got -1"),
    (["simulate", "--seed", "1.5"], 2, "--seed: must be an integer, got '1.5'"),
    (["simulate", "--ff", "magic", "--json", J], 2, "--ff: expected one of"),
    ([*SIM, "--frequency", "1e6", "--json", J], 2, "--frequency: the base motion's 1e+06 Hz"),
    ([*SIM, "--omega", "5000", "--json", J], 2, "--omega: Ω·T = 5"),
    ([*SIM, "--amplitude", "0.05", "--json", J], 2, "--amplitude: the base motion takes the tool"),
    ([*SIM, "--delay", "0.2", "--json", J], 2, "--delay: the sensor delay 0.2 s is not shorter"),
    ([*SIM, "--stimulus", "csv", "--json", J], 2, "--base-csv: --stimulus csv needs"),
    ([*SIM, "--stimulus", "csv", "--base-csv", "binary.csv"], 2, "--base-csv: binary.csv: not a"),
    ([*SIM, "--stimulus", "csv", "--base-csv", "short.csv"], 2, "--duration: the recorded base"),
    ([*SIM, "--stimulus", "csv", "--base-csv", "nowhere.csv"], 2, "nowhere.csv: no such file"),
    ([*SIM, "--json", "/dev/full"], 2, "--json /dev/full: exists and is not a regular file"),
    ([*SIM, "--json", "."], 2, "--json .: is a folder"),
    ([*SIM, "--json", "afile/run.json"], 2, "is not a folder"),
    ([*SIM, "--plot", "fig.xyz"], 2, "--plot fig.xyz: matplotlib cannot write .xyz"),
    ([*SIM, "--json", "-", "--csv", "-"], 2, "only one document can go to standard output"),
    ([*SIM, "--json", "a.json", "--csv", "a.json"], 2, "--csv a.json: also given as --json"),
    ([*SIM, "--npz", "/proc/itd-pin/run.npz"], 2, "cannot create files in /proc"),
    (["calibrate", "--iterations", "0"], 2, "--iterations: must be >= 1 and <= 60, got 0"),
    (["calibrate", "--iterations", "-1"], 2, "--iterations: must be >= 1 and <= 60, got -1"),
    (["summary", "--samples", "-3"], 2, "--samples: must be >= 0"),
    (["reproduce", "--json", "."], 2, "--json .: is a folder"),
    (["reproduce", "--out", "afile"], 2, "--out afile: exists and is not a folder"),
    (["urdf", "--out", "."], 2, "--out .: is a folder"),
    (["frobnicate"], 2, "invalid choice: 'frobnicate'"),
    (
        [*SIM, "--robot", FIVE_BAR, "--actuated", "motor_0,motor_1"],
        2,
        "pass --tool-frame and --task-axes",
    ),
    ([*SIM, "--robot", "delta", "--tool-frame", "t"], 2, "--tool-frame: describes a robot file"),
    (["identify", "--simulate", "--seed", "-1"], 2, "--seed: must be >= 0, got -1"),
    (["identify", "--simulate", "--report", "afile"], 2, "--report: needs --simulate --fig4"),
]


def _check(status, err, want_status, words, workdir, before):
    lines = err.splitlines()
    assert status == want_status, err
    assert len(lines) == 1 and lines[0].startswith("itd-pin: error: "), err
    assert words in lines[0], lines[0]
    assert "Traceback" not in err
    assert sorted(p.name for p in workdir.iterdir()) == before  # nothing left behind


@pytest.mark.parametrize(("argv", "status", "words"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_invocation(argv, status, words, workdir, capsys):
    before = sorted(p.name for p in workdir.iterdir())
    code = main(argv)
    cap = capsys.readouterr()
    _check(code, cap.err, status, words, workdir, before)


def test_disk_full_during_the_run_is_one_line_exit_1_and_no_file(workdir, capsys, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    before = sorted(p.name for p in workdir.iterdir())
    code = main([*SIM, "--json", J, "--csv", "out/run.csv"])
    err = capsys.readouterr().err
    _check(code, err, 1, f"--json {J}: cannot write (No space left on device)", workdir, before)


SUBPROCESS_CASES = [
    (["simulate", "--amplitude", "-1e-3", "--frequency", "-12"], 2, "--frequency: must be > 0"),
    (["simulate", "--json", "/dev/full", "--duration", "0.1"], 2, "not a regular file"),
    (["calibrate", "--iterations", "0"], 2, "--iterations: must be >= 1"),
]


@pytest.mark.parametrize(("argv", "status", "words"), SUBPROCESS_CASES)
def test_bad_invocation_as_the_shell_sees_it(argv, status, words, workdir):
    before = sorted(p.name for p in workdir.iterdir())
    proc = subprocess.run(
        [sys.executable, "-m", "itd_pin.cli", *argv], capture_output=True, text=True, timeout=120
    )
    _check(proc.returncode, proc.stderr, status, words, workdir, before)
    assert proc.stdout == ""


@pytest.mark.slow
def test_an_unreachable_dask_scheduler_is_one_line_within_10_s(workdir):
    before = sorted(p.name for p in workdir.iterdir())
    argv = ["reproduce", "--quick", "--out", "o", "--dask-scheduler", "tcp://127.0.0.1:1"]
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "itd_pin.cli", *argv], capture_output=True, text=True, timeout=120
    )
    elapsed = time.monotonic() - t0
    _check(
        proc.returncode,
        proc.stderr,
        2,
        "--dask-scheduler: no Dask scheduler answered",
        workdir,
        before,
    )
    # the bound: the CLI's own timeout plus what starting the interpreter and importing what
    # the failing path imports costs on this machine now (measured, so a loaded machine's
    # slower start does not fail the test, while a timeout that is not honoured still does),
    # plus 2 s for asyncio's cancellation and the error's formatting
    t1 = time.monotonic()
    subprocess.run(
        [sys.executable, "-c", "import itd_pin.cli, itd_pin.experiments.report, dask.distributed"],
        check=True,
        timeout=120,
    )
    start_up = time.monotonic() - t1
    assert elapsed < start_up + DASK_TIMEOUT_S + 2.0, (elapsed, start_up)
