"""Model-fidelity benchmark of any closed chain: its Pinocchio rungs on the example robots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from itd_pin.cli import main
from itd_pin.exceptions import InvalidInputError
from itd_pin.experiments import chain_fidelity, fidelity
from itd_pin.model.chain import ClosedChain

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ("gough-stewart", "delta", "five-bar")


def cell(robot, scenario, model, plant, duration, **extra):
    job = {"robot": robot, "scenario": scenario, "model": model, "plant": plant,
           "duration": duration, **extra}  # fmt: skip
    return chain_fidelity.run_cell(job)


@pytest.mark.parametrize("robot", EXAMPLES)
@pytest.mark.slow
def test_full_model_is_the_ideal_plants_own_and_dropping_velocity_terms_is_not(robot):
    """On the ideal plant (the chain itself) the full model's feed-forward is the force the
    plant needed to machine precision; at v = 0 it is off by far more than that."""
    high = chain_fidelity.scenarios(ClosedChain.example(robot))[1]
    full = cell(robot, high, "pinocchio", "ideal", 0.3)
    reduced = cell(robot, high, "pinocchio_no_velocity_terms", "ideal", 0.3)
    assert full["status"] == "ok" and reduced["status"] == "ok"
    assert full["needed_force_rms"] > 0
    assert full["ff_force_error_rms"] <= 1e-9 * full["needed_force_rms"]
    assert reduced["ff_force_error_rms"] > 1e-4 * reduced["needed_force_rms"]
    assert reduced["needed_force_rms"] == full["needed_force_rms"]  # the same plant and motion


@pytest.mark.slow
def test_the_five_bar_at_12_hz_needs_the_velocity_terms():
    """Dropping them more than doubles the tracking error of the five-bar's 12 Hz sine on
    its own (ideal) plant (the full run: 165 vs 406 µm rms, docs/FIDELITY.md)."""
    full = cell("five-bar", "track_high", "pinocchio", "ideal", 0.4)
    reduced = cell("five-bar", "track_high", "pinocchio_no_velocity_terms", "ideal", 0.4)
    assert reduced["tool_error_rms_m"] > 2.0 * full["tool_error_rms_m"]


def test_a_robot_from_a_file_runs_the_same_rungs():
    """``--robot PATH``: the five-bar's committed URDF loaded by path (no workspace: the
    default amplitude) is the ideal plant's own model too."""
    spec = {"path": str(ROOT / "urdf" / "five-bar.urdf"), "actuated": ["motor_0", "motor_1"],
            "root": "fixed", "tool": "end_effector", "task_axes": ["x", "z"]}  # fmt: skip
    c = cell(spec, "track_high", "pinocchio", "ideal", 0.3)
    assert c["robot"] == "five-bar" and c["status"] == "ok"
    assert c["ff_force_error_rms"] <= 1e-9 * c["needed_force_rms"]


def test_realistic_plant_needs_its_friction_and_its_own_parameters():
    """The realistic plant is not the model: the full model's force error is at least its
    friction's share, and the friction was paid for (the force needed includes it)."""
    c = cell("five-bar", "track_low", "pinocchio", "realistic", 0.3)
    assert c["friction_force_rms"] > 0
    assert c["ff_force_error_rms"] > 0.5 * c["friction_force_rms"]


def test_perturbed_chain_is_a_seeded_physical_copy():
    chain = ClosedChain.example("delta")
    a = chain.perturbed(0.05, 0.1, 0.5e-3, seed=7)
    b = chain.perturbed(0.05, 0.1, 0.5e-3, seed=7)
    for i in range(1, chain.model.njoints):
        m0, ma, mb = chain.model.inertias[i], a.model.inertias[i], b.model.inertias[i]
        assert ma.mass == mb.mass and np.array_equal(ma.lever, mb.lever)
        assert abs(ma.mass - m0.mass) <= 0.05 * m0.mass + 1e-15
        assert np.abs(ma.lever - m0.lever).max() <= 0.5e-3 + 1e-15
        assert np.all(np.linalg.eigvalsh(ma.inertia) >= 0)
    assert chain.model.inertias[1].mass != a.model.inertias[1].mass  # the original is kept
    zero = np.zeros(chain.nv)
    g0 = chain.inverse_dynamics(chain.q_reference, zero, zero).actuator
    ga = a.inverse_dynamics(a.q_reference, zero, zero).actuator
    assert np.abs(a.closure_residual(a.q_reference)).max() <= 1e-10
    assert not np.allclose(g0, ga, rtol=1e-3)
    with pytest.raises(InvalidInputError, match="mass_rel"):
        chain.perturbed(mass_rel=1.5)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--robot", "nope"], "--robot: 'nope' is neither one of"),
        (["--robot", "itd2", "--actuated", "a"], "--actuated: describes a robot file"),
        (["--robot", "delta", "--root", "sideways"], "--root"),
        (
            ["--robot", str(ROOT / "urdf" / "five-bar.urdf"), "--actuated", "motor_0,motor_1"],
            "has no tool frame and task axes; pass --tool-frame and --task-axes",
        ),
        (["--robot", str(ROOT / "urdf" / "five-bar.urdf")], "--actuated"),
    ],
)
def test_bad_robot_is_one_line_exit_2(argv, words, capsys, tmp_path):
    assert main(["fidelity", "--quick", "--out", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("itd-pin: error: ") and words in err[0]
    assert not (tmp_path / "out").exists()


def test_committed_chain_reports_are_generated_from_their_results():
    docs = ROOT / "docs" / "fidelity"
    results = fidelity.chain_results(docs)
    assert [r["robot"] for r in results] == list(EXAMPLES)
    for res in results:
        assert (docs / res["robot"] / "results.md").read_text() == chain_fidelity.table(res)
        assert not res["settings"]["quick"]
        assert len(res["cells"]) == len(res["scenarios"]) * len(chain_fidelity.MODELS) * 2
        assert all(c["status"] == "ok" for c in res["cells"])
        assert res["findings"] == chain_fidelity.findings(res)
        rel = res["findings"]["ideal_full_model_relative_force_error"]
        assert max(rel.values()) <= 1e-9
    itd = json.loads((docs / "results.json").read_text())
    text = (ROOT / "docs" / "FIDELITY.md").read_text()
    assert text == fidelity.report(docs)
    assert text.startswith(fidelity.doc(itd))  # the ITD II's part as its own generator writes it
