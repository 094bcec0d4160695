"""Per-case progress of every sweep (issue 26): a bar on a terminal, plain lines with the
time elapsed and an estimate of the time left in a log; nothing from a library call."""

from __future__ import annotations

import io

from itd_pin.cli import main
from itd_pin.experiments import executor
from itd_pin.experiments.executor import Progress, map_jobs, show_progress


def test_a_log_gets_a_line_per_case_with_the_time_left():
    """Not a terminal: a line per finished case, the mean time per case times the cases
    left as the estimate; at most one line a second, the last case always."""
    now = [0.0]
    out = io.StringIO()
    bar = Progress(4, "sweep", stream=out, clock=lambda: now[0], terminal=False)
    for t in (10.0, 10.5, 30.0, 30.2):
        now[0] = t
        bar.step()
    assert out.getvalue().splitlines() == [
        "sweep: case 1/4, 10 s elapsed, about 30 s left",
        "sweep: case 3/4, 30 s elapsed, about 10 s left",  # case 2 was 0.5 s after case 1
        "sweep: case 4/4, 30 s elapsed",
    ]
    long = Progress(2, "long", stream=io.StringIO(), clock=lambda: 125.0, terminal=False)
    long.start, long.done = 0.0, 1
    assert long.line() == "long: case 1/2, 2 min 05 s elapsed, about 2 min 05 s left"


def _square(x):
    return x * x


def test_map_jobs_reports_inside_show_progress_only(capsys, monkeypatch):
    monkeypatch.setattr(executor, "LINE_EVERY_S", 0.0)
    assert map_jobs(_square, [1, 2, 3], "serial") == [1, 4, 9]
    assert capsys.readouterr().out == ""
    with show_progress():
        assert map_jobs(_square, [1, 2, 3], "serial", label="squares") == [1, 4, 9]
        assert map_jobs(_square, [1, 2, 3, 4], "process") == [1, 4, 9, 16]
    err = capsys.readouterr().out.splitlines()  # a log's lines: stderr keeps the error line
    assert err[:3] == [f"squares: case {k}/3" + err[k - 1][len(f"squares: case {k}/3"):]
                       for k in (1, 2, 3)]  # fmt: skip
    assert [line.split(",")[0] for line in err[3:]] == [
        f"test_progress._square: case {k}/4" for k in (1, 2, 3, 4)
    ]


def test_bodes_workspace_map_reports_its_grid(tmp_path, capfd, monkeypatch):
    """``bode --map-json``: each grid point of the workspace map is a case (2 x 2 per
    height, 3 heights), and each delay of the delay study."""
    monkeypatch.setattr(executor, "LINE_EVERY_S", 0.0)
    argv = ["bode", "--n", "2", "--map-n", "2", "--map-json", str(tmp_path / "m.json")]
    argv += ["--delay-study-json", str(tmp_path / "d.json"), "--delays", "0,0.001"]
    assert main(argv) == 0
    out, err = capfd.readouterr()
    assert err == ""
    err = out.splitlines()
    cases = [line.split(",")[0] for line in err if line.startswith("workspace map:")]
    assert cases == [f"workspace map: case {k}/12" for k in range(1, 13)]
    assert [line.split(",")[0] for line in err if line.startswith("delay study:")] == [
        "delay study: case 1/2", "delay study: case 2/2"
    ]  # fmt: skip
