"""The Python plant's own steps, :mod:`itd_pin.simulation.python_steps`: the constrained
acceleration (the closed-loop inverse dynamics' forces give their accelerations back) and
the Munthe-Kaas increment rate J(theta)^-1 v (finite differences stepped with
``pin.integrate``). The steps' orders: ``test_plant_method.py``; the compiled core
against them: ``tests/test_compiled.py``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState
from itd_pin.robots.itd2.robot import _body_motion
from itd_pin.simulation.plant import Plant, PlantConfig
from tests.conftest import random_motion_pair


@pytest.mark.parametrize("strut_model", ["lumped", "distributed"])
def test_round_trip_inverse_then_forward_dynamics(robot, strut_model):
    """Pinocchio's closed-loop ID forces, fed to the plant, give back the accelerations."""
    rng = np.random.default_rng(21)
    plant = Plant(robot, PlantConfig(chain_options={"strut_model": strut_model}))
    idx = robot.indices
    worst = 0.0
    for _ in range(30):
        tool, base = random_motion_pair(robot, rng)
        q, v, a = robot.state(tool, base, strut_model)
        forces = robot.actuator_forces(tool, base, f"pinocchio_{strut_model}").total
        a_fd = plant.acceleration(q, v, forces, _body_motion(base)[1])
        scale = np.abs(a).max()
        for block in (idx.tool_v, idx.slider_v, idx.base_v):
            worst = max(worst, np.abs(a_fd[block] - a[block]).max() / scale)
    assert worst <= 1e-8, worst


def test_closed_form_forces_round_trip_on_the_lumped_plant(robot):
    """The paper's closed-form forces drive the lumped plant along the desired motion."""
    rng = np.random.default_rng(22)
    plant = Plant(robot, PlantConfig(chain_options={"strut_model": "lumped"}))
    tool, base = random_motion_pair(robot, rng)
    q, v, a = robot.state(tool, base, "lumped")
    forces = robot.actuator_forces(tool, base, "closed_form").total
    a_fd = plant.acceleration(q, v, forces, _body_motion(base)[1])
    np.testing.assert_allclose(a_fd, a, rtol=0, atol=1e-8 * np.abs(a).max())


@pytest.mark.parametrize("scale", [1e-3, 0.3, 1.0])
def test_the_increment_rate_moves_the_configuration_at_the_velocity(robot, scale):
    """d/de difference(q0 (+) theta, q0 (+) (theta + e r)) at e = 0 is v, with r the
    plant's J(theta)^-1 v, for increments theta from small to 1 rad on every joint whose
    configuration is not Euclidean (the tool's free-flyer, the struts' joints); central
    differences, step 1e-6."""
    plant = Plant(robot, PlantConfig(backend="python"))
    model = plant.model
    assert plant._theta_blocks  # there is something to test
    home = BodyState.at_rest(robot.params.tool_home_in_base)
    q0, _ = plant.initial_state(home, BodyState.at_rest(np.eye(4)))
    rng = np.random.default_rng(7)
    theta = scale * rng.normal(size=model.nv)
    v = rng.normal(size=model.nv)
    rate = plant._theta_rate(q0, theta, v)
    here, eps = pin.integrate(model, q0, theta), 1e-6
    ahead = pin.integrate(model, q0, theta + eps * rate)
    behind = pin.integrate(model, q0, theta - eps * rate)
    velocity = (pin.difference(model, here, ahead) - pin.difference(model, here, behind)) / (
        2 * eps
    )
    blocks = np.concatenate([np.arange(model.nv)[b] for b in plant._theta_blocks])
    assert np.abs(velocity[blocks] - v[blocks]).max() <= 1e-7 * np.abs(v).max()
