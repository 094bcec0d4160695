"""The itd-pin command line."""

from __future__ import annotations

import json

from itd_pin import RobotParams, generate_urdf
from itd_pin.cli import main


def test_summary_writes_json(tmp_path, capsys):
    out = tmp_path / "sub" / "summary.json"
    assert main(["summary", "--samples", "50", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Workspace check" in text and "OK" in text
    data = json.loads(out.read_text())
    assert data["structure"]["mobility"] == 12
    assert data["workspace"]["ok"] is True
    assert len(data["home_forces"]["distributed"]["actuator_N"]) == 6
    assert "pinocchio" in data["versions"]
    assert not list(out.parent.glob("*.tmp"))  # atomic write left no temporary file


def test_urdf_command(tmp_path):
    out = tmp_path / "robot.urdf"
    assert main(["urdf", "--strut-model", "lumped", "--out", str(out)]) == 0
    assert out.read_text() == generate_urdf(RobotParams.itd2(), "lumped")


def test_bad_arguments_exit_nonzero(capsys):
    try:
        main(["summary", "--samples", "-3"])
    except SystemExit as exc:
        assert exc.code == 2
    assert "--samples must be >= 0" in capsys.readouterr().err
