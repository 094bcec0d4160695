"""What a plant's states read as, :mod:`itd_pin.simulation.readout`: poses (the compiled
plant's one call against Pinocchio state by state), each actuator's stroke against its
own limits, the energy against the mass matrix's kinetic energy."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, ClosedChain, InvalidInputError, motion
from itd_pin.exceptions import StrokeLimitError
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import Plant, PlantConfig


@pytest.mark.filterwarnings("ignore::itd_pin.exceptions.ActuatorLimitWarning")
def test_recorded_poses_in_one_compiled_call_are_pinocchios_bit_for_bit(robot):
    """``Plant.pose_series`` on the compiled plant (one call for the run) against
    ``Plant.poses`` (Python's ``pin.forwardKinematics`` + ``updateFramePlacement``) state
    by state, on the ITD II and on a generic chain, over states of real runs."""
    chain = ClosedChain.example("gough-stewart")
    for owner, tool in (
        (robot, motion.StaticPose(robot.params.tool_home_in_base)),
        (chain, motion.StaticPose(chain.workspace.home)),
    ):
        pl = Plant(owner, PlantConfig(step=1e-3))
        assert pl.backend == "compiled"
        res = simulate(owner, motion.sine("ry", 2e-3, 7.0), tool, plant=pl, duration=0.05)
        tool_w, base_w = pl.pose_series(res.q)
        for k, q in enumerate(res.q):
            t, b = pl.poses(q)
            assert np.array_equal(tool_w[k], t) and np.array_equal(base_w[k], b), k
        assert np.abs(base_w[-1, :3, :3] - np.eye(3)).max() > 1e-6  # the base rotated
    with pytest.raises(InvalidInputError, match="frames"):
        pl.compiled.chain.frame_poses(res.q, [pl.model.nframes])


def test_each_actuator_is_held_to_its_own_stroke(robot):
    """Actuator 3's stroke starts at -10 mm, the others' at -40 mm: -20 mm on actuator 0 is
    inside (past the tightest range, not its own), on actuator 3 outside; the vectorised
    scan and the raising check agree on the first such row and name the joint."""
    p = robot.params
    lo = np.full(6, -0.04)
    lo[3] = -0.01
    params = dataclasses.replace(p, stroke_min=lo)
    plant = Plant(robot, PlantConfig(chain_options={"params": params}))
    home = BodyState.at_rest(p.tool_home_in_base)
    q0, _ = plant.initial_state(home, BodyState.at_rest(np.eye(4)))
    act = plant.chain.actuated_q
    qs = np.tile(q0, (4, 1))
    qs[1, act[0]] = -0.02  # inside actuator 0's own stroke
    qs[2, act[3]] = -0.02  # outside actuator 3's
    qs[3, act[3]] = -0.03
    assert plant.stroke_violation(qs[:2]) == -1 and plant.stroke_violation(qs) == 2
    plant.check_stroke(qs[1], 0.0, "")
    with pytest.raises(StrokeLimitError, match=plant.chain.actuated[3]) as caught:
        plant.check_stroke(qs[2], 0.5, "a hint")
    err = caught.value
    assert err.actuator_index == 3 and err.position == -0.02 and err.stroke == (-0.01, 0.06)
    assert "m" in str(err) and "a hint" in str(err)


def test_the_energy_is_the_mass_matrix_kinetic_energy_plus_the_potential(robot):
    """On a moving state (the sliders falling from home while the base shakes, 10 ms):
    energy(q, v) - energy(q, 0) is 1/2 v^T M(q) v with Pinocchio's CRBA mass matrix, and
    energy(q, 0) the potential -m g . c of the whole mass at its centre (centerOfMass)."""
    plant = Plant(robot, PlantConfig(step=1e-3))
    base = motion.sine("x", 2e-3, 7.0)
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), base.state(0))
    rec = plant.simulate(base, np.zeros(6), 0.01, q0, v0)
    q, v = rec.q[-1], rec.v[-1]
    model, data = plant.model, plant.model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    kinetic = 0.5 * v @ mass @ v
    assert kinetic > 1e-6  # it moves
    com = pin.centerOfMass(model, data, q)
    total = sum(inertia.mass for inertia in model.inertias)
    potential = plant.energy(q, np.zeros_like(v))
    assert potential == pytest.approx(-total * model.gravity.linear @ com, rel=1e-12)
    assert plant.energy(q, v) - potential == pytest.approx(kinetic, rel=1e-10)
