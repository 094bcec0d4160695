"""The simulate command (itd_pin.cli.simulate): metrics, plot and data written, bad input writing
nothing, the full loop for any chain and what a chain does not have refused by flag."""

from __future__ import annotations

import json

import pytest

from itd_pin.cli import main
from itd_pin.simulation.loop import SimulationResult


def test_simulate_writes_metrics_plot_and_data(tmp_path, capsys):
    out = {k: tmp_path / f"run.{k}" for k in ("json", "png", "npz", "csv")}
    argv = [
        "simulate",
        "--stimulus",
        "sine",
        "--axis",
        "x",
        "--amplitude",
        "1e-3",
        "--frequency",
        "12",
        "--duration",
        "0.3",
        "--json",
        str(out["json"]),
        "--plot",
        str(out["png"]),
        "--npz",
        str(out["npz"]),
        "--csv",
        str(out["csv"]),
    ]
    assert main(argv) == 0
    assert "transfer factor on x" in capsys.readouterr().out
    metrics = json.loads(out["json"].read_text())
    assert set(metrics["transfer"]) == {"x", "y", "z", "rx", "ry", "rz"}
    assert 0 < metrics["transfer"]["x"] < 1
    assert {"rms_m", "max_m", "rms_rad", "settings"} <= set(metrics)
    assert out["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out["npz"].stat().st_size > 0 and out["csv"].read_text().startswith("t,")


def test_simulate_bad_input_writes_nothing(tmp_path, capsys):
    js = tmp_path / "m.json"
    assert main(["simulate", "--omega", "-5", "--duration", "0.1", "--json", str(js)]) == 2
    assert "omega" in capsys.readouterr().err
    assert not js.exists()
    assert main(["simulate", "--delay", "0.0015", "--duration", "0.1", "--json", str(js)]) == 2
    assert not js.exists()
    bad = tmp_path / "hand.csv"
    bad.write_text("t,x\n0,1\n")
    assert main(["simulate", "--stimulus", "csv", "--base-csv", str(bad), "--json", str(js)]) == 2
    assert "header must be" in capsys.readouterr().err
    assert not js.exists()


@pytest.mark.slow
def test_cli_runs_the_full_loop_for_any_chain(tmp_path, capsys):
    """``simulate --robot``: saturation, limits line, plot, npz, csv, JSON, base sensing."""
    from itd_pin.cli import main

    files = {k: tmp_path / f"run.{k}" for k in ("png", "npz", "csv", "json")}
    argv = ["simulate", "--robot", "gough-stewart", "--duration", "0.05", "--saturate"]
    argv += ["--base-sensing", "ideal", "--frequency", "5"]
    for kind, path in files.items():
        argv += [f"--{'plot' if kind == 'png' else kind}", str(path)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.startswith("gough-stewart: feed-forward pinocchio, Ω = 60 1/s, base sensing ideal")
    assert "transfer factor on x" in text and "(limit 20 N)" in text
    assert all(p.stat().st_size > 0 for p in files.values())
    back = SimulationResult.load_npz(files["npz"])
    assert back.settings["saturate"] and back.settings["actuator_limits"]["force_N"] == 20.0
    assert main(["simulate", "--robot", "delta", "--duration", "0.02"]) == 0
    text = capsys.readouterr().out
    assert "(limit 5 N m)" in text and "rad/s" in text and "(x y z controlled)" in text


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--robot", "delta", "--base-sensing", "tracker"], "--base-sensing"),
        (["--robot", "delta", "--plant-struts", "lumped"], "--plant-struts"),
        (["--robot", "gough-stewart", "--ff", "closed_form"], "--ff"),
    ],
)
def test_cli_refuses_what_a_chain_does_not_have(argv, flag, capsys):
    from itd_pin.cli import main

    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error:") and flag in err and err.count("\n") == 1


def test_simulate_reads_the_registries(capsys):
    """``--robot``'s help lists the registered file formats; ``--ff`` takes what the robot's
    registry entry offers (a member registered for chains too), and a refused name lists it."""
    from itd_pin.cli import main
    from itd_pin.control import feedforward
    from itd_pin.model.chain import ClosedChain
    from itd_pin.model.formats import describe_formats

    assert main(["simulate", "--help"]) == 0
    assert describe_formats()[1:] in " ".join(capsys.readouterr().out.split())
    feedforward.register("chain_test_ff", lambda robot, config: None, ClosedChain)
    try:
        assert main(["simulate", "--robot", "five-bar", "--ff", "bogus"]) == 2
    finally:
        feedforward.unregister("chain_test_ff")
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error: --ff: expected one of") and "chain_test_ff" in err


def test_the_header_says_the_sensing_in_its_own_settings():
    """The run's header reads the base sensing's own settings (its kind, its pure delay),
    not the flag: the default sensing by its delay, another by its kind and its delay."""
    from itd_pin.cli.simulate import _sensing_words
    from itd_pin.control.sensors import BaseSensor

    def words(sensing):
        return _sensing_words({"base_sensing": sensing.settings(), "delay_s": sensing.delay})

    assert words(BaseSensor(1e-3)) == "delay 1 ms"
    assert words(BaseSensor(0.0)) == "base sensing ideal"

    class Mine(BaseSensor):
        def settings(self):
            return {"kind": "mine"}

    assert words(Mine(2e-3)) == "base sensing mine, delay 2 ms"


@pytest.mark.parametrize(
    "command, old, dest",
    [
        ("simulate", "--plant-struts", "plant_struts"),
        ("bode", "--plant-struts", "plant_struts"),
        ("urdf", "--strut-model", "strut_model"),
    ],
)
def test_variant_is_the_generic_flag_of_a_robots_variant(command, old, dest):
    """``--variant`` sets what the ITD II's older flag sets (``--plant-struts``,
    ``urdf --strut-model``: kept, the same option)."""
    from itd_pin.cli import parse_args

    assert getattr(parse_args([command, "--variant", "lumped"]), dest) == "lumped"
    assert getattr(parse_args([command, old, "lumped"]), dest) == "lumped"
