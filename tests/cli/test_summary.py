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


def test_a_registered_summary_is_what_the_command_prints(capsys, monkeypatch):
    """``itd-pin summary`` prints the :class:`~itd_pin.summary.Summary` registered for the
    robot's type (nearest in its MRO), no type switch: a summary registered for a user's robot
    class is printed for it, with its default sample and its workspace verdict as exit status."""
    from itd_pin import registry
    from itd_pin.exceptions import InvalidInputError
    from itd_pin.summary import Summary, register_summary, summarise

    class Gadget:
        pass

    class SmallGadget(Gadget):
        pass

    import pytest

    with pytest.raises(InvalidInputError, match="no summary is registered for SmallGadget"):
        summarise(SmallGadget())
    register_summary(
        Gadget,
        Summary(lambda g, n, seed: {"n": n, "seed": seed, "workspace": {"ok": n > 3}},
                lambda s: f"gadget n={s['n']} seed={s['seed']}", 7),
    )  # fmt: skip
    entry = registry.RobotEntry("gadget", "a user's gadget", SmallGadget, False)
    registry.register_robot(entry)
    try:
        assert main(["summary", "--robot", "gadget", "--seed", "3"]) == 0
        assert capsys.readouterr().out == "gadget n=7 seed=3\n"
        assert main(["summary", "--robot", "gadget", "--samples", "2"]) == 1
    finally:
        registry.unregister_robot("gadget")
        import itd_pin.summary

        itd_pin.summary._SUMMARIES.pop(Gadget)
