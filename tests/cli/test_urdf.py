"""The urdf command (itd_pin.cli.urdf): the generated URDF written where asked."""

from __future__ import annotations

from itd_pin.cli import main
from itd_pin.robots.itd2 import RobotParams, generate_urdf


def test_urdf_command(tmp_path):
    out = tmp_path / "robot.urdf"
    assert main(["urdf", "--strut-model", "lumped", "--out", str(out)]) == 0
    assert out.read_text() == generate_urdf(RobotParams.itd2(), "lumped")


def test_urdf_of_each_example_robot_is_its_registry_entry(tmp_path, capsys):
    """``--robot NAME`` prints the registry entry's URDF (the examples' committed files are
    regenerated this way); a strut model the robot does not offer names the flag."""
    from itd_pin.description.examples import EXAMPLES, example_urdf

    for name in EXAMPLES:
        out = tmp_path / f"{name}.urdf"
        assert main(["urdf", "--robot", name, "--out", str(out)]) == 0
        assert out.read_text() == example_urdf(name)
    assert main(["urdf", "--robot", "delta", "--strut-model", "lumped"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error: --strut-model: delta has no variants")


def test_urdf_help_lists_the_registered_strut_models(capsys):
    import itd_pin.registry as registry

    entry = registry.RobotEntry(
        "shaped", "a test robot", lambda: None, False, ("rods", "beads"), urdf=lambda s: s
    )
    registry.register_robot(entry)
    try:
        assert main(["urdf", "--help"]) == 0
        assert "shaped: rods (default), beads" in " ".join(capsys.readouterr().out.split())
        assert main(["urdf", "--robot", "shaped", "--strut-model", "beads"]) == 0
        assert capsys.readouterr().out == "beads"
    finally:
        registry.unregister_robot("shaped")
