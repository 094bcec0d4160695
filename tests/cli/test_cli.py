"""The itd-pin command line as a whole: one module per command, each parser the full one's, parsing
loads neither Pinocchio nor the robot layer, any robot by name or file, bad flags (the commands:
tests/cli/test_<command>.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from itd_pin import ClosedChain
from itd_pin.cli import main
from itd_pin.model.chain_mjcf import chain_mjcf


def test_bad_arguments_exit_nonzero(capsys):
    assert main(["summary", "--samples", "-3"]) == 2
    err = capsys.readouterr().err
    want = "itd-pin: error: argument --samples: must be >= 0 and <= 1000000, got -3"
    assert err == want + " (see: itd-pin summary --help)\n"


def test_one_commands_parser_is_the_full_parsers(capsys):
    """``parse_args`` builds only the named command's arguments: every command parses, helps
    and refuses exactly as in the full parser, whose usage still lists them all."""
    import pytest

    from itd_pin.cli import build_parser

    full = build_parser()
    commands = list(full._subparsers._group_actions[0].choices)
    assert "simulate" in commands and len(commands) > 5
    for cmd in commands:
        for argv in ([cmd], [cmd, "--help"], [cmd, "--no-such-flag"], [cmd, "--seed", "-2"]):
            seen = []
            for parser in (full, build_parser(cmd)):
                try:
                    got = vars(parser.parse_args(argv))
                except SystemExit as exc:
                    got = exc.code
                seen.append((got, capsys.readouterr()))
            assert seen[0] == seen[1], argv
    one = build_parser("urdf")
    assert one.format_help() == full.format_help()
    with pytest.raises(SystemExit):
        one.parse_args(["bogus"])
    assert "choose from 'summary', 'simulate'" in capsys.readouterr().err


def test_parsing_loads_neither_pinocchio_nor_the_robot_layer():
    """``--help``, ``--version`` and a bad argument answer before any heavy import (each
    command module imports its libraries inside ``run``; reading the registered robots'
    names is cheap): the CLI starts fast."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from itd_pin.cli import COMMANDS, main\n"
        "for argv in (['--version'], ['--help'], ['simulate', '--seed', '-1'],\n"
        "             *([c.NAME, '--help'] for c in COMMANDS),\n"
        "             *([c.NAME, '--no-such-flag'] for c in COMMANDS)):\n"
        "    main(argv)\n"
        "heavy = ('pinocchio', 'matplotlib', 'scipy', 'itd_pin.robots.', 'itd_pin.model.chain')\n"
        "print(sorted(m for m in sys.modules if m.startswith(heavy)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.splitlines()[-1] == "[]", out.stdout[-2000:]


def test_every_command_is_one_module():
    """``itd-pin --help`` lists the modules of :data:`itd_pin.cli.COMMANDS`, in order, each
    with its own arguments and ``run``."""
    from itd_pin.cli import COMMANDS, build_parser

    sub = build_parser()._subparsers._group_actions[0]
    assert list(sub.choices) == [c.NAME for c in COMMANDS]
    for cmd in COMMANDS:
        assert sub.choices[cmd.NAME].get_default("func") is cmd.run
        assert cmd.__name__ == "itd_pin.cli." + cmd.NAME.replace("-", "_")


def test_a_registered_robot_is_a_robot_of_the_cli(capsys):
    """``--robot`` reads the robot registry: a robot registered by a user is listed in the
    help and runs ``summary`` and ``simulate`` as the example it is built from."""
    from itd_pin import registry
    from itd_pin.cli import build_parser
    from itd_pin.model.chain import ClosedChain

    entry = registry.RobotEntry(
        "my-five-bar", "a user's five-bar", lambda: ClosedChain.example("five-bar"), False
    )
    registry.register_robot(entry)
    try:
        simulate = build_parser("simulate")._subparsers._group_actions[0].choices["simulate"]
        robot = next(a for a in simulate._actions if a.dest == "robot")
        assert robot.help.startswith("itd2, gough-stewart, delta, five-bar, my-five-bar, or PATH")
        runs = []
        for name in ("five-bar", "my-five-bar"):
            assert main(["simulate", "--robot", name, "--duration", "0.05"]) == 0
            runs.append(capsys.readouterr().out.replace(name, "NAME"))
        assert runs[0] == runs[1] and "NAME: feed-forward pinocchio" in runs[0]
        assert main(["simulate", "--robot", "my-five-bar", "--noise", "paper"]) == 2
        assert "--noise: my-five-bar has a fixed base" in capsys.readouterr().err
    finally:
        registry.unregister_robot("my-five-bar")


def test_cli_simulate_and_summary_any_robot(tmp_path, capsys):
    from itd_pin.cli import main

    js = tmp_path / "m.json"
    assert (
        main(
            [
                "simulate",
                "--robot",
                "delta",
                "--tool",
                "circle",
                "--duration",
                "0.05",
                "--json",
                str(js),
            ]
        )
        == 0
    )
    metrics = json.loads(js.read_text())
    assert metrics["task_axes"] == ["x", "y", "z"] and metrics["rms_m"] < 1e-5
    assert main(["summary", "--robot", "five-bar", "--samples", "10"]) == 0
    assert "mobility = 2" in capsys.readouterr().out
    mjcf = tmp_path / "robot.xml"

    mjcf.write_text(chain_mjcf(ClosedChain.example("five-bar")))
    assert (
        main(["summary", "--robot", str(mjcf), "--tool-frame", "elbow_0", "--task-axes", "x,z"])
        == 0
    )
    assert "actuated: motor_0, motor_1" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["simulate", "--robot", "delta", "--stimulus", "sine"], "--stimulus"),
        (["simulate", "--robot", "delta", "--noise", "paper"], "--noise"),
        (["simulate", "--robot", "delta", "--ff", "closed_form"], "--ff"),
        (["simulate", "--robot", "no/such/robot.urdf"], "--robot"),
        (["summary", "--actuated", "a,b"], "--actuated"),
        (["summary", "--robot", "urdf/five-bar.urdf"], "actuated"),
    ],
)
def test_cli_bad_robot_arguments(argv, flag, capsys, monkeypatch):
    from itd_pin.cli import main

    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error:") and flag in err and err.count("\n") == 1
