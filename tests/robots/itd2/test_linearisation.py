"""itd_pin/robots/itd2/linearisation.py: the ITD II's hooks into the linearisation. The
assembly puts the tool and the base where asked with the loops closed; the holding force
holds the plant still (its own forward dynamics, not the inverse dynamics that made it)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import Plant
from itd_pin.analysis.hooks import linearisation_hooks
from itd_pin.robots.itd2 import linearisation


@pytest.fixture(scope="module")
def plant(robot) -> Plant:
    return Plant(robot)


@pytest.fixture(scope="module")
def posed(robot):
    base = np.eye(4)
    base[:3, :3] = pin.rpy.rpyToMatrix(0.2, -0.1, 0.3)  # a tilted, turned hand
    base[:3, 3] = [0.1, 0.2, 0.3]
    tool_in_base = robot.params.tool_home_in_base.copy()
    tool_in_base[:3, 3] += [0.005, -0.01, 0.008]
    return base @ tool_in_base, base


def test_the_assembly_puts_tool_and_base_there_with_the_loops_closed(plant, posed):
    q = linearisation.configuration(plant, *posed)
    tool, base = plant.poses(q)
    np.testing.assert_allclose(tool, posed[0], atol=1e-12)
    np.testing.assert_allclose(base, posed[1], atol=1e-12)
    assert np.abs(plant.chain.closure_residual(q)).max() <= 1e-12


def test_the_holding_force_holds_the_plant_at_rest(plant, posed):
    q = linearisation.configuration(plant, *posed)
    force = linearisation.holding_force(plant, q)
    chain = plant.chain
    a = chain.forward_dynamics(q, np.zeros(chain.nv), force, root_acceleration=np.zeros(6))
    assert np.abs(a).max() <= 1e-10
    a_off = chain.forward_dynamics(
        q, np.zeros(chain.nv), force * 1.01, root_acceleration=np.zeros(6)
    )
    assert np.abs(a_off).max() > 1e-3  # a force 1 % off does not hold it
    assert np.all(force > 0)  # the sliders carry the weight up a tilted base


def test_the_output_points_are_the_tool_origin_and_the_drill_tip(robot, plant):
    points = linearisation.points(plant)
    model = plant.chain.model
    assert {name: model.frames[f].name for name, f in points.items()} == {
        "tool": "tool",
        "drill_tip": "drill_tip",
    }
    data = model.createData()
    pin.framesForwardKinematics(model, data, plant.chain.q_reference)
    tip_in_tool = data.oMf[points["tool"]].actInv(data.oMf[points["drill_tip"]])
    assert np.linalg.norm(tip_in_tool.translation) == pytest.approx(robot.params.drill_length)
    np.testing.assert_allclose(tip_in_tool.rotation, np.eye(3), atol=1e-15)
    assert linearisation_hooks(robot) is linearisation.HOOKS
