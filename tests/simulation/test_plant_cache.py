"""The compiled reduced step's kept part at q (the velocity completion's crba, Jacobian and
factorisations, which serve the next step's first stage) after a failed step.

A one-stage tableau (explicit Euler, registered as a user would) runs no stage after its
first: a step whose first stage came from the kept part and which then fails (its closure
gap above ``max_drift``) has moved the core's kinematics (the end state's
``forwardKinematics``), so the kept part must not serve a retry from the same state in the
next call. Asserted: the retry equals the same step on a fresh plant to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import BodyState
from itd_pin.motion import StaticPose
from itd_pin.simulation.integrators import INTEGRATORS, Tableau, register_integrator
from itd_pin.simulation.plant import Plant, PlantConfig

EULER = Tableau(
    "euler_cache_test",
    c=(0.0,),
    a=(),
    b=(1.0,),
    b_denominator=1.0,
    order=1,
    summary="explicit Euler (a one-stage tableau: the first stage is the only one)",
)


@pytest.fixture
def euler():
    tableau = register_integrator(EULER)
    yield tableau
    del INTEGRATORS[tableau.name]


def test_a_failed_step_drops_the_kept_part_at_q(robot, euler):
    config = PlantConfig(step=1e-4, method=euler.name, formulation="reduced")
    plant = Plant(robot, config)
    core = plant.compiled.chain._core
    base = StaticPose(np.eye(4))
    twist = np.array([0.02, -0.01, 0.03, 0.4, -0.3, 0.2])
    tool = BodyState(robot.params.tool_home_in_base, twist, np.zeros(6))
    q0, v0 = plant.initial_state(tool, base.state(0.0))
    forces = np.array([3.0, -2.0, 1.0, 4.0, -1.0, 2.0])
    grid = [np.array(g) for g in plant.base_grid(base, 0.5e-4 * np.arange(7))]
    # step 1's (only) stage sees a root acceleration of 1e5 m/s^2: step 2 starts so fast that
    # its closure gap is far above max_drift
    bad = [g.copy() for g in grid]
    bad[2][2, 0] = 1e5
    out = np.empty((3, plant.model.nq)), np.empty((3, plant.model.nv)), np.empty(3)
    status, done, drift = core.steps_into(q0, v0, forces, *bad, 3, *out)
    # steps 0 and 1 done; step 2 took the part step 1's completion kept at q2, then failed
    assert (status, done) == (2, 2) and drift > config.max_drift
    # a retry from q2 (slower: still on the closures) in the next call
    q2, v2 = out[0][1].copy(), 1e-3 * out[1][1]
    rows = [g[4:] for g in grid]
    retry = np.empty((1, plant.model.nq)), np.empty((1, plant.model.nv)), np.empty(1)
    assert core.steps_into(q2, v2, forces, *rows, 1, *retry)[0] == 0
    fresh = Plant(robot, config).compiled.chain._core
    ref = np.empty((1, plant.model.nq)), np.empty((1, plant.model.nv)), np.empty(1)
    assert fresh.steps_into(q2, v2, forces, *rows, 1, *ref)[0] == 0
    assert np.abs(retry[0] - ref[0]).max() <= 1e-12
    assert np.abs(retry[1] - ref[1]).max() <= 1e-12 * max(1.0, np.abs(ref[1]).max())
