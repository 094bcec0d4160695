"""Identification: the closed-chain regressor, base parameters, estimation, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import load_closed_loop_model
from itd_pin.dynamics.closed_loop import closed_loop_inverse_dynamics
from itd_pin.identification.base import default_priority, find_base_parameters
from itd_pin.identification.friction import FrictionModel
from itd_pin.identification.regressor import ClosedChainRegressor, robot_states
from itd_pin.identification.states import random_states
from itd_pin.model import closures
from itd_pin.simulation.plant import Friction
from itd_pin.state import BodyState
from tests.conftest import random_motion_pair


def five_bar_urdf() -> str:
    """A planar five-bar (two actuated cranks on a hand-held base), closed by a spherical loop."""

    def link(name, length, mass):
        ixx = mass * length**2 / 12
        return (
            f'<link name="{name}"><inertial><origin xyz="{length / 2} 0.003 -0.002"/>'
            f'<mass value="{mass}"/><inertia ixx="{ixx * 0.1}" ixy="0" ixz="0" iyy="{ixx}" '
            f'iyz="0" izz="{ixx * 1.05}"/></inertial></link>'
        )

    def joint(name, parent, child, x, y, angle=0.0):
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x} {y} 0" rpy="0 0 {angle}"/><axis xyz="0 0 1"/>'
            '<limit lower="-3" upper="3" effort="10" velocity="10"/></joint>'
        )

    base = (
        '<link name="base"><inertial><mass value="1.0"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
    )
    parts = [base, link("crank_a", 0.10, 0.2), link("rod_a", 0.15, 0.1),
             link("crank_b", 0.10, 0.25), link("rod_b", 0.15, 0.12)]  # fmt: skip
    parts += [
        joint("motor_a", "base", "crank_a", -0.05, 0.0, 1.9),
        joint("elbow_a", "crank_a", "rod_a", 0.10, 0.0, -1.2),
        joint("motor_b", "base", "crank_b", 0.05, 0.0, 1.2),
        joint("elbow_b", "crank_b", "rod_b", 0.10, 0.0, 1.2),
    ]
    loop = (
        '<loop name="tip" type="spherical"><link1 link="rod_a" xyz="0.15 0 0"/>'
        '<link2 link="rod_b" xyz="0.15 0 0"/></loop>'
    )
    return '<robot name="five_bar">' + "".join(parts) + loop + "</robot>"


def five_bar():
    clm = load_closed_loop_model(five_bar_urdf(), root_joint="free_flyer")
    model = clm.model
    act = np.array([model.joints[clm.joint_id(n)].idx_v for n in ("motor_a", "motor_b")])
    reg = ClosedChainRegressor(clm, act, np.arange(6), FrictionModel(1e-2))
    q = pin.neutral(model)
    qa = [model.joints[clm.joint_id(n)].idx_q for n in ("motor_a", "motor_b")]
    elbows = [model.joints[clm.joint_id(n)].idx_q for n in ("elbow_a", "elbow_b")]
    q[qa] = 0.0
    q[elbows] = [-0.6, 0.6]
    q = closures.project_configuration(clm, reg.data, q, fixed_dofs=np.r_[np.arange(6), act])
    return clm, reg, q


def test_regressor_reproduces_closed_loop_inverse_dynamics_on_the_itd2(robot):
    """Y(q, v, a) π_true = F (closed-loop RNEA + closure solve), moving tilted base."""
    reg = ClosedChainRegressor.for_robot(robot, "distributed", FrictionModel())
    pi = reg.standard_parameters()
    rng = np.random.default_rng(3)
    pairs = [random_motion_pair(robot, rng) for _ in range(12)]
    tool, base = BodyState.stack([p[0] for p in pairs]), BodyState.stack([p[1] for p in pairs])
    qs, vs, accs, jacs = robot_states(robot, tool, base)
    for k, (t, b) in enumerate(pairs):
        ref = robot.closed_loop_forces(t, b, check_limits=False).actuator
        q, v, a = robot.state(t, b)
        for y in (reg(q, v, a), reg(qs[k], vs[k], accs[k], jacs[k])):
            assert np.abs(y @ pi - ref).max() <= 1e-9 * np.abs(ref).max()


def test_regressor_friction_columns_match_the_plant_friction(robot):
    fm = FrictionModel(smoothing_velocity=1e-3, stribeck_velocity=0.02)
    fr = Friction(
        viscous=np.arange(6) + 1.0,
        coulomb=np.full(6, 0.3),
        stribeck=np.full(6, 0.1),
        stribeck_velocity=0.02,
    )
    v = np.random.default_rng(0).normal(0, 0.02, 6)
    np.testing.assert_allclose(fm.force(fm.coefficients(fr), v), -fr.force(v), rtol=1e-14)


def test_regressor_on_a_hand_held_five_bar_matches_its_closed_loop_id():
    """Another closed chain: planar five-bar, 3-D loop (redundant rows), moving root."""
    clm, reg, q0 = five_bar()
    pi = reg.standard_parameters()
    rng = np.random.default_rng(5)
    qs, vs, accs = random_states(reg, q0, 10, rng, amplitude=0.2, root_motion=True)
    for q, v, a in zip(qs, vs, accs, strict=True):
        ref = closed_loop_inverse_dynamics(clm, reg.data, q, v, a, reg.actuated_v, reg.root_v)
        f = reg(q, v, a) @ pi - reg.friction.force(pi[reg.n_rigid :], v[reg.actuated_v])
        assert np.abs(f - ref.actuator).max() <= 1e-9 * np.abs(ref.actuator).max()


@pytest.mark.slow
def test_base_parameters_reproduce_the_forces_and_gather_the_masses(robot):
    reg = ClosedChainRegressor.for_robot(robot, "distributed", FrictionModel())
    rng = np.random.default_rng(4)
    pairs = [random_motion_pair(robot, rng, tilt=False) for _ in range(30)]
    base = BodyState.stack([BodyState.at_rest(np.eye(4))] * 30)
    tool = BodyState.stack([p[0] for p in pairs])
    w = reg.stack(*robot_states(robot, tool, base)[:3])
    bp = find_base_parameters(w, reg.names, priority=default_priority(reg.names, reg.body_masses()))
    pi = reg.standard_parameters()
    # the base regressor times the base parameters is the full regressor times the standard ones
    np.testing.assert_allclose(bp.reduce(w) @ bp.project(pi), w @ pi, rtol=0, atol=1e-10)
    assert np.linalg.matrix_rank(bp.reduce(w)) == bp.n_base
    # the base root's parameters never reach the actuators; nor a slider's inertia (it translates)
    assert {"root_joint.m", "root_joint.I_zz", "actuator_0.I_xx"} <= {
        reg.names[i] for i in bp.unidentifiable
    }
    # every slider mass leads a base parameter with its strut's masses gathered in
    expr = bp.expressions()
    for i in range(6):
        lead = [e for e in expr if e.startswith(f"actuator_{i}.m ")]
        assert lead and f"strut_{i}_u2.m" in lead[0]


# ----------------------------------------------------------- recordings and estimation
@pytest.fixture(scope="module")
def itd_setup():
    from itd_pin import Robot
    from itd_pin.identification.identify import structural_base_parameters

    robot = Robot.itd2()
    reg = ClosedChainRegressor.for_robot(robot)
    q_home = robot.configuration(robot.params.tool_home_in_base)
    return robot, reg, q_home, structural_base_parameters(reg, q_home)


@pytest.fixture(scope="module")
def heavier_plant(itd_setup):
    """The designer's excitation (1 Hz, 5 harmonics) on a plant with masses and inertias
    +20 % and friction on; its true base parameters."""
    from itd_pin import Robot
    from itd_pin.experiments import identification as ex
    from itd_pin.robots.itd2.excitation import design_excitation

    robot, reg, _, base = itd_setup
    exc = design_excitation(robot, reg, base, base_frequency=1.0, harmonics=5, n_grid=30, maxiter=0)
    true, friction = ex.heavier(robot.params, 1.2), ex.plant_friction()
    truth_std = ClosedChainRegressor.for_robot(Robot(true)).standard_parameters(friction=friction)
    return exc, true, friction, base.project(truth_std)


@pytest.mark.slow
def test_excitation_designer_lowers_the_condition_number_within_the_limits(itd_setup):
    from itd_pin.robots.itd2.excitation import design_excitation

    robot, reg, _, base = itd_setup
    exc = design_excitation(robot, reg, base, base_frequency=1.0, harmonics=3, n_grid=16, maxiter=1)
    assert exc.condition_number <= exc.initial_condition_number
    p = robot.params
    assert exc.peak_slider_speed <= 0.5 * p.slider_velocity_limit + 1e-9
    assert exc.peak_force <= 0.5 * p.actuator_force_limit + 1e-9 and exc.stroke_margin > 0
    assert np.isfinite(exc.condition_number) and exc.condition_number >= 1.0


@pytest.mark.slow
def test_excitation_scaling_holds_every_limit_or_raises(itd_setup):
    """The rescaling checks its last pass: a design with a tight speed limit ends inside it."""
    from itd_pin.robots.itd2.excitation import design_excitation

    robot, reg, _, base = itd_setup
    p = robot.params
    exc = design_excitation(robot, reg, base, base_frequency=2.0, harmonics=3, n_grid=16,
                            maxiter=0, speed=0.05, workspace=1.0)  # fmt: skip
    assert exc.peak_slider_speed <= 0.05 * p.slider_velocity_limit * (1 + 1e-12)


@pytest.mark.slow
def test_noise_free_identification_recovers_the_base_parameters(itd_setup, heavier_plant):
    """Exact samples of the perturbed plant: every base parameter (none held at the prior)
    comes back to 1e-6 relative — or, for the few whose share of the forces is itself
    below 1e-6 (e.g. a strut's axial inertia, 2e-8 kg m²), to a force share of 1e-9."""
    from itd_pin.experiments import identification as ex
    from itd_pin.identification.identify import identify

    robot, reg, q_home, base = itd_setup
    exc, true, friction, truth = heavier_plant
    rec, _ = ex.record(robot, true, friction, exc.motion, 2.0, noise=None, exact=True)
    res = identify(rec, reg, q_home, base=base, essential=0.0, condition_threshold=1e5,
                   consistent=False)  # fmt: skip
    err = np.abs(res.wls.values - truth)
    share = res.column_norms / res.force_norm
    significant = np.abs(truth) * share >= 1e-6
    assert significant.sum() >= 28
    assert np.all(err[significant] <= 1e-6 * np.abs(truth[significant]))
    assert np.all(err * share <= 1e-9)
    assert base.leads(".m").sum() == 7  # six sliders (with their struts' shares) and the tool
    assert res.wls.residual_rms.max() < 1e-9


@pytest.fixture(scope="module")
def identified_heavier(itd_setup, heavier_plant):
    """Identification from a noisy 4 s recording of the heavier plant."""
    from itd_pin.experiments import identification as ex
    from itd_pin.identification.identify import identify

    robot, reg, q_home, base = itd_setup
    exc, true, friction, _ = heavier_plant
    rec, _ = ex.record(robot, true, friction, exc.motion, 4.0, seed=1)
    return identify(rec, reg, q_home, base=base)


@pytest.mark.slow
def test_noisy_identification_masses_within_2_and_friction_within_5_percent(
    itd_setup, heavier_plant, identified_heavier
):
    """Encoder noise 1 µm, force noise 0.02 N, 1 ms sampling, 4 s, filtered and differentiated:
    WLS and the physically consistent fit both recover the masses (the nominal model is 20 %
    off) and the friction coefficients."""
    _, reg, _, base = itd_setup
    truth = heavier_plant[3]
    res = identified_heavier
    masses, fric = base.leads(".m"), base.independent >= reg.n_rigid
    for est in (res.wls, res.consistent):
        err = np.abs(est.values - truth)
        assert (err[masses] / truth[masses]).max() <= 0.02, est.method
        assert (err[fric] / truth[fric]).max() <= 0.05, est.method
    # the standard deviations cover the errors of the estimated parameters (WLS)
    est = res.estimated
    z = np.abs(res.wls.values - truth)[est] / res.wls.std[est]
    assert np.median(z) < 3.0
    # consistent: every body's pseudo-inertia positive (semi-)definite, mass > 0, forces
    # as good as WLS (the root's parameters never reach the actuators: left at the prior)
    pi = res.consistent.standard
    for b in range(1, reg.n_rigid // 10):
        pseudo = pin.PseudoInertia.FromDynamicParameters(pi[10 * b : 10 * b + 10]).toMatrix()
        eig = np.linalg.eigvalsh(pseudo)
        assert eig.min() >= -1e-12 * eig.max() and pi[10 * b] > 0
    assert res.consistent.residual_rms.max() <= 1.01 * res.wls.residual_rms.max()
    assert min(res.friction_coefficients("consistent").values()) >= 0


def test_recording_bad_input_is_refused_with_the_cause(tmp_path):
    from itd_pin.exceptions import RecordingError
    from itd_pin.identification.data import Recording

    t = np.arange(200) * 1e-3
    q = np.zeros((200, 6))
    f = np.ones((200, 6))
    causes = {}
    for key, call in {
        "too_short": lambda: Recording(t[:10], q[:10], f[:10]),
        "time_not_increasing": lambda: Recording(np.r_[t[:50], t[49:199]], q, f),
        "nan": lambda: Recording(t, np.where(np.arange(200)[:, None] == 70, np.nan, q), f),
        "units": lambda: Recording(t, q + 25.0, f),
        "motor_constant": lambda: Recording.from_arrays(t, q, currents=f, motor_constant=0.0),
    }.items():
        with pytest.raises(RecordingError) as exc:
            call()
        causes[key] = exc.value.cause
    assert causes == {k: k for k in causes}
    path = tmp_path / "rec.csv"
    path.write_text("t,q0_mm,F0\n" + "\n".join(f"{x},0,1" for x in t))
    with pytest.raises(RecordingError, match=r"q0_mm.*'m'") as exc:
        Recording.from_csv(path)
    assert exc.value.cause == "units"
    path.write_text("t,q99999999999,F0\n" + "\n".join(f"{x},0,1" for x in t))
    with pytest.raises(RecordingError, match="only 3 columns") as exc:  # no 1e11-long scan
        Recording.from_csv(path)
    assert exc.value.cause == "missing_column"
    path.write_text("t,q0,q1,F0\n" + "\n".join(f"{x},0,0,1" for x in t))
    with pytest.raises(RecordingError, match="1 F columns for 2"):
        Recording.from_csv(path)
    cols = ",".join([f"q{i}" for i in range(6)] + [f"i{i}" for i in range(6)])
    path.write_text(f"t,{cols}\n" + "\n".join(f"{x}," + ",".join(["0"] * 6 + ["2"] * 6) for x in t))
    rec = Recording.from_csv(path, motor_constant=1.5)
    np.testing.assert_allclose(rec.forces, 3.0)


def test_poorly_exciting_recording_names_its_unidentifiable_parameters(itd_setup):
    """One slider moving alone cannot separate the masses of the others."""
    from itd_pin.exceptions import PoorExcitationError
    from itd_pin.identification.data import Recording
    from itd_pin.identification.identify import identify

    _, reg, q_home, base = itd_setup
    t = np.arange(300) * 2e-3
    q = np.zeros((300, 6))
    q[:, 0] = 2e-3 * np.sin(2 * np.pi * 2.0 * t)
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    rec = Recording(t, q, np.ones((300, 6)), qd, qdd)
    with pytest.raises(PoorExcitationError) as exc:
        identify(rec, reg, q_home, base=base)
    assert exc.value.condition_number > exc.value.threshold and exc.value.unidentifiable
    assert "condition number" in str(exc.value)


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


@pytest.mark.slow
def test_identified_feedforward_matches_the_true_plant_on_fig4(heavier_plant, identified_heavier):
    """Fig. 4 (12 Hz, 1 mm) on the heavier plant with friction: the identified model's
    feed-forward within 1 dB of the one that knows the plant, and better than the nominal
    model's by several dB (measured 7.6 dB over 1 s: docs/IDENTIFICATION.md)."""
    from itd_pin.experiments import identification as ex

    _, true, friction, _ = heavier_plant
    res = ex.fig4_feedforward(identified_heavier, true, friction, duration=0.6)
    assert abs(res["identified_minus_true_db"]) <= 1.0
    assert res["nominal_minus_identified_db"] >= 3.0
    assert res["transfer_db"]["pd_only"] > res["transfer_db"]["nominal"]


def test_identification_doc_quotes_the_committed_simulation():
    """docs/IDENTIFICATION.md's results block is generated from the committed report, and the
    report meets the issue's bounds (20 s at 1 kHz, plant +20 %, friction on)."""
    import json
    from pathlib import Path

    from itd_pin.experiments import identification as ex

    root = Path(__file__).resolve().parents[2]
    report = json.loads((root / "docs" / "identification" / "simulate.json").read_text())
    text = (root / "docs" / "IDENTIFICATION.md").read_text(encoding="utf-8")
    assert ex.updated_doc(text, report) == text
    assert report["mass_relative_error_max"] <= 0.02
    assert report["friction_relative_error_max"] <= 0.05
    assert report["validation_force_rms_N"] < report["validation_force_rms_nominal_N"]
    assert abs(report["fig4"]["identified_minus_true_db"]) <= 1.0
    assert report["fig4"]["nominal_minus_identified_db"] > 0


def test_regressor_accepts_a_closed_chain_hand_held_gough_stewart():
    """A ClosedChain (the Gough-Stewart example, free root): the regressor takes its
    actuators and root, and reproduces its own closed-loop inverse dynamics."""
    from itd_pin.model.chain import ClosedChain

    chain = ClosedChain.example("gough-stewart")
    reg = ClosedChainRegressor(chain, friction=None)
    pi = reg.standard_parameters()
    rng = np.random.default_rng(8)
    q0 = chain.q_reference
    base = BodyState(np.eye(4), rng.normal(size=6) * 0.2, rng.normal(size=6))
    qa0 = chain.actuator_positions(q0)
    for _ in range(4):
        qa = qa0 + rng.uniform(-0.005, 0.005, qa0.size)
        q, v, a = chain.state(qa, rng.normal(size=qa.size) * 0.1, rng.normal(size=qa.size), base)
        ref = chain.inverse_dynamics(q, v, a).actuator
        assert np.abs(reg(q, v, a) @ pi - ref).max() <= 1e-9 * np.abs(ref).max()
