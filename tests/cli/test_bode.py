"""The bode command (itd_pin.cli.bode) on a robot of the registry other than the ITD II."""

from __future__ import annotations

import json

import numpy as np
import pytest

from itd_pin.cli import main


@pytest.mark.slow
def test_bode_of_a_hand_held_chain_is_the_librarys(tmp_path, capsys):
    """``bode --robot gough-stewart``: the curves are the library's linearisation of that
    chain at its home pose, with its own feed-forward by default; the labels come from the
    feed-forward registry (``none``: the PD alone)."""
    from itd_pin.analysis import frequency_response
    from itd_pin.cli._robot import registered
    from itd_pin.control.controller import ControllerConfig

    out = tmp_path / "bode.json"
    argv = ["bode", "--robot", "gough-stewart", "--axes", "x,rz", "--n", "4", "--json", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "\n  PD: x " in text and "\n  PD+FF pinocchio: x " in text
    data = json.loads(out.read_text())
    assert [c["controller"] for c in data["curves"]] == ["none", "none", "pinocchio", "pinocchio"]
    entry = registered("gough-stewart")
    chain = entry.system()
    fr = frequency_response(
        chain, entry.tool_home(chain), ControllerConfig(feedforward="pinocchio"),
        data["frequency_hz"],
    )  # fmt: skip
    for curve in data["curves"][2:]:
        np.testing.assert_allclose(curve["transfer"], fr.transfer(curve["axis"]), rtol=1e-12)


@pytest.mark.parametrize("robot", ["delta", "five-bar"])
def test_bode_refuses_a_fixed_root_before_the_work(robot, capsys):
    """A fixed root has no base motion to respond to: refused by ``--robot`` before its
    home pose is checked against a workspace (the five-bar's uncontrolled rotation was
    reported as a pose outside it)."""
    assert main(["bode", "--robot", robot, "--n", "2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"itd-pin: error: --robot: {robot} has a fixed base: bode")
    assert err.count("\n") == 1


def test_bode_point_is_checked_by_the_library_before_the_work(capsys):
    """``--point`` has no list of its own: the study refuses a point not among the
    robot's output points (``analysis.output_points``; argument ``point``, in the CLI's
    words ``--point``) before it linearises anything; every such name parses."""
    from itd_pin.analysis import output_points
    from itd_pin.cli import parse_args
    from itd_pin.robots.itd2.robot import Robot

    points = output_points(Robot.itd2())  # the default robot's

    assert all(parse_args(["bode", "--point", p]).point == p for p in points)
    assert main(["bode", "--point", "elbow", "--n", "100000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error: --point: expected one of") and str(points) in err
