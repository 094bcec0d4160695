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
from itd_pin.design._realistic import predict
from itd_pin.design.load import PERIOD_S
from itd_pin.design.report import (
    ATTENUATION_TOLERANCE_DB,
    FORCE_TOLERANCE,
    SETTLE_S,
    _attenuation_from_run,
    agreement,
    check_outputs,
    confirmed_better,
    report_text,
    resimulate,
    write_report,
)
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
    assert doc["baseline"]["resimulated"] is None  # nothing re-simulated when none is asked
    assert [d["index"] for d in doc["designs"]] == sorted(int(i) for i in tiny.pareto)
    for d in doc["designs"]:
        assert set(d) >= {"parameters", "urdf", "actuated", "criteria", "constraints_met",
                          "pareto", "resimulated"}  # fmt: skip
        assert set(d["criteria"]) >= SCHEMA and d["resimulated"] is None
        assert d["agreement"] is None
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


def _itd2():
    fam = family("itd-hexapod")
    return fam, fam.default(), fam.member(fam.default()), Target()


def test_the_realistic_prediction_without_friction_or_noise_is_the_criteria():
    """The realistic plant's prediction with friction and sensing noise left out is the
    criteria's model: its attenuation equals ``evaluate``'s (measured 1e-4 dB apart) and its
    peak force the batched closed-loop inverse dynamics' over one period of the load at the
    controller's rate (the linear force against the nonlinear one; measured 0.19 %)."""
    from itd_pin.design._load_forces import load_forces
    from itd_pin.design.load import design_load

    fam, x, member, target = _itd2()
    pred = predict(member, target, SETTLE_S + PERIOD_S, SETTLE_S)
    assert pred.attenuation_db == pytest.approx(
        evaluate(fam, x, target).criteria["attenuation_db"], abs=0.01)  # fmt: skip
    peaks = load_forces(member.chain, design_load(PERIOD_S, target.load_seed, target.activity))
    assert pred.peak_force_N == pytest.approx(peaks.peak_force.max(), rel=0.005)
    assert np.all(pred.friction == 0.0)


def test_the_friction_steady_state_is_the_simulation_sample_by_sample():
    """The ITD II default on a plant with the default friction (2 N s/m + 0.2 N) and a
    noiseless 1 ms-late sensor: the predicted tip deviation equals ``simulate()``'s sample by
    sample on the settled record to 1 % of its RMS (measured 0.26 %), the force to 1 % of the
    peak; friction takes the attenuation from 25.3 to 4.4 dB (its Coulomb part, uncompensated
    by the controller)."""
    from itd_pin.simulation.friction import Friction
    from itd_pin.simulation.plant import PlantConfig

    _, _, member, target = _itd2()
    home = member.chain.workspace.home
    tip_world = home[:3, :3] @ member.tip_in_tool
    pred = predict(member, target, SETTLE_S + PERIOD_S, SETTLE_S, friction=Friction())
    res = simulate(member.loop_robot, target.load().motion, motion.StaticPose(home),
                   target.controller(), Sensors(BaseSensor(delay=target.delay_s)),
                   PlantConfig(friction=Friction()), SETTLE_S + PERIOD_S, settle=SETTLE_S,
                   progress=False)  # fmt: skip
    mask = res.steady()
    err = res.tool_error[mask]
    tip = err[:, :3] + np.cross(err[:, 3:], tip_world)
    assert np.array_equal(res.time[mask], pred.time)
    rms = np.sqrt(np.mean(tip**2))
    assert np.sqrt(np.mean((tip - pred.tip) ** 2)) <= 0.01 * rms
    assert np.abs(res.force[mask] - pred.force).max() <= 0.01 * pred.peak_force_N
    assert pred.attenuation_db < 10.0


@pytest.mark.slow
def test_the_default_itd2_re_simulated_on_the_realistic_plant_agrees_with_its_prediction():
    """The issue's bounds on the default ITD II, Target(): re-simulated on the realistic plant
    (friction, the paper's noisy base sensor, distributed struts; 5 s), the attenuation within
    1 dB and the peak force within 5 % of the realistic plant's prediction (measured 0.04 dB,
    0.2 %), both far from the ideal criteria (25.3 dB, 2.94 N: friction and the sensor's noise
    are what the realistic plant adds)."""
    fam, x, _, target = _itd2()
    sim = resimulate(fam, x, target)
    gap = agreement(sim)
    assert abs(gap["attenuation_db"]) <= ATTENUATION_TOLERANCE_DB
    assert abs(gap["peak_force_N"]) <= FORCE_TOLERANCE
    assert gap["within"]
    crit = evaluate(fam, x, target).criteria
    assert sim["attenuation_db"] < crit["attenuation_db"] - 10.0
    assert sim["peak_force_N"] > 1.5 * crit["peak_force_N"]


def test_the_report_shows_the_prediction_and_the_re_simulation_and_what_holds():
    """report.md's cells: the criterion, the realistic prediction / the re-simulation with the
    gap and the verdict against the bounds; a design is confirmed better than the default on a
    re-simulated criterion only where its re-simulated value is."""
    crit = {"attenuation_db": 25.3, "peak_force_N": 2.94, "broadband_rms_m": 7e-6,
            "moving_mass_kg": 1.7, "envelope_m": 0.07}  # fmt: skip

    def sim(att, force, p_att, p_force):
        return {"attenuation_db": att, "peak_force_N": force,
                "predicted": {"attenuation_db": p_att, "peak_force_N": p_force}}  # fmt: skip

    base = {"criteria": crit, "parameters": {"a": 1.0}, "constraints_met": True,
            "resimulated": sim(4.6, 5.44, 4.65, 5.43)}  # fmt: skip
    better = {"index": 3, "criteria": crit, "parameters": {"a": 2.0}, "constraints_met": True,
              "better_than_baseline": ["attenuation_db", "peak_force_N", "moving_mass_kg"],
              "resimulated": sim(4.9, 5.60, 4.95, 5.58)}  # fmt: skip
    off = {**better, "index": 4, "resimulated": sim(4.9, 6.0, 6.1, 5.58)}
    assert confirmed_better(better, base) == ["attenuation_db", "moving_mass_kg"]
    assert confirmed_better(off, base) == []  # 1.2 dB and 7.5 % off its prediction
    doc = {"family": "itd-hexapod", "seed": 0, "budget": 4, "search": {},
           "target": {"attenuation_db": 15.0, "band_hz": [6.0, 12.0], "side_load_N": 0.25,
                      "sensing": None}, "baseline": base, "designs": [better, off]}  # fmt: skip
    text = report_text(doc)
    assert "| default | 25.30; 4.65 / 4.60 (-0.05 dB, within 1 dB) | 2.940; 5.430 / 5.440 " \
           "(+0.2%, within 5 %) |" in text  # fmt: skip
    assert "6.10 / 4.90 (-1.20 dB, outside 1 dB)" in text and "(+7.5%, outside 5 %)" in text
    assert "better on attenuation_db, moving_mass_kg on the realistic plant (confirmed" in text


def test_a_friction_steady_state_not_found_is_a_convergence_error(monkeypatch):
    """Newton–Krylov giving up is the toolkit's typed error (its residual and iterations), which
    resimulate reports as the prediction's status, not a crash."""
    import scipy.optimize

    from itd_pin.exceptions import ConvergenceError
    from itd_pin.simulation.friction import Friction

    def gives_up(f, x0, **kwargs):
        raise scipy.optimize.NoConvergence(x0)

    monkeypatch.setattr(scipy.optimize, "newton_krylov", gives_up)
    _, _, member, target = _itd2()
    with pytest.raises(ConvergenceError, match="friction's steady state") as info:
        predict(member, target, SETTLE_S + PERIOD_S, SETTLE_S, friction=Friction())
    assert info.value.residual > 1e-9 and info.value.iterations == 200
