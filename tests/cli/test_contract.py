"""The command line's contract as a table (issue 26's battery): each case a command line,
the exit status it must give and a fragment its one stderr line must hold. Every case is
refused before the work, in exactly one line (``itd-pin: error: ...``; file descriptor 2
is captured, so a C++ parser's own lines count), never as an internal error:

* every numeric flag has a range that excludes what the code cannot handle (1e20, 1e308);
* a bad robot file is a bad argument (exit 2) whatever its loader raised;
* messages name the flag, the file and the line;
* an option the chosen mode ignores is an error; a circle needs its plane controlled;
* bounded resources: a run's record must fit ``--memory-budget``, an input file is
  size-checked before it is read.

(``test_cli_errors.py`` holds the earlier table: output paths, nothing left behind.)
"""

from __future__ import annotations

import os
import re
import shlex
import time
import tracemalloc
from pathlib import Path

import pytest

from itd_pin.cli import main

FIVE_BAR = Path(__file__).resolve().parents[2] / "urdf" / "five-bar.urdf"
ZOO = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"
F = "--actuated motor_0,motor_1 --tool-frame end_effector --task-axes x,z"
"""The options that make the five-bar's URDF a robot file the CLI can run."""
EST = "--base-sensing estimator"

CASES = [
    # (case, command line, exit status, fragment of the one stderr line)
    # ranges: a number the code cannot handle is refused by its flag, with the range
    ("delay 1e20", "simulate --delay 1e20", 2, "--delay: must be >= 0 s and <= 1 s"),
    ("delay 1e308", "simulate --delay 1e308", 2, "--delay: must be >= 0 s and <= 1 s"),
    ("duration 1e20", "simulate --duration 1e20", 2, "--duration: must be > 0 s and <= 1000000"),
    ("duration 1e308", "simulate --duration 1e308", 2, "--duration: must be > 0 s and <="),
    ("ff-lead 1e20", "simulate --ff-lead 1e20", 2, "--ff-lead: must be >= 0 s and <= 1 s"),
    ("ff-lead -1", "simulate --ff-lead=-1", 2, "--ff-lead: must be >= 0 s"),
    ("compensation 1e308", "simulate --delay-compensation 1e308", 2, "--delay-compensation:"),
    ("imu rate 1e20", f"simulate {EST} --imu-rate 1e20", 2, "--imu-rate: must be >= 1 Hz and"),
    ("tracker rate 1e308", f"simulate {EST} --tracker-rate 1e308", 2, "--tracker-rate: must"),
    ("tracker noise 1e308", f"simulate {EST} --tracker-noise 1e308", 2, "--tracker-noise:"),
    ("radius 1e308", "simulate --tool circle --radius 1e308", 2, "--radius: must be > 0 m and"),
    ("speed 1e308", "simulate --tool circle --speed 1e308", 2, "--speed: must be > 0 m/s and"),
    ("omega 1e308", "simulate --omega 1e308", 2, "--omega: must be > 0 rad/s and <= 10000"),
    ("amplitude 1e308", "simulate --amplitude 1e308", 2, "--amplitude: must be >= -1 and <= 1"),
    ("bode delay 1e308", "bode --delay 1e308", 2, "--delay: must be >= 0 s and <= 1 s"),
    ("bode delay 1e20", "bode --delay 1e20", 2, "--delay: must be >= 0 s and <= 1 s"),
    ("bode omega 1e308", "bode --omega 1e308", 2, "--omega: must be > 0 1/s and <= 10000"),
    ("bode fmin 1e20", "bode --fmin 1e20", 2, "--fmin: must be > 0 Hz and < 500 Hz"),
    ("bode n 1e9", "bode --n 1000000000", 2, "--n: must be >= 2 and <= 100000"),
    ("bode map-n", "bode --map-n 100000", 2, "--map-n: must be >= 2 and <= 100"),
    ("summary samples", "summary --samples 10000000000", 2, "--samples: must be >= 0 and <="),
    ("calibrate iterations", "calibrate --iterations 1000000", 2, "--iterations: must be >= 1"),
    ("identify duration", "identify --simulate --duration 1e308", 2, "--duration: must be >="),
    ("identify iterations", "identify --simulate --design-iterations 10000000", 2,
     "--design-iterations: must be >= 0 and <= 1000"),
    ("motor constant", "identify --data x.csv --motor-constant 1e308", 2, "--motor-constant:"),
    # the library's check, in the flag at fault
    ("nyquist of a sine", "simulate --frequency 600", 2, "--frequency: the base motion's 600 Hz"),
    ("nyquist on a chain", "simulate --robot gough-stewart --frequency 501", 2, "--frequency: "),
    # bounded resources
    ("record beyond the budget", "simulate --duration 1e4", 2,
     "--duration: 10000 s would need about 30.5 GB of memory for its plan and record, beyond "
     "--memory-budget 2000 MB: simulate at most 648 s, or raise --memory-budget"),
    ("a smaller budget", "simulate --duration 10 --memory-budget 10", 2, "at most 1.11 s"),
    # --record-every shrinks the record; the plan is made chunk by chunk, but what the
    # metrics read (42 floats a sample on the ITD II) is full-rate: 1e4 s fits at no K in
    # 2 GB, nor in 4 GB (5.09 GB at K = 1000)
    ("a decimated record", "simulate --duration 1e4 --record-every 100", 2,
     "--duration: 10000 s would need about 5.37 GB of memory for its plan and record at "
     "--record-every 100, beyond --memory-budget 2000 MB: simulate at most 3.69e+03 s, or"),
    ("1e4 s in 4 GB", "simulate --duration 1e4 --record-every 1000 --memory-budget 4000", 2,
     "--duration: 10000 s would need about 5.09 GB of memory for its plan and record at "
     "--record-every 1000, beyond --memory-budget 4000 MB: simulate at most 7.84e+03 s, or"),
    ("a decimation that fits", "simulate --duration 800", 2,
     "800 s would need about 2.46 GB of memory for its plan and record, beyond "
     "--memory-budget 2000 MB: simulate at most 648 s, record every 10th sample "
     "(--record-every 10), or raise --memory-budget"),
    ("record-every 0", "simulate --record-every 0", 2,
     "--record-every: must be an integer >= 1 and <= 1000000, got 0"),
    ("record-every -1", "simulate --record-every=-1", 2,
     "--record-every: must be an integer >= 1 and <= 1000000, got -1"),
    ("record-every 1.5", "simulate --record-every 1.5", 2,
     "--record-every: must be an integer >= 1 and <= 1000000, got 1.5"),
    ("record-every 1e20", "simulate --record-every 1e20", 2,
     "--record-every: must be an integer >= 1 and <= 1000000, got 1e20"),
    ("2 GB base recording", "simulate --stimulus csv --base-csv big.csv", 2,
     "--base-csv: big.csv is 2.15 GB, larger than the 100 MB an input file may be"),
    ("2 GB identify recording", "identify --data big.csv", 2, "--data: big.csv is 2.15 GB"),
    ("2 GB robot file", f"summary --robot big.urdf {F}", 2, "--robot: big.urdf is 2.15 GB"),
    ("a device as recording", "identify --data /dev/zero", 2, "--data: /dev/zero: a character"),
    ("a device as robot", "summary --robot /dev/zero", 2, "--robot: /dev/zero: a character"),
    ("a folder as recording", "simulate --stimulus csv --base-csv .", 2, "--base-csv: .: a folder"),
    # options the chosen mode ignores
    ("base-csv without csv", "simulate --base-csv base.csv", 2,
     "--base-csv: applies to --stimulus csv only, not --stimulus sine"),
    ("amplitude with tremor", "simulate --stimulus tremor --amplitude 1e-3", 2,
     "--amplitude: applies to --stimulus sine only, not --stimulus tremor"),
    ("frequency with tremor", "simulate --stimulus tremor --frequency 5", 2, "--frequency: app"),
    ("axis with csv", "simulate --stimulus csv --base-csv base.csv --axis y", 2, "--axis: applies"),
    ("radius without circle", "simulate --radius 0.02", 2,
     "--radius: applies to --tool circle only, not --tool hold"),
    ("speed without circle", "simulate --speed 0.2", 2, "--speed: applies to --tool circle"),
    ("tracker option, measured", "simulate --tracker-rate 50", 2,
     "--tracker-rate: has no effect on --base-sensing measured: drop it"),
    ("delay, tracker", "simulate --base-sensing tracker --delay 2e-3", 2,
     "--delay: has no effect on --base-sensing tracker"),
    ("noise, ideal", "simulate --base-sensing ideal --noise paper", 2, "--noise: has no effect"),
    ("imu rate, tracker", "simulate --base-sensing tracker --imu-rate 2000", 2, "--imu-rate: "),
    ("delay, fixed base", "simulate --robot delta --delay 2e-3", 2,
     "--delay: delta has a fixed base: it has no base sensing"),
    ("a stimulus, fixed base", "simulate --robot delta --stimulus tremor --tool circle", 2,
     "--stimulus: the robot's root is fixed in the world: the hand cannot move it"),
    ("perturb with data", "identify --data rec_word.csv --perturb 0.1", 2,
     "--perturb: applies to --simulate only, not --data"),
    ("no friction with data", "identify --data rec_word.csv --no-friction", 2, "--friction: "),
    ("a seed with data", "identify --data rec_word.csv --seed 3", 2, "--seed: applies to"),
    ("held forces with simulate", "identify --simulate --held-forces", 2,
     "--held-forces: applies to --data only, not --simulate"),
    ("a motor constant with simulate", "identify --simulate --motor-constant 2", 2,
     "--motor-constant: applies to --data only"),
    ("a circle out of the task axes", "simulate --robot five.urdf --actuated motor_0,motor_1 "
     "--tool-frame end_effector --task-axes x,ry --tool circle", 2,
     "--tool: a circle lies in the tool's x-y plane, which five.urdf does not control "
     "(its task axes: x ry"),
    # robot files: exit 2 whatever the loader raised, one line, the flag at fault
    ("nan mass", f"summary --robot nanmass.urdf {F}", 2, "--robot: nanmass.urdf: link 'base'"),
    ("truncated URDF", f"summary --robot trunc.urdf {F}", 2,
     "--robot: trunc.urdf: not valid XML (expected '>', line 15"),
    ("urdfdom's own error", f"summary --robot xyz.urdf {F}", 2, "--robot: xyz.urdf: the URDF "
     "parser reported: Parser found 2 elements but 3 expected while parsing vector [1 2]"),
    ("urdfdom's line folded in", f"summary --robot effort.urdf {F}", 2, "--robot: effort.urdf: "
     "Pinocchio cannot read this URDF (The XML stream does not contain a valid URDF model.) "
     "(the URDF parser: joint [motor_0]: effort value (abc) is not a valid float)"),
    ("truncated URDF, simulate", f"simulate --robot trunc.urdf {F}", 2, "--robot: trunc.urdf"),
    ("empty robot file", f"summary --robot empty.urdf {F}", 2, "--robot: empty.urdf: neither"),
    ("no such robot", "summary --robot nowhere.urdf", 2, "--robot: 'nowhere.urdf' is neither"),
    ("a missing tool frame", "summary --robot five.urdf --actuated motor_0,motor_1 "
     "--tool-frame nosuch --task-axes x,z", 2, "--tool-frame: five.urdf: no frame 'nosuch'"),
    ("a missing tool frame, simulate", "simulate --robot five.urdf --actuated motor_0,motor_1 "
     "--tool-frame nosuch --task-axes x,z", 2, "--tool-frame: five.urdf: no frame 'nosuch'"),
    ("an unknown actuated joint", "summary --robot five.urdf --actuated motor_0,nosuch "
     "--tool-frame end_effector --task-axes x,z", 2, "--actuated: "),
    # bad CSVs name the file and the line
    ("a word in a base recording", "simulate --stimulus csv --base-csv word.csv", 2,
     "--base-csv: word.csv:3: "),
    ("a short row in a base recording", "simulate --stimulus csv --base-csv short.csv", 2,
     "--base-csv: short.csv:3: expected 8 values, got 6"),
    ("a word in a recording", "identify --data rec_word.csv", 2,
     "--data: rec_word.csv:11: 'abc' is not a number"),
    ("a short row in a recording", "identify --data rec_short.csv", 2,
     "--data: rec_short.csv:13: expected 13 values, got 5"),
    # --robot on every command: what a study cannot apply to is refused, naming what it lacks
    ("bode of a fixed base", "bode --robot five-bar", 2, "--robot: five-bar has a fixed base: "
     "bode (the tool's response to the hand moving the base) needs a hand-held robot (itd2, "
     "gough-stewart, or a robot file"),
    ("bode of a fixed-base file", f"bode --robot five.urdf {F}", 2, "--robot: five.urdf has a "
     "fixed base"),
    ("estimation study of a fixed base", "estimation-study --robot delta --quick", 2,
     "--robot: delta has a fixed base: the estimation study (the hand moves the base) needs"),
    ("the ITD II's estimation report", "estimation-study --robot gough-stewart --report e.md", 2,
     "--report: docs/ESTIMATION.md describes the itd2 study: drop --report"),
    ("identify --simulate of a chain", "identify --simulate --robot gough-stewart", 2,
     "--robot: identify --simulate designs an excitation from the itd2's closed forms"),
    ("a recording of another robot", "identify --data rec.csv --robot five-bar", 2,
     "--data: rec.csv: 6 axes recorded (q0..), the robot has 2 actuators"),
    ("a file's options for a name", "identify --data rec.csv --robot five-bar --root free", 2,
     "--root: describes a robot file"),
    # the assembly branch: --q-guess
    ("q-guess of the ITD II", "simulate --q-guess 1,2", 2,
     "--q-guess: itd2 assembles by its own closed forms, not from a start"),
    ("q-guess of the wrong length", "simulate --robot five-bar --q-guess 1,2", 2,
     "--q-guess: expected the 4 configuration coordinates of five-bar (nq), got 2 values"),
    ("q-guess not numbers", "simulate --robot five-bar --q-guess a,b", 2,
     "--q-guess: 'a,b' (no such file): 'a' is not a number"),
    ("q-guess not finite", "simulate --robot five-bar --q-guess nan,0,0,0", 2,
     "--q-guess: nan,0,0,0: the values must be finite"),
    ("q-guess file, a word", "simulate --robot five-bar --q-guess q_word.txt", 2,
     "--q-guess: q_word.txt:2: 'x' is not a number"),
    ("q-guess file, 2 GB", "simulate --robot five-bar --q-guess big.csv", 2,
     "--q-guess: big.csv is 2.15 GB"),
    ("q-guess of a file's chain", f"simulate --robot five.urdf {F} --q-guess 1,2", 2,
     "--q-guess: "),
    # an extended URDF's joints re-typed by name (issue 27)
    ("spherical-named of a name", "summary --robot five-bar --spherical-named spherical", 2,
     "--spherical-named: describes a robot file: give --robot PATH"),
    ("spherical-named of a URDF", f"summary --robot five.urdf {F} --spherical-named s", 2,
     "--spherical-named: five.urdf: applies to an extended URDF (robot.urdf + robot.yaml), "
     "not "),
    ("spherical-named empty", f"summary --robot {ZOO}/5bar_linkage_iso3d --spherical-named ''",
     2, "--spherical-named: expected a non-empty name part"),
    # a tool trajectory file: --tool csv --tool-csv
    ("tool-csv without csv", "simulate --tool-csv tool.csv", 2,
     "--tool-csv: applies to --tool csv only, not --tool hold"),
    ("tool csv without a file", "simulate --tool csv", 2,
     "--tool-csv: --tool csv needs --tool-csv PATH"),
    ("a tool file's header", "simulate --robot five-bar --tool csv --tool-csv tool_head.csv", 2,
     "--tool-csv: tool_head.csv:1: the header must be t,x,y,z or t,x,y,z,qx,qy,qz,qw, got t,x,y"),
    ("a word in a tool file", "simulate --robot five-bar --tool csv --tool-csv tool_word.csv", 2,
     "--tool-csv: tool_word.csv:4: 'abc' is not a number"),
    ("nan in a tool file", "simulate --robot five-bar --tool csv --tool-csv tool_nan.csv", 2,
     "--tool-csv: tool_nan.csv:3: nan is not a finite number"),
    ("a short row, tool file", "simulate --robot five-bar --tool csv --tool-csv tool_short.csv",
     2, "--tool-csv: tool_short.csv:5: expected 4 values, got 3"),
    ("time going back, tool file", "simulate --robot five-bar --tool csv --tool-csv "
     "tool_time.csv", 2, "--tool-csv: tool_time.csv:6: t = 0.02 s does not follow t = 0.03 s"),
    ("a tool file off the task axes", "simulate --robot five-bar --tool csv --tool-csv "
     "tool_y.csv", 2, "--tool-csv: tool_y.csv:3: moves the tool 1 mm along y from its start, "
     "an axis five-bar does not control (its task axes: x z)"),
    ("a tool file beyond the workspace", "simulate --robot five-bar --tool csv --tool-csv "
     "tool_far.csv", 2, "--tool-csv: tool_far.csv:4: moves the tool 40 mm along x from its "
     "start, beyond five-bar's workspace (±30 mm)"),
    ("a run longer than the tool file", "simulate --robot five-bar --tool csv --tool-csv "
     "tool.csv --duration 1", 2, "--duration: 1 s is longer than the tool trajectory of "
     "tool.csv (0.09 s)"),
    ("a 2 GB tool file", "simulate --tool csv --tool-csv big.csv", 2,
     "--tool-csv: big.csv is 2.15 GB"),
    # a recording on a moving base (simulate --csv of a hand-held run) is no recording on a stand
    ("a moving base", "identify --data moving.csv", 2,
     "--data: moving.csv: the base moves (base_x spans 2 mm): the identification takes the "
     "base at rest"),
]  # fmt: skip


def _recording(rows: int = 50) -> list[str]:
    header = ",".join(["t", *(f"q{i}" for i in range(6)), *(f"F{i}" for i in range(6))])
    return [header] + [",".join([f"{k * 1e-3:g}"] + ["0.01"] * 12) for k in range(rows)]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """The files of the cases (a 2 GB sparse file takes no disk); cwd for the run."""
    urdf = FIVE_BAR.read_text()
    (tmp_path / "five.urdf").write_text(urdf)
    (tmp_path / "nanmass.urdf").write_text(
        re.sub(r'<mass value="[^"]*"', '<mass value="nan"', urdf)
    )
    (tmp_path / "trunc.urdf").write_text(urdf[:500])
    (tmp_path / "xyz.urdf").write_text(re.sub(r'xyz="[^"]*"', 'xyz="1 2"', urdf, count=1))
    (tmp_path / "effort.urdf").write_text(re.sub(r'effort="[^"]*"', 'effort="abc"', urdf, count=1))
    (tmp_path / "empty.urdf").write_text("")
    for name in ("big.csv", "big.urdf"):
        with open(tmp_path / name, "wb") as fh:
            fh.truncate(2_147_483_648)
    head = "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n"
    (tmp_path / "base.csv").write_text(head + "3,0,0,0,0,0,0,1\n")
    (tmp_path / "word.csv").write_text(head + "0.001,0,0,abc,0,0,0,1\n")
    (tmp_path / "short.csv").write_text(head + "0.001,0,0,0,0,0\n")
    (tmp_path / "rec.csv").write_text("\n".join(_recording()) + "\n")
    (tmp_path / "q_word.txt").write_text("0 0\n0 x\n")
    tool = ["t,x,y,z"] + [f"{k * 0.01:g},0,0,0.15" for k in range(10)]  # the five-bar's home

    def tool_file(name: str, line: int | None = None, text: str = "") -> None:
        rows = list(tool)
        if line is not None:
            rows[line - 1] = text
        (tmp_path / name).write_text("\n".join(rows) + "\n")

    tool_file("tool.csv")
    tool_file("tool_head.csv", 1, "t,x,y")
    tool_file("tool_word.csv", 4, "0.02,abc,0,0.15")
    tool_file("tool_nan.csv", 3, "0.01,nan,0,0.15")
    tool_file("tool_short.csv", 5, "0.03,0,0")
    tool_file("tool_time.csv", 6, "0.02,0,0,0.15")
    tool_file("tool_y.csv", 3, "0.01,0,0.001,0.15")
    tool_file("tool_far.csv", 4, "0.02,0.04,0,0.15")
    rows = _recording()
    rows = [rows[0] + ",base_x"] + [f"{r},{1e-3 * (k % 3)}" for k, r in enumerate(rows[1:])]
    (tmp_path / "moving.csv").write_text("\n".join(rows) + "\n")
    rows = _recording()
    rows[10] = rows[10].replace("0.01", "abc", 1)
    (tmp_path / "rec_word.csv").write_text("\n".join(rows) + "\n")
    rows = _recording()
    rows[12] = ",".join(rows[12].split(",")[:5])
    (tmp_path / "rec_short.csv").write_text("\n".join(rows) + "\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize(
    "command, status, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_the_cli_contract(command, status, fragment, workdir, capfd):
    assert main(shlex.split(command)) == status
    err = capfd.readouterr().err
    assert err.startswith("itd-pin: error: ") and err.count("\n") == 1, err
    assert fragment in err, err
    assert "internal error" not in err and "invalid argument" not in err, err


@pytest.mark.parametrize(
    "command",
    [
        "simulate --duration 1e4",
        "simulate --stimulus csv --base-csv big.csv",
        "identify --data big.csv",
        f"summary --robot big.urdf {F}",
    ],
)
def test_a_refusal_of_resources_is_quick_and_small(command, workdir, capfd):
    """Issue 26: ``--duration 1e4`` refused with its estimate, a 2 GB input refused, each
    within 2 s and under 200 MB (nothing of the file is read)."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        assert main(shlex.split(command)) == 2
        elapsed = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert elapsed < 2.0 and peak < 200e6, (elapsed, peak)
    assert capfd.readouterr().err.count("\n") == 1
    assert os.path.getsize("big.csv") == 2_147_483_648


@pytest.mark.parametrize(
    "sensing",
    [
        (),
        ("--base-sensing", "estimator", "--imu-rate", "5000"),
        ("--record-every", "100"),
    ],
    ids=["measured", "estimator at 5 kHz", "record every 100"],
)
def test_the_memory_estimate_covers_the_run(sensing, workdir):
    """The estimate is not below what a run takes: tracemalloc's peak of a 0.3 s run is at
    most the estimate (``PEAK_FACTOR`` times the arrays ``footprint`` counts, the record's
    at the run's ``--record-every``; with the estimator, its arrays per IMU sample too:
    they were ignored, 1.5 MB estimated for a 17 MB run), and the estimate is at most 2.5
    times the peak."""
    import argparse

    from itd_pin.cli.simulate import _record_bytes
    from itd_pin.model.chain import ClosedChain

    chain = ClosedChain.example("gough-stewart")
    argv = ["simulate", "--robot", "gough-stewart", *sensing]
    main([*argv, "--duration", "0.05"])  # warm the caches
    tracemalloc.start()
    try:
        assert main([*argv, "--duration", "0.3"]) == 0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    options = dict(zip(sensing[::2], sensing[1::2], strict=True))
    estimate = _record_bytes(
        argparse.Namespace(
            duration=0.3,
            base_sensing=options.get("--base-sensing", "measured"),
            imu_rate=float(options.get("--imu-rate", 1000.0)),
            record_every=int(options.get("--record-every", 1)),
        ),
        chain,
    )
    assert peak <= estimate <= 2.5 * peak, (peak, estimate)


def test_a_warning_before_an_error_leaves_the_error_alone(workdir, capfd, monkeypatch):
    """A run that warns and then fails prints the error line only; one that warns and
    succeeds prints each warning once, after its output."""
    import warnings

    from itd_pin.cli import summary

    def warn_then(fail):
        def run(args):
            warnings.warn("first", stacklevel=1)
            warnings.warn("first", stacklevel=1)
            print("done")
            if fail:
                from itd_pin.exceptions import InvalidInputError

                raise InvalidInputError("--samples", "bad")
            return 0

        return run

    monkeypatch.setattr(summary, "run", warn_then(True))
    assert main(["summary"]) == 2
    assert capfd.readouterr().err == "itd-pin: error: --samples: bad\n"
    monkeypatch.setattr(summary, "run", warn_then(False))
    assert main(["summary"]) == 0
    out, err = capfd.readouterr()
    assert out == "done\n" and err == "itd-pin: warning: first\n"


def test_a_circle_of_a_chain_without_rotations_lies_in_its_controlled_plane(workdir):
    """The five-bar controls x and z (no rotation): its circle is turned into the x-z plane
    (its tool's own x-y plane holds the uncontrolled y), so the circle is followed."""
    import json

    import numpy as np

    argv = ["simulate", "--robot", "five-bar", "--tool", "circle", "--duration", "0.3"]
    assert main([*argv, "--json", "run.json"]) == 0
    run = json.loads(Path("run.json").read_text())
    start = np.array(run["settings"]["circle"]["start"])
    np.testing.assert_array_equal(start[:3, :2], [[1, 0], [0, 0], [0, 1]])
    assert run["circle"]["mean_m"] < 0.01 * run["settings"]["circle"]["radius"]


@pytest.fixture(params=["silent", "accepts, then silent", "not dask"])
def endpoint(request):
    """A TCP endpoint on 127.0.0.1 that is no Dask scheduler: one that never accepts
    (the kernel completes the connection), one that accepts and never answers, one that
    answers an HTTP reply; its address."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            if request.param == "not dask":
                conn.sendall(b"HTTP/1.0 200 OK\r\nContent-Length: 5\r\n\r\nhello" * 50)

    if request.param != "silent":
        threading.Thread(target=serve, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()
    for conn in held:
        conn.close()


@pytest.mark.slow
def test_the_dask_timeout_holds_against_an_endpoint_that_is_no_scheduler(endpoint, workdir, capfd):
    """Issue 26: ``--dask-scheduler`` at something that is not a Dask scheduler hung (40 s,
    611 s): now one line within its documented timeout (plus the import of Dask)."""
    pytest.importorskip("distributed")
    from itd_pin.cli._study import DASK_TIMEOUT_S

    t0 = time.monotonic()
    argv = ["reproduce", "--quick", "--out", "o", "--dask-scheduler", endpoint]
    assert main(argv) == 2
    elapsed = time.monotonic() - t0
    err = capfd.readouterr().err
    assert err.startswith(
        f"itd-pin: error: --dask-scheduler: no Dask scheduler answered at {endpoint}"
    )
    assert err.count("\n") == 1 and elapsed < DASK_TIMEOUT_S + 5, (elapsed, err)
    assert not Path("o").exists()
