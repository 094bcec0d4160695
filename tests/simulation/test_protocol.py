"""What a plant must offer to be run, :mod:`itd_pin.simulation.protocol`: the Pinocchio
plant is a :class:`RunnablePlant` on either backend and its record a :class:`PlantRecord`;
an open-loop ``run`` is :meth:`Plant.simulate <itd_pin.simulation.plant.Plant.simulate>`
with the forces a function of time. MuJoCo's plant against it: ``test_mujoco.py``."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import BodyState, ClosedChain, motion
from itd_pin.simulation.plant import Plant, PlantConfig
from itd_pin.simulation.protocol import PlantRecord, RunnablePlant


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_the_plant_runs_open_loop_as_its_own_simulate(robot, backend):
    """run(base, f(t), ...) is simulate(base, f(t, q, v) = f(t), ...) bit for bit; a
    constant is the same run as the function returning it; the record is a PlantRecord."""
    plant = Plant(robot, PlantConfig(step=1e-3, backend=backend))
    assert isinstance(plant, RunnablePlant)
    base = motion.sine("y", 1e-3, 6.0)
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), base.state(0))
    hold = robot.actuator_forces(
        BodyState.at_rest(robot.params.tool_home_in_base), BodyState.at_rest(np.eye(4))
    ).total

    def forces(t):
        return hold + 0.3 * np.sin(40.0 * t + np.arange(6))

    rec = plant.run(base, forces, 0.02, q0, v0, record_every=2)
    ref = plant.simulate(base, lambda t, q, v: forces(t), 0.02, q0, v0, record_every=2)
    assert isinstance(rec, PlantRecord) and rec.time.tolist() == ref.time.tolist()
    for name in ("q", "v", "actuator_q", "tool_in_world", "closure_residual"):
        assert np.array_equal(getattr(rec, name), getattr(ref, name)), name
    held = plant.run(base, hold, 0.01, q0, v0)
    assert np.array_equal(held.q, plant.run(base, lambda t: hold, 0.01, q0, v0).q)


def test_a_fixed_root_plant_runs_without_a_base_and_other_objects_are_not_plants():
    """The five-bar (fixed root) runs with no base motion; an object without run() is not
    a RunnablePlant, nor a record without its series a PlantRecord."""
    chain = ClosedChain.example("five-bar")
    plant = Plant(chain, PlantConfig(step=1e-3))
    tool = BodyState.at_rest(chain.workspace.home)
    q0, v0 = plant.initial_state(tool)
    rec = plant.run(None, np.zeros(chain.n_actuated), 0.005, q0, v0)
    assert isinstance(rec, PlantRecord) and rec.q.shape == (6, chain.model.nq)
    assert rec.closure_residual.max() <= 1e-10
    assert not isinstance(chain, RunnablePlant) and not isinstance(object(), PlantRecord)
