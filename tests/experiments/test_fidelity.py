"""Model-fidelity benchmark on a reduced run: the physics it must show, and determinism."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from itd_pin.exceptions import InvalidInputError
from itd_pin.experiments import fidelity

ROOT = Path(__file__).resolve().parents[2]


def cell(scenario, model, plant, duration, **extra):
    return fidelity.run_cell(
        {"scenario": scenario, "model": model, "plant": plant, "duration": duration, **extra}
    )


@pytest.mark.slow
def test_closed_form_and_pinocchio_lumped_are_the_same_physics_on_the_ideal_plant():
    a = cell("fig5", "closed_form", "ideal", 1.2)
    b = cell("fig5", "pinocchio_lumped", "ideal", 1.2)
    assert a["transfer_db"] == pytest.approx(b["transfer_db"], abs=1e-6)
    assert a["ff_force_error_rms_N"] < 1e-9 and b["ff_force_error_rms_N"] < 1e-9


@pytest.mark.slow
def test_rotation_needs_the_velocity_terms():
    full = cell("fig6", "closed_form", "ideal", 1.2)
    reduced = cell("fig6", "closed_form_no_velocity_terms", "ideal", 1.2)
    assert reduced["transfer_db"] - full["transfer_db"] >= 6.0


@pytest.mark.slow
def test_distributed_model_tracks_the_realistic_plant_force_better():
    """The realistic plant (distributed struts, friction, perturbed parameters) seen through
    noise-free sensors: the distributed model's feed-forward force is closer to what the
    plant needs, and its tool error is no worse. (With the paper's noise both are
    noise-limited; docs/FIDELITY.md.)"""
    for scenario, duration in (("fig4", 0.4), ("fig6", 1.2)):
        cf = cell(scenario, "closed_form", "realistic", duration, sensors="ideal")
        dist = cell(scenario, "pinocchio_distributed", "realistic", duration, sensors="ideal")
        assert dist["ff_force_error_rms_N"] < cf["ff_force_error_rms_N"], scenario
        assert dist["transfer_db"] <= cf["transfer_db"] + 0.1, scenario
        assert cf["friction_force_rms_N"] > 0


def test_same_seed_same_cells():
    a = cell("tremor", "closed_form", "realistic", 0.3)
    b = cell("tremor", "closed_form", "realistic", 0.3)
    assert a == b


def test_committed_fidelity_report_is_generated_from_its_results():
    res = json.loads((ROOT / "docs" / "fidelity" / "results.json").read_text())
    assert (ROOT / "docs" / "fidelity" / "results.md").read_text() == fidelity.table(res)
    assert (ROOT / "docs" / "FIDELITY.md").read_text() == fidelity.report(
        ROOT / "docs" / "fidelity"
    )
    keys = {
        "scenario",
        "model",
        "plant",
        "transfer_db",
        "tool_error_rms_m",
        "tool_error_max_m",
        "ff_force_error_rms_N",
    }
    assert all(keys <= set(c) for c in res["cells"])
    assert len(res["cells"]) == len(fidelity.SCENARIOS) * len(fidelity.MODELS) * 2
    assert not res["settings"]["quick"]


@pytest.mark.slow
def test_identified_rung_removes_most_of_the_realistic_plants_force_error():
    """The 'identified' rung: parameters and friction identified on the realistic plant; its
    feed-forward force error is a fraction of the best physics-only model's (which has no
    friction and the nominal parameters)."""
    spec = fidelity.identify_plant("realistic")
    ident = cell("fig4", "identified", "realistic", 0.4, sensors="ideal", identified=spec)
    dist = cell("fig4", "pinocchio_distributed", "realistic", 0.4, sensors="ideal")
    assert ident["ff_force_error_rms_N"] < 0.1 * dist["ff_force_error_rms_N"]
    assert ident["transfer_db"] < dist["transfer_db"] - 10.0


def test_the_cli_runs_the_study_registered_for_the_robot(tmp_path, monkeypatch, capsys):
    """``itd-pin fidelity --robot NAME`` runs the study registered for NAME (here a
    recording one for the five-bar) and prints its table; the ITD II's own is its models x
    plants study; a robot without one gets the chain rungs."""
    from itd_pin.cli import main

    assert fidelity.robot_study("itd2") == (fidelity.run, fidelity.table)
    assert fidelity.robot_study("delta") is None
    calls = []

    def study(out, quick, executor, json_path, report_path):
        calls.append((Path(out).name, quick))
        return {"rows": 3}

    monkeypatch.setattr(fidelity, "_ROBOT_STUDIES", fidelity._ROBOT_STUDIES.copy())
    fidelity.register_robot_study("five-bar", study, lambda res: f"| rows | {res['rows']} |")
    with pytest.raises(InvalidInputError, match="registered already"):
        fidelity.register_robot_study("itd2", study, str)
    out = tmp_path / "out"
    assert main(["fidelity", "--robot", "five-bar", "--quick", "--out", str(out)]) == 0
    assert calls == [("out", True)]
    assert "| rows | 3 |" in capsys.readouterr().out


def test_same_physics_is_reported_as_a_bound_below_rounding_and_as_a_value_above():
    """The closed form vs Pinocchio-lumped difference is rounding on the ideal plant (it moved
    from 1.49e-10 to 2.49e-10 dB between two runs of the same code): below
    SAME_PHYSICS_DB the report states the bound, which a re-run reproduces; a real
    difference is printed as its value."""
    assert fidelity.SAME_PHYSICS_DB == 1e-9
    assert fidelity._same_physics(2.49e-10) == "below 1e-9 dB (rounding)"
    assert fidelity._same_physics(1.5e-9) == "1.50e-09 dB"
    assert fidelity._same_physics(None) == "— dB"
