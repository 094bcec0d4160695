"""`itd-pin reproduce`: the quick run works, executors agree, generated documents cannot drift."""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import pytest

from itd_pin.cli import main
from itd_pin.experiments import paper, timing, timing_fit, timing_fit_report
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


RECOMPUTE_RTOL = 1e-9
"""Relative bound between a committed number and the same run now: the runs are
deterministic and a change that reorders floating point moves a result by at most 1e-12
relative (README); 1e-9 leaves room for another platform's BLAS."""


def test_the_paper_profile_is_the_fitted_structure_and_its_numbers_are_the_codes():
    """The paper profile is the fit's best (structure, mass to the gram); its committed
    numbers are what the code gives now: Fig. 4 PD and PD+FF, Fig. 5 PD+FF and Fig. 9's
    PD+FF circle (seed 0) rerun at the committed durations, to :data:`RECOMPUTE_RTOL`."""
    fit = json.loads(COMMITTED_FIT.read_text())
    best = fit["ranking"][0]
    prof = paper.PAPER_PROFILE
    for key in ("sensor_delay", "reference_delay", "feedforward_delay", "gravity_path", "hold"):
        assert getattr(prof, key) == best["profile"][key], key
    assert abs(prof.slider_mass - best["profile"]["slider_mass"]) <= 0.5e-3  # rounded to 1 g
    res = json.loads(COMMITTED.read_text())
    assert res["profile"] == prof.as_dict()
    ex = res["experiments"]
    runs = (("fig4", "none", "transfer"), ("fig4", "closed_form", "transfer"))
    runs += (("fig5", "closed_form", "transfer"), ("fig9", "closed_form", "mean_m"))
    for exp, ff, key in runs:
        case = {"experiment": exp, "ff": ff, "duration": res["settings"]["durations_s"][exp]}
        now = paper.run_case({**case, "profile": prof.as_dict()})[key]
        mode = "pd" if ff == "none" else "ff"
        assert now == pytest.approx(ex[exp][mode][key], rel=RECOMPUTE_RTOL), (exp, ff)


def test_the_best_realisable_structures_numbers_are_the_codes():
    """fit.json's best realisable row is what the code gives now: its calibrated Fig. 4 PD
    and its Fig. 5 PD+FF rerun at the fit's (quick) durations, to :data:`RECOMPUTE_RTOL`;
    with its reference one sample late (the sensor's latency) its Fig. 5 PD+FF is the timing
    model's (the A ω τ_r floor, 6.3e-3, as the loop passes it), within the model's 15 %,
    two orders above the paper's 6.5e-5."""
    fit = json.loads(COMMITTED_FIT.read_text())
    row = fit["ranking_realisable"][0]
    prof = paper.profile(row["profile"])
    assert prof.realisable and row["realisable"]
    for key, exp, ff in (("fig4_pd", "fig4", "none"), ("fig5_ff", "fig5", "closed_form")):
        now = timing_fit._run(prof, exp, ff)["transfer"]
        assert now == pytest.approx(row["values"][key], rel=RECOMPUTE_RTOL), key
    model = timing_fit._model(prof, 1.0, "closed_form")
    assert abs(row["values"]["fig5_ff"] / model - 1) <= 0.15
    floor = timing.reference_delay_floor(20e-3, 1.0, prof.sensor_delay) / 20e-3
    assert model > 0.5 * floor and row["values"]["fig5_ff"] > 30 * 6.5e-5


# the fit's keys and where `reproduce` puts them, written out here (not timing_fit's table)
FIT_KEY_PATHS = {
    "fig4_pd": "fig4.pd.transfer",
    "fig4_ff": "fig4.ff.transfer",
    "fig5_pd": "fig5.pd.transfer",
    "fig5_ff": "fig5.ff.transfer",
    "fig8_delay": "fig8.max_delay_for_0p3mm_s",
    "fig9_pd_mean": "fig9.pd.mean_m",
    "fig9_pd_std": "fig9.pd.std_m",
    "fig9_ff_mean": "fig9.ff.mean_m",
    "fig9_ff_std": "fig9.ff.std_m",
}


def _scored_keys(row: dict) -> set[str]:
    """The keys the fit's score depends on, found by moving each distance by 1 dB."""
    base = timing_fit.fit_score(row["errors_db"])
    out = set()
    for key in row["errors_db"]:
        moved = dict(row["errors_db"], **{key: row["errors_db"][key] + 1.0})
        if timing_fit.fit_score(moved) != pytest.approx(base, abs=1e-9):
            out.add(key)
    return out


def test_roles_in_results_are_the_fits_targets():
    """Every number of the committed results carries its role; under the paper profile the
    fit targets are the numbers the fit's score depends on (recomputed by perturbing the
    score, not read from the JSON), the calibration is Fig. 4 PD (the mass is solved for
    it: moving it does not change the score), and everything else is a prediction or an
    input; the device profile has no fit target. The tables' role columns say the same."""
    fit = json.loads(COMMITTED_FIT.read_text())
    scored = _scored_keys(fit["ranking"][0])
    assert scored == {k for k in FIT_KEY_PATHS if k != "fig4_pd"}
    assert "fig4_pd" not in scored  # the calibration target does not enter the score
    # ...because the mass is solved for it: under every simulated structure it is 0.3
    for row in fit["ranking"] + fit["also_simulated"]:
        assert abs(row["errors_db"]["fig4_pd"]) <= timing_fit.CALIBRATION_TOL_DB
    table = (ROOT / "docs" / "reproduction" / "results.md").read_text().splitlines()[2:]
    for path, col in ((COMMITTED, 4), (COMMITTED_DEVICE, 7)):
        res = json.loads(path.read_text())
        roles = res["roles"]
        assert roles == timing_fit.result_roles(res["profile"]["name"], res["experiments"])
        leaves = set(timing_fit.result_roles("x", res["experiments"]))
        assert set(roles) == leaves  # every number has one
        assert set(roles.values()) <= set(timing_fit.ROLES)
        fitted = res["profile"]["name"] == "paper"
        assert roles[FIT_KEY_PATHS["fig4_pd"]] == "calibration"
        for key in scored:
            assert roles[FIT_KEY_PATHS[key]] == ("fit target" if fitted else "prediction"), key
        assert (list(roles.values()).count("fit target") > 0) == fitted
        for leaf in (
            "fig6.pd.transfer",
            "fig6.coriolis_centripetal_normal_over_inertial",
            "fig7.ff",
        ):
            assert roles[leaf] == "prediction"
        cells = [row.split(" | ")[col].strip(" |") for row in table]
        expected = ["calibration"] + ["fit target" if fitted else "prediction"] * 3
        expected += ["prediction"] * 5 + ["fit target" if fitted else "prediction"] * 5
        assert cells == expected
    doc = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    assert "Every other number is a prediction" not in doc
    # the best realisable structure is chosen by the same score: the same fit targets
    assert _scored_keys(fit["ranking_realisable"][0]) == scored
    for row in fit["ranking_realisable"]:
        assert abs(row["errors_db"]["fig4_pd"]) <= timing_fit.CALIBRATION_TOL_DB
    realisable_part = doc.split("### The best realisable structure", 1)[1].split("\n## ", 1)[0]
    assert "fit targets" in realisable_part
    assert "prediction" not in realisable_part.replace("is its prediction", "")


def _synthetic_fit() -> dict:
    """Three structures: A best overall, B best without Fig. 5 PD+FF (the model screens B
    out on Fig. 5 PD+FF alone: it is the best on the model's other three numbers)."""
    keys = [k for k, _, _ in timing_fit.NUMBERS]

    def screen_row(name, fig5_ff, others=1.0):
        errors = dict.fromkeys(timing_fit.MODELLED, others)
        errors["fig5_ff"] = fig5_ff
        return {"profile": {"name": name}, "score_db": 1.0, "errors_db": errors}

    def sim_row(name, errs):
        e = dict.fromkeys(keys, 1.0) | errs
        return {
            "profile": {"name": name, "slider_mass": 0.4},
            "describe": name,
            "values": {k: 10 ** (v / 20) for k, v in e.items()},
            "errors_db": e,
            "score_db": timing_fit.fit_score(e),
        }

    screen = [screen_row("A", 0.0), screen_row("C", 0.0), screen_row("B", 30.0, 0.5)]
    for r in screen:
        r["score_db"] = timing_fit.screen_score(r)
    ranking = [sim_row("A", {"fig4_ff": 2.0}), sim_row("C", {"fig4_ff": 3.0})]
    also = [sim_row("B", {"fig4_ff": 0.0, "fig5_ff": 20.0})]
    return {"screen": screen, "ranking": ranking, "also_simulated": also}


def test_leave_one_out_reranks_without_the_number(monkeypatch):
    """Left out, a number leaves the screen and the score: with Fig. 5 PD+FF left out the
    structure the full fit never simulated wins and predicts it 20 dB off; left out, a
    number the winner already fits best changes nothing."""
    monkeypatch.setattr(timing_fit, "SIMULATED", 2)
    fit = _synthetic_fit()
    assert [r["profile"]["name"] for r in timing_fit.screened(fit["screen"])] == ["A", "C"]
    rows = {r["left_out"]: r for r in timing_fit.leave_one_out(fit)}
    assert set(rows) == {k for k, _, _ in timing_fit.NUMBERS}
    assert rows["fig5_ff"]["structure"] == "B"
    assert rows["fig5_ff"]["distance_db"] == pytest.approx(20.0)
    assert rows["fig5_ff"]["predicted"] == pytest.approx(10.0)
    assert rows["fig4_ff"]["structure"] == "A"  # A and C tie on the other seven numbers...
    assert rows["fig4_ff"]["near"] == 2  # ...both reported, spanning 2..3 dB
    assert rows["fig4_ff"]["near_range_db"] == pytest.approx([2.0, 3.0])
    assert rows["fig9_pd_std"]["structure"] == "A"
    assert rows["fig9_pd_std"]["score_db"] == pytest.approx(
        timing_fit.fit_score(fit["ranking"][0]["errors_db"], tuple(
            k for k, _, _ in timing_fit.NUMBERS if k != "fig9_pd_std"
        ))
    )  # fmt: skip


def test_committed_leave_one_out_is_the_fits():
    """fit.json's two leave-one-outs (the whole grid's, the realisable rows') are what its
    screen and simulations give, fit.md and REPRODUCTION.md show both, each covers every
    scored number, and the realisable one chooses realisable structures only."""
    fit = json.loads(COMMITTED_FIT.read_text())
    assert fit["leave_one_out"] == timing_fit.leave_one_out(fit)
    assert fit["leave_one_out_realisable"] == timing_fit.leave_one_out(fit, only_realisable=True)
    md = (ROOT / "docs" / "reproduction" / "fit.md").read_text()
    assert md == timing_fit_report.fit_markdown(fit)
    doc = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    structures = {p.name: p for p in timing_fit.grid()}
    for key in ("leave_one_out", "leave_one_out_realisable"):
        assert [r["left_out"] for r in fit[key]] == [k for k, _, _ in timing_fit.NUMBERS]
        table = timing_fit_report.leave_one_out_table(fit, key)
        assert table in md and table in doc
    for r in fit["leave_one_out_realisable"]:
        assert structures[r["structure"]].realisable, r["structure"]
    best_r = fit["ranking_realisable"][0]
    assert paper.profile(fit["best_realisable"]).realisable
    assert best_r["profile"] == fit["best_realisable"]
    assert f"Best realisable: {best_r['describe']}" in doc


def test_timing_grid_and_screen():
    """224 documented structures, 56 realisable, each row's flag its structure's; the
    committed screen is what the model gives now (the best, the worst and the best
    realisable); a late reference (a sensor latency or a reference delay: every realisable
    structure has one) cannot give the paper's Fig. 5 PD+FF (the A ω τ_r floor): > 30 dB
    off."""
    structures = {p.name: p for p in timing_fit.grid()}
    assert len(structures) == 224
    fit = json.loads(COMMITTED_FIT.read_text())
    assert len(fit["screen"]) == 224
    assert sum(r["realisable"] for r in fit["screen"]) == 56
    for row in fit["screen"] + fit["ranking"] + fit["ranking_realisable"]:
        assert row["realisable"] == structures[row["profile"]["name"]].realisable
    first_r = next(r for r in fit["screen"] if r["realisable"])
    for row in (fit["screen"][0], fit["screen"][-1], first_r):
        now = timing_fit.model_scores(structures[row["profile"]["name"]])
        assert now["score_db"] == pytest.approx(row["score_db"], abs=1e-6)
    late = [
        r
        for r in fit["screen"]
        if r["profile"]["reference_delay"] + r["profile"]["sensor_delay"] > 0
    ]
    assert late and all(r["errors_db"]["fig5_ff"] > 30 for r in late)
    assert {r["profile"]["name"] for r in fit["screen"] if r["realisable"]} <= {
        r["profile"]["name"] for r in late
    }
    assert fit["best"]["reference_delay"] == 0.0
