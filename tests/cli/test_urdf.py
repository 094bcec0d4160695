"""The urdf command (itd_pin.cli.urdf): the generated URDF written where asked."""

from __future__ import annotations

from itd_pin.cli import main
from itd_pin.robots.itd2 import RobotParams, generate_urdf


def test_urdf_command(tmp_path):
    out = tmp_path / "robot.urdf"
    assert main(["urdf", "--strut-model", "lumped", "--out", str(out)]) == 0
    assert out.read_text() == generate_urdf(RobotParams.itd2(), "lumped")
