"""The summary command (itd_pin.cli.summary): the robot's facts as JSON."""

from __future__ import annotations

import json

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
