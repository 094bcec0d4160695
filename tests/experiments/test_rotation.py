"""Fig. 6: the first-order (Coriolis + centripetal) / inertial ratio against the simulation,
over the rotation amplitude θ₀ and the pivot height; the pivoted base motion's kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import InvalidInputError, motion
from itd_pin.experiments import paper, rotation


def _simulated(h, theta0_deg, key="velocity_rms"):
    case = {
        "experiment": "fig6",
        "ff": "closed_form",
        "duration": 1.2,
        "pivot_height": h,
        "amplitude": float(np.deg2rad(theta0_deg)),
    }
    out = paper.run_case(case)
    return out[key] / out["inertial_rms"]


@pytest.mark.parametrize(("h", "theta0"), [(-0.044, 2.0), (-0.1, 1.0), (0.03, 2.0)])
@pytest.mark.slow
def test_first_order_ratio_matches_the_simulation(robot, h, theta0):
    """Within 15 % at the base origin (−44 mm), lower and above the pole, 1° and 2°."""
    est = rotation.velocity_to_inertial_ratio(robot, float(np.deg2rad(theta0)), h)
    got = _simulated(h, theta0)
    assert abs(est / got - 1) <= 0.15, (h, theta0, est, got)


@pytest.mark.parametrize("h", [-0.044, 0.15])
@pytest.mark.slow
def test_first_order_ratio_with_the_normal_term_matches_the_simulation(robot, h):
    """The same with the struts' normal acceleration counted (the simulation's
    ``velocity_normal_rms``): within 15 % at the base origin and 150 mm above (at 0.5 m the
    base moves 17 mm at the sliders and the first-order model overestimates by a third)."""
    normal = rotation.VELOCITY_WITH_NORMAL
    est = rotation.velocity_to_inertial_ratio(robot, float(np.deg2rad(2.0)), h, velocity=normal)
    got = _simulated(h, 2.0, "velocity_normal_rms")
    assert abs(est / got - 1) <= 0.15, (h, est, got)


def test_the_normal_term_is_quadratic_in_the_pivot_height(robot):
    """Without the normal term c_V is linear in h; with it quadratic (the strut's relative
    velocity is linear in h, its normal acceleration goes with its square): a parabola
    through three heights gives a fourth, a line does not; the curve is that parabola."""
    normal = rotation.VELOCITY_WITH_NORMAL
    hs = np.array([-0.4, -0.1, 0.2, 0.5])
    cv = np.array([rotation.force_coefficients(robot, h, velocity=normal)[1] for h in hs])
    parabola = np.polyval(np.polyfit(hs[:3], cv[:3], 2), hs[3])
    line = np.polyval(np.polyfit(hs[:2], cv[:2], 1), hs[3])
    assert cv[3] == pytest.approx(parabola, rel=1e-9)
    assert abs(cv[3] / line - 1) > 0.1  # the curvature is not a rounding effect
    theta0 = float(np.deg2rad(2.0))
    curve = rotation.ratio_curve(robot, theta0, hs, velocity=normal)
    direct = [rotation.velocity_to_inertial_ratio(robot, theta0, h, velocity=normal) for h in hs]
    np.testing.assert_allclose(curve, direct, rtol=1e-9)
    # the inertial coefficient is the same whichever velocity forces are counted
    assert (
        rotation.force_coefficients(robot, 0.3, velocity=normal)[0]
        == (rotation.force_coefficients(robot, 0.3)[0])
    )


def test_crossings_bracket_the_level(robot):
    theta0 = float(np.deg2rad(2.0))
    normal = rotation.VELOCITY_WITH_NORMAL
    for h in rotation.crossings(robot, theta0, 1.0, (-1.0, 1.0), velocity=normal):
        below, above = rotation.ratio_curve(
            robot, theta0, np.array([h - 1e-5, h + 1e-5]), velocity=normal
        )
        assert (below - 1.0) * (above - 1.0) < 0, h


def test_coefficients_are_linear_in_the_pivot_height(robot):
    hs = (-0.1, 0.02, 0.13)
    ci, cv = np.array([rotation.force_coefficients(robot, h) for h in hs]).T
    for c in (ci, cv):
        slope = (c[2] - c[0]) / (hs[2] - hs[0])
        assert c[1] == pytest.approx(c[0] + slope * (hs[1] - hs[0]), rel=1e-9, abs=1e-12)
    curve = rotation.ratio_curve(robot, 0.03, np.array(hs))
    direct = [rotation.velocity_to_inertial_ratio(robot, 0.03, h) for h in hs]
    np.testing.assert_allclose(curve, direct, rtol=1e-9)


def test_same_order_only_near_the_pole(robot):
    band = rotation.same_order_band(robot, float(np.deg2rad(2.0)))
    assert band is not None and band[1] - band[0] < 0.05  # a narrow band of pivot heights
    mid = 0.5 * (band[0] + band[1])
    assert rotation.velocity_to_inertial_ratio(robot, float(np.deg2rad(2.0)), mid) > 1.0


def test_pivoted_motion_is_a_rigid_rotation_about_the_pivot():
    pivot = np.array([0.01, -0.02, 0.05])
    m = motion.Pivoted(motion.sine("rx", 0.05, 2.0) + motion.sine("ry", 0.03, 1.0), pivot)
    for t in (0.0, 0.13, 0.4):
        s = m.state(t)
        # the pivot stays put: its velocity and acceleration vanish
        r = pivot - s.pose[:3, 3]  # base origin -> pivot (world)
        v = s.twist[:3] + np.cross(s.twist[3:], r)
        a = s.acceleration[:3] + np.cross(s.acceleration[3:], r)
        a += np.cross(s.twist[3:], np.cross(s.twist[3:], r))
        assert np.linalg.norm(s.pose[:3, :3] @ pivot + s.pose[:3, 3] - pivot) < 1e-15
        assert np.linalg.norm(v) < 1e-15 and np.linalg.norm(a) < 1e-13
        # finite differences of the pose give the twist
        h = 1e-6
        dp = (m.state(t + h).pose[:3, 3] - m.state(t - h).pose[:3, 3]) / (2 * h)
        np.testing.assert_allclose(dp, s.twist[:3], atol=1e-8)
    with pytest.raises(InvalidInputError):
        rotation.pivot_point(None, float("nan"))
