"""itd_pin/robots/itd2/inverse.py: the closed form's and Pinocchio's force functions, the
static balance of the moving parts, the components and the stroke check."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.exceptions import InvalidInputError
from itd_pin.robots.itd2.dynamics import VELOCITY_COMPONENTS
from itd_pin.robots.itd2.errors import SliderStrokeError
from itd_pin.robots.itd2.inverse import check_stroke, closed_form_forces, pinocchio_forces
from itd_pin.state import BodyState
from tests.conftest import random_motion_pair, random_workspace_pose


def test_at_rest_the_motors_carry_the_moving_weight(robot):
    """Upright base at rest, the tool anywhere in the workspace: the guides take the lateral
    loads, so the slider forces (along base +z) sum to the moving mass times g, for every
    model (at a pose off the home one); the hand carries everything."""
    p = robot.params
    weight = (p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()) * 9.81
    pose = random_workspace_pose(robot, np.random.default_rng(2))
    tool, base = BodyState.at_rest(pose), BodyState.at_rest(np.eye(4))
    for f in (
        closed_form_forces(robot, tool, base, "closed_form", True),
        closed_form_forces(robot, tool, base, "closed_form_no_velocity_terms", True),
        pinocchio_forces(robot, tool, base, "lumped", True),
        pinocchio_forces(robot, tool, base, "distributed", True),
    ):
        assert f.total.sum() == pytest.approx(weight, rel=1e-10), f.model
        assert np.all(f.total > 0), f.model  # each holds up its share
        np.testing.assert_array_equal(f.total, robot.actuator_forces(tool, base, f.model).total)
    hand = pinocchio_forces(robot, tool, base, "lumped", True).hand_wrench_base
    np.testing.assert_allclose(hand[:3], [0, 0, weight + p.base_mass * 9.81], atol=1e-10)


def test_components_and_the_variant_without_velocity_terms(robot):
    tool, base = random_motion_pair(robot, np.random.default_rng(5))
    full = closed_form_forces(robot, tool, base, "closed_form", True)
    lean = closed_form_forces(robot, tool, base, "closed_form_no_velocity_terms", True)
    np.testing.assert_allclose(full.components_sum(), full.total, rtol=0, atol=1e-12)
    assert set(full.components) - set(lean.components) == set(VELOCITY_COMPONENTS)
    velocity = sum(full.components[name] for name in VELOCITY_COMPONENTS)
    assert np.abs(velocity).max() > 1e-3  # the motion has velocity terms
    np.testing.assert_allclose(lean.total, full.total - velocity, rtol=0, atol=1e-12)
    python = closed_form_forces(robot, tool, base, "closed_form", True, backend="python")
    np.testing.assert_allclose(python.total, full.total, rtol=0, atol=1e-11)
    with pytest.raises(InvalidInputError, match="components"):
        pinocchio_forces(robot, tool, base, "lumped", True).components_sum()


def test_the_batch_equals_its_rows_on_both_backends(robot):
    rng = np.random.default_rng(8)
    pairs = [random_motion_pair(robot, rng) for _ in range(3)]
    tool = BodyState.stack([t for t, _ in pairs])
    base = BodyState.stack([b for _, b in pairs])
    batch = pinocchio_forces(robot, tool, base, "distributed", True)
    python = pinocchio_forces(robot, tool, base, "distributed", True, backend="python")
    assert batch.total.shape == (3, 6) and batch.closure_forces.shape == (3, 18)
    np.testing.assert_allclose(python.total, batch.total, rtol=1e-10, atol=1e-9)
    for k, (t, b) in enumerate(pairs):
        one = pinocchio_forces(robot, t, b, "distributed", True)
        np.testing.assert_allclose(one.total, batch.total[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(one.hand_wrench_base, batch.hand_wrench_base[k], atol=1e-10)


def test_check_stroke_names_the_slider_and_the_sample(robot):
    p = robot.params
    q = np.vstack([p.stroke_min, p.stroke_max, 0.5 * (p.stroke_min + p.stroke_max)])
    check_stroke(p, q, batched=True)  # the ends belong to the stroke
    q[2, 4] = p.stroke_max[4] + 1e-9
    with pytest.raises(SliderStrokeError) as err:
        check_stroke(p, q, batched=True, first=10)
    assert (err.value.slider, err.value.sample) == (4, 12)
    assert err.value.position == q[2, 4]
    assert err.value.stroke == (p.stroke_min[4], p.stroke_max[4])
    with pytest.raises(SliderStrokeError) as err:
        check_stroke(p, q[2:] - [0, 0, 1.0, 0, 0, 0], batched=False)
    assert (err.value.slider, err.value.sample) == (2, None)
