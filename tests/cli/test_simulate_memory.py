"""Issue 26, bounded resources: ``simulate --duration 1e4`` under a 4 GB address-space
limit is refused at once with its estimate (the plan's share alone does not fit at any
``--record-every``), and a run that fits only when decimated is refused at K = 1 with the
``--record-every`` that fits and accepted with it."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time

import pytest

ITD_PIN = [sys.executable, "-m", "itd_pin.cli"]
LIMIT = 4 << 30  # [B] RLIMIT_AS of the child


def _limited() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


def _cpu_seconds(pid: int) -> float:
    """[s] user + system CPU time of a live (or zombie, not yet reaped) process."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _start(*argv: str) -> subprocess.Popen:
    return subprocess.Popen(
        [*ITD_PIN, "simulate", *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        text=True, preexec_fn=_limited, start_new_session=True,
    )  # fmt: skip


def _finish(proc: subprocess.Popen) -> tuple[int, str, float]:
    """``(exit status, stderr, CPU seconds)``: the CPU time read from the zombie before it
    is reaped (on a loaded machine the wall time is mostly the wait for a core)."""
    err = proc.stderr.read()
    os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOWAIT)
    cpu = _cpu_seconds(proc.pid)
    proc.wait()
    return proc.returncode, err, cpu


@pytest.mark.slow
def test_duration_1e4_under_a_4_gb_limit_is_refused_within_2_s_with_its_estimate():
    proc = _start("--duration", "1e4")
    status, err, cpu = _finish(proc)
    assert status == 2 and err.count("\n") == 1, err
    assert err.startswith("itd-pin: error: --duration: 10000 s would need about ")
    assert "GB of memory for its plan and record" in err and "--memory-budget" in err
    assert cpu < 2.0, cpu  # the interpreter's start, the robot, the estimate (1.0 s here)


@pytest.mark.slow
def test_a_run_that_fits_only_decimated_is_accepted_with_the_record_every_it_names():
    """800 s of the ITD II: about 2.9 GB at K = 1, refused with '--record-every 10'; with
    --record-every 100 (1.7 GB) it is accepted under the 4 GB limit and runs (stopped by
    Ctrl-C once its CPU time is well past the refusal's: exit 130, not 2, not a
    MemoryError)."""
    status, err, _ = _finish(_start("--duration", "800"))
    assert status == 2 and "(--record-every 10)" in err, err
    proc = _start("--duration", "800", "--record-every", "100")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and _cpu_seconds(proc.pid) < 4.0:
        time.sleep(0.1)
    assert proc.poll() is None, proc.stderr.read()  # accepted: running past the check
    os.killpg(proc.pid, signal.SIGINT)
    status, err, _ = _finish(proc)
    assert status == 130 and err == "itd-pin: interrupted\n", err
