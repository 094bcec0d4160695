"""The friction's stiffness and the plant's refusal of a fixed step it makes unstable
(:mod:`itd_pin.simulation.stiffness`, :class:`~itd_pin.simulation.plant.Plant`'s guard):
the slope against the force's own derivative, the rate against a diagonal inertia, the
Gough–Stewart refused at the 1 ms default and accepted at its stable step, and the physics
the guard protects (the stable step's run converged, the 1 ms run's not)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.exceptions import InvalidInputError
from itd_pin.experiments import chain_fidelity
from itd_pin.model.chain import ClosedChain
from itd_pin.numerics.stability import real_stability_bound
from itd_pin.simulation import plant as plant_module
from itd_pin.simulation.friction import Friction
from itd_pin.simulation.plant import Plant, PlantConfig
from itd_pin.simulation.stiffness import (
    chain_friction_rate,
    friction_rate,
    friction_slope,
    sample_substep,
)


def test_the_slope_is_the_forces_derivative():
    """friction_slope = -dF/dv of Friction.force, Stribeck term included (central
    differences), and at rest viscous + (coulomb + stribeck) / smoothing_velocity."""
    fr = Friction([2.0, 0.5], [0.2, 0.1], 1e-3, [0.3, 0.0], 1e-2)
    for v in ([0.0, 0.0], [2e-4, -7e-4], [4e-3, 1.5e-2], [-0.02, 0.1]):
        v = np.array(v)
        d = 1e-8
        numeric = -(fr.force(v + d) - fr.force(v - d)) / (2 * d)
        assert np.allclose(friction_slope(fr, v), numeric, rtol=1e-6, atol=1e-6)
    assert friction_slope(fr, np.zeros(2)).tolist() == [2.0 + 0.5 / 1e-3, 0.5 + 0.1 / 1e-3]


def test_the_rate_on_a_diagonal_inertia_is_the_slope_over_the_mass():
    fr = Friction(viscous=2.0, coulomb=0.2, smoothing_velocity=1e-3)
    inverse_mass = np.diag([1 / 0.5, 1 / 0.25])
    assert friction_rate(fr, inverse_mass) == pytest.approx(202.0 / 0.25, rel=1e-14)
    assert friction_rate(None, inverse_mass) == 0.0


def _gough_stewart():
    chain = ClosedChain.example("gough-stewart")
    truth = chain.perturbed(**chain_fidelity.PERTURBATION)
    return truth, chain_fidelity.friction(chain)


def test_the_gough_stewart_with_friction_is_refused_at_1_ms_and_accepted_at_its_stable_step():
    """Its light legs: a rate of 17 400 1/s, 1 ms is h λ = 17 past RK4's 2.785; the message
    names the step, the rate, the largest stable step and the fix."""
    truth, fr = _gough_stewart()
    rate = chain_friction_rate(truth, fr)
    assert 1.7e4 < rate < 1.8e4
    with pytest.raises(InvalidInputError) as info:
        Plant(truth, PlantConfig(friction=fr, step=1e-3))
    text = str(info.value)
    assert info.value.argument == "step"
    for words in ("0.001 s", f"{rate:.4g} 1/s", f"{real_stability_bound('rk4') / rate:.4g} s",
                  "PlantConfig(step=...)", "--plant-step"):  # fmt: skip
        assert words in text
    step = sample_substep(1e-3, rate, "rk4")
    assert step == pytest.approx(1e-3 / 7, rel=1e-15)  # the sample over 7 sub-steps
    assert step * rate <= real_stability_bound("rk4") < (1e-3 / 6) * rate
    Plant(truth, PlantConfig(friction=fr, step=step))
    with pytest.raises(InvalidInputError, match="rk3's stability"):
        Plant(truth, PlantConfig(friction=fr, step=2.6 / rate, method="rk3"))
    Plant(truth, PlantConfig(friction=fr, step=2.6 / rate))  # RK4's bound is 2.785
    Plant(truth, PlantConfig(step=1e-3))  # no friction: no bound


def test_the_guard_costs_nothing_without_friction(monkeypatch):
    """No friction: the actuator inertia is never formed."""
    truth, fr = _gough_stewart()

    def refuse(*_):
        raise AssertionError("actuator_mass_matrix called")

    monkeypatch.setattr(type(truth), "actuator_mass_matrix", refuse)
    Plant(truth, PlantConfig(step=1e-3))
    with pytest.raises(AssertionError, match="actuator_mass_matrix"):
        Plant(truth, PlantConfig(friction=fr, step=1e-3))


def test_an_adaptive_method_is_exempt_and_controls_the_error():
    """dop853 (fixed root) controls its local error: the five-bar with friction at 1 ms
    (h λ = 3.3, past RK4's bound: refused for RK4) is accepted there, and its 20 ms from
    rest under a breakaway force follow RK4 at 1/40 ms to 1e-6 relative (measured 8e-8)."""
    chain = ClosedChain.example("five-bar")
    fr = chain_fidelity.friction(chain)
    with pytest.raises(InvalidInputError, match="step"):
        Plant(chain, PlantConfig(friction=fr, step=1e-3))
    force = np.array([0.05, -0.03])  # [N m]

    def run(config, n):
        plant = Plant(chain, config)
        q, v = chain.q_reference, np.zeros(chain.nv)
        for k in range(n):
            q, v, _ = plant.step(q, v, k * config.step, force)
        return v

    adaptive = run(PlantConfig(friction=fr, step=1e-3, method="dop853"), 20)
    fine = run(PlantConfig(friction=fr, step=1e-3 / 40), 20 * 40)
    assert np.abs(fine).max() > 0.1  # [rad/s] it moved
    assert np.abs(adaptive - fine).max() <= 1e-6 * np.abs(fine).max()


def _tool_error(monkeypatch, step) -> dict:
    """The Gough–Stewart's realistic shake_high cell (ideal sensing, 0.4 s) at ``step``,
    the guard bypassed so that a chattering step runs at all."""
    monkeypatch.setattr(plant_module, "check_step", lambda *_: 0.0)
    monkeypatch.setattr(chain_fidelity, "plant_step", step)
    cell = chain_fidelity.run_cell({"robot": "gough-stewart", "scenario": "shake_high",
                                    "model": "pinocchio", "plant": "realistic",
                                    "duration": 0.4, "sensors": "ideal"})  # fmt: skip
    assert cell["status"] == "ok"
    return cell


@pytest.mark.slow
def test_the_stable_steps_run_is_converged_and_the_1_ms_run_is_not(monkeypatch):
    """What the guard protects: at the stable step (1/7 ms) and at half of it the tool's
    transfer agrees to 1e-6 dB (measured 8e-8 dB: -5.378794 dB); the 1 ms run, past the
    bound, reads -5.64 dB (0.26 dB off), silently."""
    stable = chain_fidelity.plant_step
    runs = {
        name: _tool_error(monkeypatch, step)["transfer_db"]
        for name, step in (
            ("stable", stable),
            ("half", lambda truth, fr: stable(truth, fr) / 2),
            ("1 ms", lambda truth, fr: 1e-3),
        )
    }
    assert runs["stable"] == pytest.approx(-5.3788, abs=1e-4)
    assert abs(runs["stable"] - runs["half"]) <= 1e-6
    assert abs(runs["1 ms"] - runs["stable"]) >= 0.1


def test_a_plant_only_linearised_is_not_refused_and_refuses_at_its_first_step():
    """The frequency analysis builds its plant only to linearise it (its step is never
    taken): the Gough-Stewart with the slider friction at the 1 ms default is accepted
    there (it was refused at construction, a wrong refusal of a valid call), and the same
    plant, built with stepping=False, refuses its first step with the guard's error."""
    from itd_pin import motion
    from itd_pin.analysis.frequency import frequency_response

    truth, fr = _gough_stewart()
    config = PlantConfig(friction=fr, step=1e-3)
    home = truth.tool_pose(truth.q_reference)
    response = frequency_response(truth, home, frequencies_hz=[9.0], plant=config)
    assert np.isfinite(response.points["tool"]).all()  # linearised: not refused
    plant = Plant(truth, config, stepping=False)
    q, v = truth.q_reference, np.zeros(truth.nv)
    hand = motion.sine("x", 1e-4, 5.0)  # the hand-held root's motion
    with pytest.raises(InvalidInputError, match="stability with this friction"):
        plant.step(q, v, 0.0, np.zeros(plant.n_actuated), hand)
    with pytest.raises(InvalidInputError, match="step"):
        Plant(truth, config)  # stepping: refused before any work
