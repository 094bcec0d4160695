"""Cross-check of the Pinocchio plant against MuJoCo on the MJCF export of the same robot.

MuJoCo settings (stated, as its constraints are soft): RK4, timestep 1e-4 s,
loop closures as ``connect`` equalities with solref = (2e-4 s, 1) and
solimp = (0.9999, 0.9999, 0.001, 0.5, 2), Newton solver, tolerance 1e-14,
contacts disabled. Conventions handled explicitly in
``itd_pin.simulation.mujoco_plant``: quaternion (w, x, y, z) vs (x, y, z, w),
free-joint linear velocity in world axes vs body axes.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_rigid

mujoco = pytest.importorskip("mujoco")

from itd_pin import BodyState, Robot, motion  # noqa: E402
from itd_pin.simulation.mujoco_plant import MujocoPlant  # noqa: E402
from itd_pin.simulation.plant import Plant, PlantConfig  # noqa: E402


def test_mjcf_loads_with_the_same_masses():
    robot = Robot()
    m = mujoco.MjModel.from_xml_string(robot.mjcf_string())
    p = robot.params
    total = p.base_mass + p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()
    assert sum(m.body_mass) == pytest.approx(total, rel=1e-12)
    assert m.neq == 6 and m.nv == 6 + 6 + 12


@pytest.mark.parametrize("strut_model", ["distributed", "lumped"])
def test_pinocchio_plant_matches_mujoco_over_0_2_s(strut_model):
    robot = Robot()
    rng = np.random.default_rng(31)
    base_pose = random_rigid(rng, 0.1, 0.5)  # fixed, tilted base
    tool0 = BodyState(
        base_pose @ robot.params.tool_home_in_base,
        np.r_[0.005, -0.003, 0.004, 0.1, -0.05, 0.08],
        np.zeros(6),
    )
    static = robot.actuator_forces(
        BodyState.at_rest(tool0.pose), BodyState.at_rest(base_pose)
    ).total
    omega = 2 * np.pi * np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0])

    def forces(t):
        return static + 0.3 * np.sin(omega * t)

    plant = Plant(robot, PlantConfig(strut_model=strut_model, step=1e-4))
    base = motion.StaticPose(base_pose)
    q0, v0 = plant.initial_state(tool0, base.state(0.0))
    ours = plant.simulate(base, lambda t, q, v: forces(t), 0.2, q0, v0, record_every=50)
    mj = MujocoPlant(robot, strut_model=strut_model, base_pose=base_pose, timestep=1e-4)
    mj.set_state(q0, v0)
    theirs = mj.simulate(forces, 0.2, record_every=50)
    np.testing.assert_allclose(theirs["time"], ours.time, atol=1e-12)
    tool_err = np.abs(theirs["tool_in_world"][:, :3, 3] - ours.tool_in_world[:, :3, 3]).max()
    slider_err = np.abs(theirs["slider_q"] - ours.slider_q).max()
    assert tool_err <= 1e-5, tool_err
    assert slider_err <= 1e-5, slider_err
    assert np.ptp(ours.slider_q, axis=0).max() > 5e-3  # a real motion, not a standstill
