"""Under-actuated chains are chains (issue 27): built, their passive and idle directions
told apart, simulated, and their inverse dynamics exact only where it can be."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ActuationError, ClosedChain
from itd_pin.simulation.plant import Plant, PlantConfig

ZOO = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"


@pytest.fixture(scope="module")
def delta() -> ClosedChain:
    """Gepetto's robot_delta: mobility 5 for 2 motors (three rods spinning between their
    joints: idle)."""
    return ClosedChain.load(ZOO / "robot_delta")


def _centres_of_mass(chain: ClosedChain, q: np.ndarray) -> np.ndarray:
    """World positions (k, 3) of the bodies with mass: an oracle independent of the
    Jacobians (placements only)."""
    data = chain.model.createData()
    pin.forwardKinematics(chain.model, data, q)
    return np.array(
        [
            data.oMi[j].act(chain.model.inertias[j].lever)
            for j in range(1, chain.model.njoints)
            if chain.model.inertias[j].mass > 0
        ]
    )


def test_counts(delta):
    assert (delta.mobility, delta.n_actuated, delta.n_passive) == (5, 2, 3)
    assert not delta.fully_actuated
    five = ClosedChain.example("five-bar")
    assert five.fully_actuated and five.n_passive == 0
    assert five.passive_directions().shape == (five.nv, 0)


def test_passive_directions_are_the_closures_null_space_with_the_actuators_held(delta):
    basis = delta.passive_directions()
    assert basis.shape == (delta.nv, 3)
    np.testing.assert_allclose(basis.T @ basis, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(delta.closure_jacobian(delta.q_reference) @ basis, 0, atol=1e-12)
    assert np.all(basis[delta.actuated_v] == 0)
    # moving along one keeps the loops closed to second order
    for k in range(3):
        eps = 1e-5
        q = pin.integrate(delta.model, delta.q_reference, eps * basis[:, k])
        assert np.abs(delta.closure_residual(q)).max() < 1e-8


def test_idle_directions_move_no_centre_of_mass_and_the_others_do(delta):
    moving, idle = delta.split_passive_directions()
    assert idle.shape[1] == 3 and moving.shape[1] == 0
    assert delta.idle_directions().shape == (delta.nv, 3)
    com0, eps = _centres_of_mass(delta, delta.q_reference), 1e-6
    for d in idle.T:
        com = _centres_of_mass(delta, pin.integrate(delta.model, delta.q_reference, eps * d))
        assert np.abs(com - com0).max() < 1e-5 * eps  # second order only (eps ** 2)
    talos = ClosedChain.load(ZOO / "talos_like")  # mobility 7, 6 motors: one moving
    moving, idle = talos.split_passive_directions()
    assert (moving.shape[1], idle.shape[1]) == (1, 0)
    com0 = _centres_of_mass(talos, talos.q_reference)
    com = _centres_of_mass(talos, pin.integrate(talos.model, talos.q_reference, eps * moving[:, 0]))
    assert np.abs(com - com0).max() > 1e-4 * eps  # first order (a 1 mm lever)


def test_inverse_dynamics_refuses_unless_least_squares(delta):
    q, v, a = delta.q_reference, np.zeros(delta.nv), np.zeros(delta.nv)
    with pytest.raises(ActuationError, match=r"under-actuated .*least_squares=True"):
        delta.inverse_dynamics(q, v, a)
    # a motion the actuators can produce (forward dynamics of given forces): recovered
    forces = np.array([0.3, -0.2])
    v = delta.passive_directions()[:, 0] * 0.0
    acc = delta.forward_dynamics(q, v, forces)
    out = delta.inverse_dynamics(q, v, acc, least_squares=True)
    np.testing.assert_allclose(out.actuator, forces, atol=1e-8)
    assert out.residual < 1e-9
    # one they cannot (talos_like's passive, non-idle direction accelerated): the
    # least-squares forces and their residual
    talos = ClosedChain.load(ZOO / "talos_like")
    q, v = talos.q_reference, np.zeros(talos.nv)
    acc_bad = talos.forward_dynamics(q, v, np.zeros(6)) + 1e3 * talos.passive_directions()[:, 0]
    out = talos.inverse_dynamics(q, v, acc_bad, least_squares=True)
    assert out.residual > 1e-6
    n_a = talos.n_actuated
    system = np.zeros((talos.nv, n_a + out.closure.size))
    system[talos.actuated_v, np.arange(n_a)] = 1.0
    system[:, n_a:] = talos.closure_jacobian(q).T
    tau = pin.rnea(talos.model, talos.data, q, v, acc_bad)
    gap = system @ np.r_[out.actuator, out.closure] - tau
    assert np.abs(gap).max() == pytest.approx(out.residual, rel=1e-9)
    np.testing.assert_allclose(system.T @ gap, 0, atol=1e-9 * np.abs(tau).max())  # LS optimum


def test_a_fully_actuated_chain_ignores_least_squares():
    five = ClosedChain.example("five-bar")
    q, v = five.q_reference, np.zeros(five.nv)
    a = np.zeros(five.nv)
    exact = five.inverse_dynamics(q, v, a)
    same = five.inverse_dynamics(q, v, a, least_squares=True)
    assert np.array_equal(exact.actuator, same.actuator)


def test_the_plant_simulates_an_under_actuated_chain(delta):
    plant = Plant(delta, PlantConfig(step=1e-3))
    run = plant.simulate(None, np.zeros(2), 0.2, delta.q_reference, np.zeros(delta.nv))
    assert run.status == "ok" and np.max(run.closure_residual) <= 1e-9
    energy = np.array([plant.energy(q, v) for q, v in zip(run.q, run.v, strict=True)])
    kinetic = max(
        plant.energy(q, v) - plant.energy(q, 0 * v) for q, v in zip(run.q, run.v, strict=True)
    )
    assert kinetic > 1e-6  # it fell
    assert np.abs(energy - energy[0]).max() <= 1e-6 * kinetic


def test_over_actuation_is_still_refused_and_one_motor_less_accepted():
    with pytest.raises(ActuationError, match="over-actuated"):
        ClosedChain.load(ZOO / "5bar_linkage_iso6d", actuated=["mot1", "mot2", "free1"])
    one = ClosedChain.load(ZOO / "5bar_linkage_iso6d", actuated=["mot1"])  # mobility 2
    assert (one.mobility, one.n_actuated, one.n_passive) == (2, 1, 1)


def test_the_summary_lists_passive_and_idle_directions(delta):
    from itd_pin.chain_summary import chain_summary, format_chain_summary

    summary = chain_summary(delta, n_samples=0)
    st = summary["structure"]
    assert (st["mobility"], st["passive_directions"], st["idle_directions"]) == (5, 3, 3)
    assert "mot1_rod1" in st["unlimited_joints"]
    rest = np.zeros(delta.nv)
    held = delta.inverse_dynamics(delta.q_reference, rest, rest, least_squares=True)
    assert summary["home_forces"]["actuator"] == held.actuator.tolist()
    text = format_chain_summary(summary)
    assert "under-actuated: 3 passive directions, 3 of them idle" in text
    assert "least squares" in text
    five = format_chain_summary(chain_summary(ClosedChain.example("five-bar"), n_samples=0))
    assert "under-actuated" not in five and "least squares" not in five
    assert "no position limit" not in five


def test_the_centre_of_mass_velocities_the_idle_test_reads_are_the_derivatives():
    """The map the idle split reads (each body's centre-of-mass velocity, joint axes) equals
    finite differences of the centres of mass stepped with pin.integrate (talos_like, a
    seeded random velocity)."""
    talos = ClosedChain.load(ZOO / "talos_like")
    model, q = talos.model, talos.q_reference
    v = np.random.default_rng(3).normal(size=talos.nv)
    velocity = talos._body_motion_map(q) @ v  # 3 rows per body with mass, no tool
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    rotations = [
        data.oMi[j].rotation for j in range(1, model.njoints) if model.inertias[j].mass > 0
    ]
    eps = 1e-7
    ahead = _centres_of_mass(talos, pin.integrate(model, q, eps * v))
    behind = _centres_of_mass(talos, pin.integrate(model, q, -eps * v))
    world = (ahead - behind) / (2 * eps)
    local = np.concatenate([r.T @ w for r, w in zip(rotations, world, strict=True)])
    np.testing.assert_allclose(velocity, local, atol=1e-6 * np.abs(local).max())


def test_idle_directions_held_or_simulated(delta):
    """chain.with_idle_held() locks one passive joint per idle direction at the reference
    assembly: the same mechanism in the same place, fully actuated here; the plant runs
    either (robot_delta's thin rods spin with little inertia: the motors' paths agree to
    1e-6 rad over 0.1 s)."""
    held = delta.with_idle_held()
    assert (held.mobility, held.n_passive, held.fully_actuated) == (2, 0, True)
    assert held.idle_directions().shape[1] == 0 and "idle held" in held.source
    assert held.nv == delta.nv - 3 and held.actuated == delta.actuated
    before, after = delta.model.createData(), held.model.createData()
    pin.framesForwardKinematics(delta.model, before, delta.q_reference)
    pin.framesForwardKinematics(held.model, after, held.q_reference)
    for f, frame in enumerate(delta.model.frames):
        g = [i for i, h in enumerate(held.model.frames) if h.name == frame.name]
        np.testing.assert_allclose(
            after.oMf[g[0]].homogeneous, before.oMf[f].homogeneous, atol=1e-9
        )
    runs = []
    for chain in (delta, held):
        plant = Plant(chain, PlantConfig(step=5e-4))
        runs.append(plant.simulate(None, np.zeros(2), 0.1, chain.q_reference, np.zeros(chain.nv)))
    assert np.ptp(runs[0].actuator_q, axis=0).max() > 0.1  # [rad] they fell
    np.testing.assert_allclose(runs[1].actuator_q, runs[0].actuator_q, atol=1e-6)
    five = ClosedChain.example("five-bar")
    assert five.with_idle_held() is five
