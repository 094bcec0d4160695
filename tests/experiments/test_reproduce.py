"""`itd-pin reproduce`: the quick run works, executors agree, generated documents cannot drift."""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest

from itd_pin.cli import main
from itd_pin.experiments import paper, timing_fit
from itd_pin.experiments.report import TABLE_END, TABLE_START, reproduction_doc, results_table

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "docs" / "reproduction" / "results.json"
COMMITTED_DEVICE = ROOT / "docs" / "reproduction" / "device" / "results.json"
COMMITTED_FIT = ROOT / "docs" / "reproduction" / "fit.json"


@pytest.mark.slow
def test_quick_reproduce_writes_well_formed_results(tmp_path, capsys):
    out = tmp_path / "rep"
    js = tmp_path / "results.json"
    assert main(["reproduce", "--quick", "--out", str(out), "--json", str(js)]) == 0
    res = json.loads(js.read_text())
    ex = res["experiments"]
    for fig in ("fig4", "fig5", "fig6"):
        for mode in ("pd", "ff"):
            assert isinstance(ex[fig][mode]["transfer"], float) and ex[fig][mode]["transfer"] > 0
    assert isinstance(ex["fig6"]["coriolis_centripetal_over_inertial"], float)
    assert len(ex["fig7"]["omega"]) == len(ex["fig7"]["pd"]) == len(ex["fig7"]["ff"])
    assert len(ex["fig8"]["delay_s"]) == len(ex["fig8"]["pd"]) == len(ex["fig8"]["ff"])
    assert isinstance(ex["fig8"]["max_delay_for_0p3mm_s"], float)
    for mode in ("pd", "ff"):
        assert ex["fig9"][mode]["mean_m"] > 0 and ex["fig9"][mode]["std_m"] > 0
    assert {"settings", "versions"} <= set(res)
    assert res["profile"]["name"] == "paper"  # the default
    for reading in ("", "_rms", "_peak"):
        assert ex["fig8"][f"max_delay_for_0p3mm{reading}_s"] > 0
    for mode in ("pd", "ff"):
        stats = ex["fig9"][mode]["over_seeds"]
        assert ex["fig9"][mode]["seeds"] == paper.QUICK_FIG9_SEEDS
        assert stats["centre_unsigned_mean_m"]["std"] > 0
        # the signed radius error cannot exceed the unsigned distance
        assert abs(stats["tip_signed_mean_m"]["mean"]) <= stats["tip_unsigned_mean_m"]["mean"]
    for k in range(4, 10):
        png = out / f"fig{k}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert (out / "results.md").read_text() == results_table(res)
    # the paper's trends, in the quick run already
    assert ex["fig4"]["ff"]["transfer"] < ex["fig4"]["pd"]["transfer"]
    pd7 = ex["fig7"]["pd"]
    assert all(a > b for a, b in itertools.pairwise(pd7))
    ff8 = ex["fig8"]["ff"]
    assert all(a < b for a, b in itertools.pairwise(ff8))


@pytest.mark.slow
def test_dask_cluster_gives_the_same_results_as_the_local_pool():
    distributed = pytest.importorskip("distributed")
    cases = [
        {"experiment": "fig4", "ff": ff, "duration": 0.2, "omega": w}
        for ff in ("none", "closed_form")
        for w in (40.0, 60.0)
    ]
    local = paper.run_cases(cases, executor="process")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        assert all(
            addr.startswith("tcp://127.0.0.1") for addr in client.scheduler_info()["workers"]
        )
        remote = paper.run_cases(cases, executor=client)
    assert [r["transfer"] for r in remote] == [r["transfer"] for r in local]
    serial = paper.run_cases(cases, executor="serial")
    assert [r["transfer"] for r in serial] == [r["transfer"] for r in local]


def test_committed_report_and_readme_are_generated_from_the_committed_results():
    res = json.loads(COMMITTED.read_text())
    device = json.loads(COMMITTED_DEVICE.read_text())
    fit = json.loads(COMMITTED_FIT.read_text())
    assert (res["profile"]["name"], device["profile"]["name"]) == ("paper", "device")
    table = results_table(res, device)
    assert (ROOT / "docs" / "reproduction" / "results.md").read_text() == table
    assert (ROOT / "docs" / "REPRODUCTION.md").read_text() == reproduction_doc(res, device, fit)
    readme = (ROOT / "README.md").read_text()
    block = re.search(re.escape(TABLE_START) + r"\n(.*?)" + re.escape(TABLE_END), readme, re.S)
    assert block, "README has no generated reproduction table"
    assert block.group(1) == table, "README's table differs from docs/reproduction/results.md"
    assert not res["settings"]["quick"], "the committed reproduction must be a full run"
    assert not device["settings"]["quick"]


def test_the_paper_profile_is_the_fitted_structure_and_holds_its_errors():
    """The paper profile is the fit's best; under it Fig. 4 PD is within 1 dB of 0.3 and every
    other published number within the fit's worst distance (+1 dB for the full durations)."""
    fit = json.loads(COMMITTED_FIT.read_text())
    best = fit["ranking"][0]
    prof = paper.PAPER_PROFILE
    for key in ("sensor_delay", "reference_delay", "feedforward_delay", "gravity_path", "hold"):
        assert getattr(prof, key) == best["profile"][key], key
    assert abs(prof.slider_mass - best["profile"]["slider_mass"]) <= 1e-3  # rounded to 1 g
    ex = json.loads(COMMITTED.read_text())["experiments"]
    assert abs(20 * np.log10(ex["fig4"]["pd"]["transfer"] / 0.3)) <= 1.0
    ours = {
        "fig4_ff": ex["fig4"]["ff"]["transfer"],
        "fig5_pd": ex["fig5"]["pd"]["transfer"],
        "fig5_ff": ex["fig5"]["ff"]["transfer"],
        "fig8_delay": ex["fig8"]["max_delay_for_0p3mm_s"],
        "fig9_pd_mean": ex["fig9"]["pd"]["mean_m"],
        "fig9_pd_std": ex["fig9"]["pd"]["std_m"],
        "fig9_ff_mean": ex["fig9"]["ff"]["mean_m"],
        "fig9_ff_std": ex["fig9"]["ff"]["std_m"],
    }
    for key, _, ref in timing_fit.NUMBERS:
        assert abs(timing_fit.db(ours[key], ref)) <= best["worst_db"] + 1.0, key


def test_timing_grid_and_screen():
    """28 documented structures; the committed screen is what the model gives now; a late
    reference cannot give the paper's Fig. 5 PD+FF (the A ω τ_r floor): > 30 dB off."""
    structures = {p.name: p for p in timing_fit.grid()}
    assert len(structures) == 28
    fit = json.loads(COMMITTED_FIT.read_text())
    assert len(fit["screen"]) == 28
    for row in (fit["screen"][0], fit["screen"][-1]):
        now = timing_fit.model_scores(structures[row["profile"]["name"]])
        assert now["score_db"] == pytest.approx(row["score_db"], abs=1e-6)
    late = [r for r in fit["screen"] if r["profile"]["reference_delay"] > 0]
    assert late and all(r["errors_db"]["fig5_ff"] > 30 for r in late)
    assert fit["best"]["reference_delay"] == 0.0
