"""The ITD II's own errors: its struts and sliders, caught as the core's errors, and
reported by the loop in the ITD II's words."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from itd_pin import SingularityError, StrokeLimitError, UnreachablePoseError
from itd_pin.robots.itd2 import kinematics as closed_form
from itd_pin.robots.itd2.errors import (
    STRUT_SINGULARITY,
    SliderStrokeError,
    StrutSingularityError,
    StrutUnreachableError,
)
from itd_pin.simulation._checks import outside_workspace

TIMES = np.array([0.0, 0.25, 0.5])


def test_a_strut_across_its_guide_is_reported_in_the_itds_words(robot):
    p = robot.params
    pose = p.tool_home_in_base.copy()
    d = p.slider_guides_xy[0] - (pose[:2, 3] + p.tool_joints[0, :2])
    pose[:2, 3] -= d / np.linalg.norm(d) * (p.strut_lengths[0] * (1 - 1e-14) - np.linalg.norm(d))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the ITD's own field: no deprecation
        with pytest.raises(SingularityError) as err:
            closed_form.slider_poses(p, pose)
        assert isinstance(err.value, StrutSingularityError) and err.value.strut == 0
    assert err.value.reason == STRUT_SINGULARITY
    out = outside_workspace(err.value, TIMES, True)
    assert f"workspace ({STRUT_SINGULARITY}); reduce" in str(out)


def test_a_strut_too_short_is_reported_in_the_itds_words(robot):
    pose = np.stack([robot.params.tool_home_in_base] * 2)
    pose[1, 0, 3] += 0.2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UnreachablePoseError) as err:
            robot.slider_positions(pose)
        e = err.value
        assert isinstance(e, StrutUnreachableError) and (e.sample, e.excess > 0) == (1, True)
        strut = e.strut
    assert "from its slider guide" in str(e)
    out = outside_workspace(e, TIMES, False)
    assert f"at t = 0.25 s (strut {strut} would be {e.excess * 1e3:.3g} mm too short)" in str(out)


def test_a_slider_past_its_stroke_says_slider(robot):
    err = SliderStrokeError(3, 0.07, (-0.04, 0.06), 2)
    assert isinstance(err, StrokeLimitError)
    assert (err.slider, err.actuator_index, err.part) == (3, 3, "slider 3")
    assert "slider 3 at q = 0.07 m" in str(err)
    out = outside_workspace(err, TIMES, True)
    assert "at t = 0.5 s (slider 3 would need q = 70 mm, its stroke is [-40, 60] mm)" in str(out)


def test_a_singular_actuator_jacobian_names_no_strut():
    """The Jacobian's singularity (no strut named) is the chain's singular configuration."""
    from itd_pin.robots.itd2.dynamics import _check_conditioning
    from itd_pin.robots.itd2.errors import JACOBIAN_SINGULARITY

    with pytest.raises(StrutSingularityError) as err:
        _check_conditioning(np.zeros((2, 6, 6)))
    assert err.value.strut is None and err.value.reason == JACOBIAN_SINGULARITY
    out = outside_workspace(err.value, TIMES, False)
    assert f"({JACOBIAN_SINGULARITY})" in str(out) and "strut" not in str(out)


def test_every_force_path_refuses_the_same_slider_at_the_same_sample(robot):
    """The stroke check, one function in Python (inverse.check_stroke) and the kernels':
    each model and backend names the same slider, position and batch sample."""
    import dataclasses

    from itd_pin import BodyState, Robot

    params = dataclasses.replace(robot.params, stroke_max=np.full(6, 0.005))
    r = Robot(params)
    poses = np.stack([params.tool_home_in_base] * 3)
    poses[2, 2, 3] += 0.01  # the last sample 10 mm forward: past the 5 mm stroke
    tool, base = BodyState.at_rest(poses), BodyState.at_rest(np.stack([np.eye(4)] * 3))
    seen = set()
    for model in ("closed_form", "pinocchio_lumped"):
        for backend in ("compiled", "python"):
            with pytest.raises(SliderStrokeError) as err:
                r.actuator_forces(tool, base, model, backend=backend)
            e = err.value
            seen.add((e.slider, e.sample, e.stroke, round(e.position, 12)))
    assert len(seen) == 1 and next(iter(seen))[1] == 2
