"""`itd-pin identify` (itd_pin.cli.identify) on a CSV recording."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.mark.slow
def test_identify_cli_on_a_csv_recording(itd_setup, heavier_plant, tmp_path, capsys):
    """`itd-pin identify --data CSV --motor-constant K`: currents read, masses and friction
    printed and in the JSON, the identified model predicts the forces better than the nominal."""
    import json

    from itd_pin.cli import main
    from itd_pin.experiments import identification as ex

    robot, _, _, _ = itd_setup
    exc, true, friction, _ = heavier_plant
    rec, _ = ex.record(robot, true, friction, exc.motion, 2.0, seed=3)
    cols = ["t"] + [f"q{i}_m" for i in range(6)] + [f"i{i}_A" for i in range(6)]
    path = tmp_path / "rec.csv"
    data = np.column_stack([rec.time, rec.positions, rec.forces / 2.5])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="")
    out = tmp_path / "id.json"
    argv = ["identify", "--data", str(path), "--motor-constant", "2.5", "--held-forces"]
    assert main([*argv, "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["residual_force_rms_N"] < 0.1 * report["residual_force_rms_nominal_N"]
    assert "validation_force_rms_N" not in report  # in-sample, not called a validation
    out_text = capsys.readouterr().out
    assert "actuator_0.m + ..." in out_text and "in-sample" in out_text
    assert main(["identify", "--data", str(path)]) == 2  # currents without a motor constant
    assert "motor constant" in capsys.readouterr().err
