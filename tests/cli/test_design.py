"""``itd-pin design`` and ``itd-pin design sensing``: a small run writes the report's files;
each bad input of the issue's list exits 2 (bad arguments) or 1 (a failed run) with one
``itd-pin: error:`` line naming what was wrong, and leaves nothing written."""

from __future__ import annotations

import json
import re

import pytest

from itd_pin import design
from itd_pin.cli import main
from itd_pin.design.sensing import Sensing

SMALL = ["--budget", "4", "--population", "4", "--serial", "--resimulate", "0"]

BAD = [
    # (argv, status, words in the one stderr line)
    (["design", "--family", "stewart", *SMALL], 2, ["--family", "gough-stewart"]),
    (["design", "--family", "delta", "--budget", "0"], 2, ["--budget", "0"]),
    (["design", "--family", "gough-stewart", "--bounds", "leg_radius=0.004:0.004", *SMALL], 2,
     ["--bounds", "leg_radius", "empty or inverted"]),
    (["design", "--family", "gough-stewart", "--bounds", "leg_radius=0.005:0.003", *SMALL], 2,
     ["--bounds", "leg_radius", "empty or inverted"]),
    (["design", "--family", "gough-stewart", "--target", "speed=3", *SMALL], 2,
     ["--target", "no target field 'speed'"]),
    (["design", "--family", "delta", "--target", "tilt_rad=0.1", *SMALL], 2, ["tilt"]),
    (["design", *SMALL], 2, ["--family", "required"]),
    (["design", "--family", "delta", "--target", "side_load_N=1,side_load_N=2", *SMALL], 2,
     ["--target", "side_load_N given twice"]),
]  # fmt: skip
SENSING_BAD = [
    # (--sensing, words): the library's Sensing refuses each, in the flag's words
    ("speed=3", ["no sensing key 'speed'", "imu, rate, latency, noise"]),
    ("imu=cheap", ["imu", "'consumer', 'tactical', 'ideal'", "'cheap'"]),
    ("rate=nan", ["rate", "finite", "nan"]),
    ("rate=0.5", ["rate", ">= 1"]),
    ("latency=inf", ["latency", "finite"]),
    ("noise=-1e-5", ["noise", ">= 0"]),
    ("dropout=1", ["dropout", "[0, 1)"]),
    ("rate=fast", ["rate", "expected a number", "'fast'"]),
    ("consumer", ["expected NAME=VALUE"]),
    ("rate=60,latency=0.02,rate=100", ["rate given twice"]),
    ("rate=2000", ["rate: must be at most the tactical IMU's rate 1000 Hz"]),  # at construction
]
BAD += [(["design", "--family", "delta", "--sensing", text, *SMALL], 2, ["--sensing", *words])
        for text, words in SENSING_BAD]  # fmt: skip
BAD += [  # an option the chosen mode would ignore is an error, naming it
    (["design", "--family", "delta", "--rates", "60", *SMALL], 2,
     ["--rates: does not apply to a design search"]),
    (["design", "--family", "delta", "--robot", "five-bar", *SMALL], 2,
     ["--robot: does not apply to a design search"]),
    (["design", "sensing", "--robot", "itd2", "--budget", "5", "--serial"], 2,
     ["--budget: does not apply to design sensing"]),
    (["design", "sensing", "--robot", "itd2", "--sensing", "imu=consumer", "--serial"], 2,
     ["--sensing: does not apply to design sensing"]),
]  # fmt: skip
BAD += [  # the sensing map's sweep: the same Sensing checks, in its flags' words
    (["design", "sensing", "--robot", "itd2", "--rates", "2000", "--duration", "0.3",
      "--serial"], 2, ["--rates: must be at most the consumer IMU's rate 1000 Hz"]),
    (["design", "sensing", "--robot", "itd2", "--grades", "cheap", "--serial"], 2,
     ["--grades", "'consumer', 'tactical', 'ideal'"]),
]  # fmt: skip


def _files(root):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*"))


@pytest.mark.parametrize("argv, status, words", BAD)
def test_bad_input_is_one_line_and_leaves_nothing(argv, status, words, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path / "out")]) == status
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("itd-pin: error:"), err
    for w in words:
        assert w in err[0], (w, err[0])
    assert _files(tmp_path) == []


@pytest.mark.slow
def test_an_unmeetable_target_names_the_least_violated_constraint(tmp_path, capsys):
    """An attenuation no design reaches: the run fails (exit 1) naming the least-violated
    constraint and by how much, and writes nothing."""
    argv = ["design", "--family", "gough-stewart", "--target", "attenuation_db=200", *SMALL,
            "--out", str(tmp_path / "out"), "--json", str(tmp_path / "d.json")]  # fmt: skip
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "least-violated constraint is attenuation_db" in err[0], err
    missed = float(err[0].split("missed by ")[1].split()[0])
    assert 150 < missed < 200  # 200 dB asked, the designs give ~24 dB
    assert _files(tmp_path) == []


@pytest.mark.slow
def test_a_small_search_writes_the_report(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["design", "--family", "gough-stewart", *SMALL, "--seed", "3", "--out", str(out),
            "--json", str(tmp_path / "d.json")]  # fmt: skip
    assert main(argv) == 0
    assert {"designs.json", "pareto.png", "report.md", "urdf"} <= {p.name for p in out.iterdir()}
    doc = json.loads((tmp_path / "d.json").read_text())
    assert doc["family"] == "gough-stewart" and doc["seed"] == 3 and doc["budget"] == 4
    assert "on the Pareto front" in capsys.readouterr().out


@pytest.mark.slow
def test_design_sensing_writes_the_map_and_says_what_is_needed(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["design", "sensing", "--robot", "itd2", "--rates", "100", "--latencies", "0.01",
            "--grades", "consumer,tactical", "--duration", "0.6", "--serial",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((out / "sensing_map.json").read_text())
    assert [c["imu"] for c in doc["cells"]] == ["consumer", "tactical"]
    assert doc["requirement"] in capsys.readouterr().out
    assert (out / "sensing_map.md").read_text().startswith("# Sensing map")


@pytest.mark.slow
def test_sensing_gives_the_criteria_evaluate_gives_the_default_design(tmp_path):
    """``--sensing`` sets ``Target.sensing``: the default robot's criteria in designs.json
    equal :func:`~itd_pin.design.evaluate` of it from Python with that Sensing, and the
    target records it."""
    out = tmp_path / "out"
    argv = ["design", "--family", "itd-hexapod", "--budget", "2", "--population", "2",
            "--serial", "--resimulate", "0", "--target", "attenuation_db=0,load_duration_s=1",
            "--sensing", "imu=consumer,rate=60,latency=0.02", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((out / "designs.json").read_text())
    sensing = Sensing(imu="consumer", tracker_rate_hz=60.0, tracker_latency_s=0.02)
    target = design.Target(attenuation_db=0.0, load_duration_s=1.0, sensing=sensing)
    fam = design.family("itd-hexapod")
    want = design.evaluate(fam, fam.default(), target).criteria
    assert doc["target"]["sensing"] == sensing.settings()
    assert doc["baseline"]["criteria"] == {k: (v if isinstance(v, bool) else float(v))
                                           for k, v in want.items()}  # fmt: skip


@pytest.mark.parametrize(("family", "unit"), [("delta", "N m"), ("gough-stewart", "N")])
def test_the_printed_forces_carry_the_actuators_unit(family, unit, tmp_path, capsys):
    """The Delta's actuators are motors: its peak "force" is printed as a torque, N m, on
    every design line and in report.md's header; a leg's is a force, N."""
    out = tmp_path / "out"
    argv = ["design", "--family", family, "--budget", "2", "--population", "2", "--serial",
            "--resimulate", "0", "--target", "attenuation_db=0,load_duration_s=0.4",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    lines = [s for s in capsys.readouterr().out.splitlines() if s.startswith(("  default", "  #"))]
    assert len(lines) >= 2
    for line in lines:  # "23.4 dB, 0.0888 N m, 0.372 kg"
        assert re.search(rf" dB, [0-9.e+-]+ {unit}, [0-9.e+-]+ kg", line), line
    assert f"| peak force [{unit}] criterion;" in (out / "report.md").read_text()
