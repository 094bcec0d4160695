"""The CLI as a user runs it: outputs checked before the work, `-` for stdout, negative values,
Ctrl-C (exit 130, workers stopped, nothing left behind)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from itd_pin.cli import main

ITD_PIN = [sys.executable, "-m", "itd_pin.cli"]

EXIT_CLOCK = (
    "import sys, time\n"
    "from itd_pin.cli import main\n"
    "status = main(sys.argv[2:])\n"
    "with open(sys.argv[1], 'w') as fh:\n"
    "    fh.write(repr(time.monotonic()))\n"
    "sys.exit(status)\n"
)
"""The CLI as ``python -m itd_pin.cli`` runs it, writing the time (``time.monotonic``: the
system's one monotonic clock, the parent's too) at which ``main`` returned, before the
interpreter's own shutdown: the exit path's time, measured by the child."""


def test_version(capsys):
    from itd_pin import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"itd-pin {__version__}"


def test_a_bad_output_path_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    import itd_pin.experiments.report as report

    def must_not_run(*a, **k):
        raise AssertionError("the study started before its outputs were checked")

    monkeypatch.setattr(report, "reproduce", must_not_run)
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--json", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"itd-pin: error: --json {tmp_path}: is a folder; give a file name\n"
    assert list(tmp_path.iterdir()) == []  # the output folder was not created either


def test_json_to_stdout_keeps_stdout_a_json_document(capsys):
    argv = ["simulate", "--duration", "0.05", "--amplitude", "-1e-3", "--json", "-"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    metrics = json.loads(cap.out)  # the whole of stdout is the document
    assert metrics["settings"]["stimulus"]["amplitude"] == pytest.approx(-1e-3)
    assert "tool position error" in cap.err  # the human summary moved to stderr


def test_a_failed_run_leaves_no_output(tmp_path, capsys):
    out = tmp_path / "new" / "run.json"
    # an unreachable amplitude fails during the run: nothing written, no folder created
    argv = ["simulate", "--amplitude", "0.05", "--duration", "0.2", "--json", str(out)]
    status = main(argv)
    err = capsys.readouterr().err
    assert status in (1, 2) and err.startswith("itd-pin: error: ") and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def _children(pid: int) -> list[int]:
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat_fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat_fields[1]) == pid:
                kids.append(int(d.name))
    return kids


def _cpu_seconds(pid: int) -> float:
    """CPU time [s] the process has used (utime + stime): a clock the machine's load does not
    stretch, unlike the wall clock."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("command", ["reproduce", "simulate"])
@pytest.mark.slow
def test_ctrl_c_exits_130_stops_workers_and_leaves_nothing(tmp_path, command):
    out = tmp_path / "out"
    if command == "reproduce":
        argv = ["reproduce", "--quick", "--out", str(out)]
    else:
        argv = ["simulate", "--duration", "60", "--json", str(out / "m.json")]
    clock = tmp_path / "exit-clock"
    proc = subprocess.Popen(
        [sys.executable, "-c", EXIT_CLOCK, str(clock), *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    workers: list[int] = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        workers = _children(proc.pid)
        if command == "simulate" or len(workers) >= 1:
            break
        time.sleep(0.2)
    # well inside the work: importing the CLI takes < 0.2 s of CPU, so after 1 s of CPU the
    # process runs main() with its handlers armed, however loaded the machine is
    while time.monotonic() < deadline and proc.poll() is None and _cpu_seconds(proc.pid) < 1.0:
        time.sleep(0.05)
    time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read()
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole foreground group
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and err == "itd-pin: interrupted\n"
    # issue 26: within a second (workers end on SIGTERM at once; 1.3-3.8 s, 8.4 s before):
    # from the signal to the command's return, on the child's clock (the interpreter's
    # shutdown and this process's wait for it are no part of the command's answer; on a
    # loaded machine they were most of the 1 s)
    latency = float(clock.read_text()) - sent
    assert command != "reproduce" or 0.0 < latency < 1.0, latency
    clock.unlink()
    assert not out.exists() and list(tmp_path.iterdir()) == []
    time.sleep(0.5)
    assert not [w for w in workers if _alive(w)]
