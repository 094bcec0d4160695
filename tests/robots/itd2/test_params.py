"""RobotParams: the default set is valid; invalid parameters are refused with the reason."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from itd_pin import InvalidParameterError
from itd_pin.robots.itd2 import RobotParams


def test_default_is_valid_and_frozen():
    p = RobotParams.itd2()
    assert p.slider_guides_xy.shape == (6, 2)
    assert not p.tool_joints.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.tool_mass = 1.0  # type: ignore[misc]
    assert p == RobotParams.itd2()
    assert p != dataclasses.replace(p, tool_mass=0.3)


def test_home_closes_every_strut():
    """Eq. (1)-(4) at home: every strut has its length."""
    p = RobotParams.itd2()
    home = p.tool_home_in_base
    tool_joints = home[:3, 3] + p.tool_joints @ home[:3, :3].T
    lengths = np.linalg.norm(p.slider_home_in_base - tool_joints, axis=1)
    np.testing.assert_allclose(lengths, p.strut_lengths, rtol=0, atol=1e-15)
    assert np.all(np.sign(p.slider_home_in_base[:, 2] - tool_joints[:, 2]) == p.assembly_mode)


@pytest.mark.parametrize(
    "field, value, fragment",
    [
        ("tool_mass", -0.1, "must be > 0 kg"),
        ("base_mass", 0.0, "must be > 0 kg"),
        ("slider_masses", np.r_[0.06, 0.06, -0.01, 0.06, 0.06, 0.06], "entry 2 must be > 0 kg"),
        ("strut_masses", np.r_[0.0, 0.0, 0.0, 0.0, 0.0, -1e-3], "entry 5 must be >= 0 kg"),
        ("strut_lengths", np.r_[0.06, 0.0, 0.06, 0.06, 0.06, 0.06], "entry 1 must be > 0 m"),
        ("strut_lengths", np.full(6, 0.02), "cannot assemble at home"),
        ("slider_home_z", np.zeros(6), "does not close strut 0"),
        ("assembly_mode", np.r_[1, -1, -1, -1, -1, 0.5], "+1 or -1"),
        ("tool_inertia", np.diag([1e-4, 1e-4, 1e-3]), "triangle inequality"),
        ("tool_inertia", np.diag([1e-4, 1e-4, -1e-5]), "positive semi-definite"),
        ("tool_inertia", np.array([[1e-4, 1e-5, 0], [0, 1e-4, 0], [0, 0, 1e-4]]), "symmetric"),
        ("stroke_min", np.full(6, 0.01), "home position q = 0"),
        ("tool_joints", np.zeros((5, 3)), "expected shape (6, 3)"),
        ("tool_com", [0.0, np.nan, 0.0], "NaN or inf"),
        ("tool_mass", "heavy", "expected a number"),
        ("tool_home_in_base", np.diag([1.0, 1.0, -1.0, 1.0]), "proper rotation"),
    ],
)
def test_invalid_parameters_are_refused(field, value, fragment):
    p = RobotParams.itd2()
    with pytest.raises(InvalidParameterError) as err:
        dataclasses.replace(p, **{field: value})
    assert fragment in str(err.value)
    assert isinstance(err.value, ValueError)


def test_from_layout_refuses_a_strut_too_short():
    with pytest.raises(InvalidParameterError, match="cannot reach"):
        RobotParams.from_layout(
            slider_radius=0.1,
            slider_angles=np.zeros(6),
            tool_joint_radius=0.01,
            tool_joint_angles=np.zeros(6),
            strut_length=0.05,
            tool_home_z=0.1,
        )


def test_perturbed_copy_is_seeded_bounded_and_valid():
    p = RobotParams.itd2()
    a = p.perturbed(mass_rel=0.1, inertia_rel=0.2, com_abs=0.001, geometry_abs=0.0005, seed=4)
    b = p.perturbed(mass_rel=0.1, inertia_rel=0.2, com_abs=0.001, geometry_abs=0.0005, seed=4)
    c = p.perturbed(mass_rel=0.1, inertia_rel=0.2, com_abs=0.001, geometry_abs=0.0005, seed=5)
    assert a == b and a != c
    ratio = a.slider_masses / p.slider_masses
    assert np.all((ratio >= 0.9) & (ratio <= 1.1)) and np.ptp(ratio) > 0
    assert np.abs(a.tool_joints - p.tool_joints).max() <= 0.0005
    assert np.abs(a.tool_com - p.tool_com).max() <= 0.001
    # the struts still close at home with q = 0 (the actuators' zero is recalibrated)
    home = a.tool_home_in_base
    tj = home[:3, 3] + a.tool_joints @ home[:3, :3].T
    np.testing.assert_allclose(
        np.linalg.norm(a.slider_home_in_base - tj, axis=1), a.strut_lengths, atol=1e-15
    )
    assert p.perturbed() == p
    with pytest.raises(InvalidParameterError, match="mass_rel"):
        p.perturbed(mass_rel=-0.1)
    with pytest.raises(InvalidParameterError, match="must be > 0 kg"):
        p.perturbed(mass_rel=2.0, seed=1)


def test_a_degenerate_layout_is_refused():
    """Tool joints right below the sliders: every strut line meets the axis, rotation about z
    is uncontrolled (singular Jacobian)."""
    angles = np.deg2rad([90.0, 100.0, 210.0, 220.0, 330.0, 340.0])
    p = RobotParams.itd2()
    with pytest.raises(InvalidParameterError, match="do not control every tool direction"):
        RobotParams.from_layout(
            slider_radius=0.035,
            slider_angles=angles,
            tool_joint_radius=0.025,
            tool_joint_angles=angles,
            strut_length=0.06,
            tool_home_z=0.1,
            **{
                f: getattr(p, f)
                for f in (
                    "base_mass",
                    "base_com",
                    "base_inertia",
                    "tool_mass",
                    "tool_com",
                    "tool_inertia",
                    "slider_masses",
                    "slider_com_offsets",
                    "slider_inertias",
                    "strut_masses",
                    "strut_radii",
                    "stroke_min",
                    "stroke_max",
                )
            },
        )
    with pytest.raises(InvalidParameterError, match="expected 6 finite angles"):
        RobotParams.from_layout(
            slider_radius=0.035,
            slider_angles=angles[:5],
            tool_joint_radius=0.025,
            tool_joint_angles=angles,
            strut_length=0.06,
            tool_home_z=0.1,
        )


@pytest.mark.parametrize("value", ["1", True, b"1", None])
def test_robot_params_refuse_non_numbers(value):
    with pytest.raises(InvalidParameterError, match="tool_mass"):
        _with(tool_mass=value)


def _with(**change):
    import dataclasses

    return dataclasses.replace(RobotParams.itd2(), **change)


def test_robot_params_refuse_string_arrays():
    with pytest.raises(InvalidParameterError, match="slider_masses"):
        _with(slider_masses=["0.25"] * 6)
