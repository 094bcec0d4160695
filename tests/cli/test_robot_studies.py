"""``--robot`` on the studies beyond ``simulate``: ``estimation-study`` runs its cells on
another hand-held robot, ``identify --data`` identifies another robot's recording (its own
regressor and reference assembly); what a study cannot apply to is refused in
``test_contract.py``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from itd_pin.cli import main


def test_an_estimation_cell_of_another_robot_is_its_closed_loop():
    """A cell with ``"robot": "gough-stewart"`` is that chain's run with the cell's settings
    (its tool held at its reference assembly, the 12 Hz sine, the measured base 1 ms late),
    not the ITD II's."""
    from itd_pin import motion
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.experiments import estimation
    from itd_pin.model.chain import ClosedChain
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    jobs = estimation.jobs(quick=True, robot="gough-stewart")
    assert jobs and all(j["robot"] == "gough-stewart" for j in jobs)
    assert all("robot" not in j for j in estimation.jobs(quick=True))
    job = next(j for j in jobs if j["kind"] == "measured" and j["scenario"] == "sine_12")
    cell = estimation.run_cell({**job, "duration": 0.3})
    chain = ClosedChain.example("gough-stewart")
    home = chain.tool_pose(chain.q_reference)
    run = simulate(
        chain, motion.sine("x", 1e-3, 12.0), motion.StaticPose(home),
        ControllerConfig(ff_lead=0.5e-3), Sensors(BaseSensor(job["latency_s"])),
        PlantConfig(step=1e-3), 0.3, seed=0, progress=False,
    )  # fmt: skip
    assert cell["status"] == "ok"
    assert cell["transfer"] == pytest.approx(run.transfer_factor(), rel=1e-12)
    itd = estimation.run_cell({k: v for k, v in job.items() if k != "robot"} | {"duration": 0.3})
    assert abs(itd["transfer"] - cell["transfer"]) > 1e-3  # the ITD II's differs


@pytest.mark.slow
def test_identify_data_of_another_robot_recovers_its_base_parameters(tmp_path):
    """``identify --data --robot five-bar`` on a noise-free recording of a perturbed
    five-bar (its masses and inertias ±20 %; forces from its closed-loop inverse dynamics
    along a multi-sine of the tool): the identified mass parameters equal the perturbed
    chain's base parameters (1e-4 relative: the filter and the differentiator), the in-sample
    force error is far below the nominal model's."""
    from itd_pin import motion
    from itd_pin.identification.identify import structural_base_parameters
    from itd_pin.identification.regressor import ClosedChainRegressor
    from itd_pin.model.chain import ClosedChain

    chain = ClosedChain.example("five-bar")
    true = chain.perturbed(mass_rel=0.2, inertia_rel=0.2, seed=1)
    amplitudes, frequencies, phases = np.zeros((3, 6)), np.ones((3, 6)), np.zeros((3, 6))
    amplitudes[:, 0], frequencies[:, 0] = [0.01, 0.006, 0.004], [1.0, 2.3, 3.7]
    amplitudes[:, 2], frequencies[:, 2] = [0.01, 0.005, 0.004], [1.3, 2.9, 4.1]
    phases[:, 2] = [0.5, 1.0, 2.0]
    tool = motion.MultiSine(amplitudes, frequencies, phases, chain.tool_pose(chain.q_reference))
    rows, q = [], None
    for t in np.arange(2001) * 1e-3:
        q, v, a = true.tool_state(tool.state(float(t)), q_guess=q)
        rows.append([t, *true.actuator_positions(q), *true.inverse_dynamics(q, v, a).actuator])
    path = tmp_path / "five.csv"
    np.savetxt(path, rows, delimiter=",", header="t,q0,q1,F0,F1", comments="")
    out = tmp_path / "id.json"
    argv = ["identify", "--data", str(path), "--robot", "five-bar", "--json", str(out)]
    assert main(argv) == 0
    report = json.loads(out.read_text())
    reg = ClosedChainRegressor.for_robot(chain)
    base = structural_base_parameters(reg, chain.q_reference)
    truth = dict(zip(base.base_names(), base.project(
        ClosedChainRegressor.for_robot(true).standard_parameters()), strict=True))  # fmt: skip
    masses = [n for n in report["identified"] if n.split(" ")[0].endswith(".m")]
    assert masses
    for name in masses:
        assert report["identified"][name]["wls"] == pytest.approx(truth[name], rel=1e-4), name
    assert report["residual_force_rms_N"] < 0.01 * report["residual_force_rms_nominal_N"]
