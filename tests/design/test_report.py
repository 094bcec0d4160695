"""itd_pin.design.report: the re-simulation's attenuation read from a time series as the
criteria define it (checked on a run the linear model describes), and the report's files
(designs.json's schema, one loadable URDF per Pareto design, the figure, report.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.design import Target, evaluate, family
from itd_pin.design.load import PERIOD_S
from itd_pin.design.report import SETTLE_S, _attenuation_from_run, check_outputs, write_report
from itd_pin.design.search import search
from itd_pin.exceptions import InvalidInputError, OutputPathError
from itd_pin.simulation.loop import simulate

SCHEMA = {"attenuation_db", "worst_axis_attenuation_db", "broadband_rms_m", "peak_force_N",
          "peak_speed_m_s", "workspace_ok", "min_conditioning", "side_load_N",
          "min_clearance_m", "moving_mass_kg", "envelope_m"}  # fmt: skip


@pytest.mark.slow
def test_the_time_series_attenuation_is_the_predicted_one_on_a_linear_run():
    """The Gough–Stewart default under the design load, no friction, a noiseless 1 ms-late
    base sensor (what the criteria assume): the attenuation read from the run equals the
    linearised prediction to 0.5 dB (the issue's bound for the criterion; measured 0.01 dB),
    on a record of one period of the load after the settling; a record too short to resolve
    the load's tones is refused, not fitted."""
    fam = family("gough-stewart")
    member, target = fam.member(fam.default()), Target()
    predicted = evaluate(fam, fam.default(), target).criteria["attenuation_db"]
    load, home = target.load(), member.chain.workspace.home
    tip = home[:3, :3] @ member.tip_in_tool
    res = simulate(member.chain, load.motion, motion.StaticPose(home), target.controller(),
                   Sensors(BaseSensor(delay=target.delay_s)), None, SETTLE_S + PERIOD_S,
                   settle=SETTLE_S, progress=False)  # fmt: skip
    got = _attenuation_from_run(res, load, target.band_hz, tip)
    assert got == pytest.approx(predicted, abs=0.5)
    short = simulate(member.chain, load.motion, motion.StaticPose(home), target.controller(),
                     Sensors(BaseSensor(delay=target.delay_s)), None, 2.0,
                     progress=False)  # fmt: skip
    with pytest.raises(InvalidInputError, match="does not resolve the load's tones"):
        _attenuation_from_run(short, load, target.band_hz, tip)


@pytest.fixture(scope="module")
def tiny():
    return search(family("gough-stewart"), None, budget=8, seed=1, scheduler="serial",
                  population=4)  # fmt: skip


def test_the_report_writes_the_issue_schema_and_a_urdf_per_pareto_design(tiny, tmp_path):
    from itd_pin.model.chain import ClosedChain

    doc = write_report(tiny, tmp_path / "out", json_path=tmp_path / "d.json", n_resimulate=0)
    out = tmp_path / "out"
    assert {p.name for p in out.iterdir()} == {"pareto.png", "designs.json", "report.md", "urdf"}
    assert json.loads((out / "designs.json").read_text()) == json.loads(
        (tmp_path / "d.json").read_text())  # fmt: skip
    assert set(doc) >= {"family", "seed", "budget", "target", "baseline", "designs"}
    assert doc["family"] == "gough-stewart" and doc["seed"] == 1 and doc["budget"] == 8
    assert set(doc["baseline"]["criteria"]) >= SCHEMA
    assert [d["index"] for d in doc["designs"]] == sorted(int(i) for i in tiny.pareto)
    for d in doc["designs"]:
        assert set(d) >= {"parameters", "urdf", "actuated", "criteria", "constraints_met",
                          "pareto", "resimulated"}  # fmt: skip
        assert set(d["criteria"]) >= SCHEMA and d["resimulated"] is None
        e = tiny.evaluations[d["index"]]
        assert list(d["parameters"].values()) == list(e.x)
        chain = ClosedChain.from_urdf(str(out / d["urdf"]), d["actuated"], root="free")
        robot = tiny.family.robot(e.x)  # the URDF is that design's robot
        assert chain.model.nq == robot.model.nq
        mass = [sum(i.mass for i in c.model.inertias) for c in (chain, robot)]
        assert mass[0] == pytest.approx(mass[1], rel=1e-12)
    text = (out / "report.md").read_text()
    assert "| default |" in text and f"| #{doc['designs'][0]['index']} |" in text


def test_a_path_that_cannot_be_written_is_refused_before_the_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputPathError):
        check_outputs(blocker)
    with pytest.raises(OutputPathError):
        check_outputs(tmp_path / "ok", json_path=tmp_path)
    assert np.all([not (tmp_path / "ok").exists()])
