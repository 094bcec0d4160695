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
    # the >= 10 dB and latency-floor claims are recomputed by test_the_claims_hold_when_recomputed
    # every case carries its broadband error beside its transfer; the hand at rest its floor
    for c in res["cells"]:
        if c["status"] == "ok":
            assert c["rms_m"] > 0, c
            assert ("transfer" in c) == c["scenario"].startswith("sine_"), c
    assert {c["scenario"] for c in res["cells"]} >= {"still", "circle"}
    assert set(f["noise_floor_rms_m"]) >= {"ideal", "tracker 10 ms"}
    # both shipped grades consistent, every sensor error on
    rows = res["consistency"]
    assert [r["imu"] for r in rows] == list(estimation.GRADES)
    for r in rows:
        assert set(r) >= {"imu", "nees_mean", "dof", "fraction_in_band"}
        assert r["dof"] == 24 and estimation.consistent(r), r


CLAIM_GAIN_DB = 10.0
"""[dB] the report's claim: the estimator beats the tracker alone at 12 Hz by at least this."""


@pytest.mark.slow
def test_the_claims_hold_when_recomputed():
    """docs/ESTIMATION.md's claims, from cells run now at the quick durations (not read from
    the committed JSON): the tactical estimator at 10 ms beats the tracker alone by >= 10 dB
    at 12 Hz and stays below the 10 ms latency floor at 1 Hz, and so does every sensitivity
    row (each unconfirmed figure 4x worse, a 60 Hz tracker)."""
    from itd_pin.experiments.executor import map_jobs

    quick = estimation.QUICK_DURATIONS
    rows = {r["name"]: r for r in estimation.sensings(quick=True) + estimation.sensitivity_rows()}
    wanted = [("estimator tactical 10 ms", "sine_12"), ("estimator tactical 10 ms", "sine_1")]
    wanted += [("tracker 10 ms", "sine_12"), ("tracker 10 ms at 60 Hz", "sine_12")]
    for r in estimation.sensitivity_rows():
        if r["kind"] == "estimator":
            wanted += [(r["name"], "sine_12"), (r["name"], "sine_1")]
    jobs = [
        {**rows[name], "scenario": sc, "duration": quick.get(sc, quick["sine"])}
        for name, sc in wanted
    ]
    cells = map_jobs(estimation.run_cell, jobs, "process")
    assert all(c["status"] == "ok" for c in cells), [c["status"] for c in cells]
    f = estimation.findings({"cells": cells, "settings": {"latencies_s": [10e-3]}})
    assert f["gain_over_tracker_12hz_db"] >= CLAIM_GAIN_DB
    assert f["error_1hz_m"] < f["latency_floor_1hz_m"]
    n_sens = sum(r["kind"] == "estimator" for r in estimation.sensitivity_rows())
    assert len(f["sensitivity"]) == n_sens
    for row in f["sensitivity"]:
        assert row["gain_over_tracker_12hz_db"] >= CLAIM_GAIN_DB, row
        assert row["error_1hz_m"] < f["latency_floor_1hz_m"], row


def test_a_consistency_row_is_the_filters_nees_with_every_error_on():
    """One short run per grade, live: the row's fields, its band the χ² law's, and the
    filter consistent on it (the study's full rows: test_committed_consistency_rows_...)."""
    from scipy.stats import chi2

    for job in estimation.consistency_jobs(quick=True):
        row = estimation.run_consistency({**job, "seeds": 1, "duration_s": 1.0})
        assert row["imu"] == job["imu"] and row["dof"] == 24 and row["runs"] == 1
        assert row["nees_band"] == pytest.approx(list(chi2.ppf([0.025, 0.975], 24)))
        assert row["fraction_in_band"] >= 0.9, row
        lo, hi = row["nees_band"]
        assert lo < row["nees_mean"] < hi, row


@pytest.mark.slow
def test_committed_consistency_rows_are_recomputed_by_the_code():
    """The committed rows are the code's: seeded runs, the same to the last digit."""
    res = json.loads((ROOT / "docs" / "estimation" / "results.json").read_text())
    jobs = estimation.consistency_jobs(quick=res["settings"]["quick"])
    assert [estimation.run_consistency(j) for j in jobs] == res["consistency"]


def test_the_hand_at_rest_shows_each_sensings_noise_floor():
    """The ``still`` scenario: no disturbance, so ideal sensing holds the tool to rounding
    and the tracker's noise through the feed-forward is the whole tool error."""
    job = {"latency_s": 10e-3, "scenario": "still", "duration": 0.3}
    ideal = estimation.run_cell({**job, "name": "ideal", "kind": "ideal", "imu": None})
    noisy = estimation.run_cell({**job, "name": "tracker", "kind": "tracker", "imu": None})
    assert ideal["status"] == noisy["status"] == "ok" and "transfer" not in noisy
    assert ideal["rms_m"] < 1e-12  # [m] at rest, ideal sensing: the loop holds the tool
    assert noisy["rms_m"] > 1e-6, noisy["rms_m"]  # [m] the tracker's 50 µm noise, through


@pytest.mark.slow
def test_a_sensitivity_cell_worsens_the_named_figure_only():
    job = next(j for j in estimation.jobs(quick=True) if j["name"].endswith("accel noise ×4"))
    cell = estimation.run_cell({**job, "scenario": "sine_12", "duration": 0.3})
    base = estimation.run_cell({**job, "imu_scaled": [], "scenario": "sine_12", "duration": 0.3})
    assert cell["status"] == base["status"] == "ok"
    assert cell["transfer"] != base["transfer"]  # the scaled noise reaches the run
