"""Base parameters (itd_pin.identification.base): the reduced regressor reproduces the
forces, and the unidentifiable and gathered parameters are the physical ones."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.identification.base import default_priority, find_base_parameters
from itd_pin.identification.friction import FrictionModel
from itd_pin.identification.regressor import ClosedChainRegressor, robot_states
from itd_pin.state import BodyState
from tests.conftest import random_motion_pair


@pytest.mark.slow
def test_base_parameters_reproduce_the_forces_and_gather_the_masses(robot):
    reg = ClosedChainRegressor.for_robot(robot, friction=FrictionModel())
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
