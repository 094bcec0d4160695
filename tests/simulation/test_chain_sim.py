"""The generic plant and loop on every shipped example robot: energy, closures, and the
disturbance feed-forward beating PD alone (the MuJoCo cross-check of every example:
tests/simulation/test_mujoco.py)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import ClosedChain, motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import Plant, PlantConfig


def test_plant_conserves_energy_to_fourth_order_and_keeps_the_closures():
    """A Delta swinging under gravity, no actuator force, 0.1 s: the energy error is tiny
    and falls ~16x when the step halves (RKMK-4); closures hold to 1e-10 every step."""
    chain = ClosedChain.example("delta")
    drift = {}
    for h in (1e-3, 5e-4):
        plant = Plant(chain, PlantConfig(step=h))
        q, v = chain.state([0.1, -0.1, 0.05], [1.0, 0.0, -1.0], [0.0, 0.0, 0.0])[:2]
        e0 = plant.energy(q, v)
        for k in range(round(0.1 / h)):
            q, v, _ = plant.step(q, v, k * h, np.zeros(3))
            assert np.abs(chain.closure_residual(q)).max() <= 1e-10
            assert np.abs(chain.closure_jacobian(q) @ v).max() <= 1e-10
        drift[h] = abs(plant.energy(q, v) - e0)
    assert drift[1e-3] <= 1e-9 * abs(e0)
    assert drift[1e-3] / drift[5e-4] > 10.0


@pytest.mark.parametrize(
    "name, tool_motion, factor",
    [("gough-stewart", "still", 100), ("delta", "circle", 50)],
)
def test_feedforward_beats_pd(name, tool_motion, factor):
    """The paper's result for any robot: the Pinocchio feed-forward of the base motion and
    the tool path removes most of what PD (with gravity compensation) leaves (base measured
    without delay; measured: 620x on the Gough-Stewart, 77x on the Delta's circle)."""
    chain = ClosedChain.example(name)
    home = chain.workspace.home
    base = motion.sine("x", 1e-3, 5.0) if chain.root == "free" else None
    tool = (
        motion.StaticPose(home)
        if tool_motion == "still"
        else motion.CirclePath(home, radius=0.01, speed=0.1)
    )
    plant = PlantConfig(step=5e-4)
    ideal = Sensors(BaseSensor(delay=0.0))
    runs = {
        ff: simulate(chain, base, tool, ControllerConfig(feedforward=ff), ideal, plant, 0.1)
        for ff in ("none", "pinocchio")
    }
    pd, pdff = runs["none"].rms_m(0.02), runs["pinocchio"].rms_m(0.02)
    assert pdff < pd / factor, (pd, pdff)
    assert runs["pinocchio"].closure_residual.max() <= 1e-10


def test_loop_arguments():
    chain = ClosedChain.example("five-bar")
    tool = motion.StaticPose(chain.workspace.home)
    with pytest.raises(InvalidInputError, match="base"):
        simulate(chain, motion.sine("x", 1e-3, 5.0), tool, duration=0.01)
    with pytest.raises(InvalidInputError, match="omega"):
        ControllerConfig(omega=-1.0)
    with pytest.raises(InvalidInputError, match="sample_time"):
        simulate(
            chain,
            None,
            tool,
            ControllerConfig(feedforward=None, sample_time=3e-4),
            None,
            PlantConfig(step=2e-4),
        )
    with pytest.raises(InvalidInputError, match="feedforward"):
        simulate(chain, None, tool, ControllerConfig(feedforward="closed_form"), duration=0.01)
