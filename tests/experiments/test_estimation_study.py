"""The estimation study: one cell runs; the committed report is generated from its results."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from itd_pin.experiments import estimation

ROOT = Path(__file__).resolve().parents[2]


def test_a_cell_runs_and_reports_its_transfer_factor():
    cell = estimation.run_cell(
        {
            "name": "estimator tactical 10 ms",
            "kind": "estimator",
            "latency_s": 10e-3,
            "imu": "tactical",
            "scenario": "sine_12",
            "duration": 0.3,
        }
    )
    assert cell["status"] == "ok"
    assert 0 < cell["transfer"] < 0.2  # far below the tracker alone (> 1 at 12 Hz, 10 ms)


def test_committed_estimation_report_is_generated_from_its_results():
    res = json.loads((ROOT / "docs" / "estimation" / "results.json").read_text())
    assert (ROOT / "docs" / "ESTIMATION.md").read_text() == estimation.doc(res)
    assert (ROOT / "docs" / "estimation" / "results.md").read_text() == estimation.table(res)
    assert res["findings"] == estimation.findings(res)
    f = res["findings"]
    assert f["gain_over_tracker_12hz_db"] >= 10.0
    assert f["error_1hz_m"] < f["latency_floor_1hz_m"]
    # the findings survive each figure without a primary source made 4x worse (and a 60 Hz tracker)
    assert len(f["sensitivity"]) == sum(
        r["kind"] == "estimator" for r in estimation.sensitivity_rows()
    )
    for row in f["sensitivity"]:
        assert row["gain_over_tracker_12hz_db"] >= 10.0, row
        assert row["error_1hz_m"] < f["latency_floor_1hz_m"], row


@pytest.mark.slow
def test_a_sensitivity_cell_worsens_the_named_figure_only():
    job = next(j for j in estimation.jobs(quick=True) if j["name"].endswith("accel noise ×4"))
    cell = estimation.run_cell({**job, "scenario": "sine_12", "duration": 0.3})
    base = estimation.run_cell({**job, "imu_scaled": [], "scenario": "sine_12", "duration": 0.3})
    assert cell["status"] == base["status"] == "ok"
    assert cell["transfer"] != base["transfer"]  # the scaled noise reaches the run
