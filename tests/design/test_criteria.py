"""Each design criterion against an independent computation (issue 25, "What must hold").

* moving mass: the sum of the parameter sets' own masses;
* workspace: every sample assembled again from its actuator positions
  (``ClosedChain.assemble``, forward kinematics) puts the tip on the sample; the ITD II's
  closed-form inverse kinematics (eqs. 1-5) gives the same actuator positions; a volume
  too large is refused, and the closed form agrees that an actuator leaves its stroke;
* conditioning: the ITD II's closed-form Jacobian, and finite differences of the
  assembly for the Gough–Stewart;
* envelope: the joint circles' radii.
"""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import design
from itd_pin.description.examples.gough_stewart import GoughStewartParams
from itd_pin.design.criteria import (
    Target,
    inverse_condition,
    reduced_jacobian,
    workspace_poses,
)
from itd_pin.design.families import itd_params
from itd_pin.exceptions import InvalidInputError
from itd_pin.robots.itd2 import Robot

IK_TOL_M = 1e-9
"""[m] the inverse kinematics closes loops and task to 1e-12; assembling from the actuator
positions again (Gauss-Newton to 1e-12) reproduces the tip well inside this."""


@pytest.fixture(scope="module")
def itd():
    fam = design.family("itd-hexapod")
    return fam, fam.member(fam.default())


def _tip(member, pose):
    return pose[:3, 3] + pose[:3, :3] @ member.tip_in_tool


def test_moving_mass_is_the_sum_of_the_parameter_sets_masses(itd):
    fam, member = itd
    p = itd_params(fam.values(fam.default()))
    expected = p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()
    assert abs(design.criteria.moving_mass(member.chain) - expected) < 1e-12
    gs = design.family("gough-stewart")
    g = GoughStewartParams()
    expected = g.platform_mass + 6 * (g.cylinder_mass + g.rod_mass)
    assert abs(design.evaluate(gs, gs.default()).criteria["moving_mass_kg"] - expected) < 1e-12


def test_workspace_samples_reassemble_onto_the_target_tips(itd):
    """The criterion's inverse kinematics, checked by assembling from the actuators."""
    fam, member = itd
    chain = member.chain
    target = Target(tilt_rad=np.deg2rad(2.0))
    poses = workspace_poses(member, target)
    tips = np.array([_tip(member, p) for p in poses])
    home_tip = _tip(member, chain.workspace.home)
    offsets = tips - home_tip
    assert np.allclose(np.hypot(offsets[1:, 0], offsets[1:, 1]), 0.002, atol=1e-15)
    assert np.allclose(np.abs(offsets[1:, 2]), 0.002, atol=1e-15)
    robot = Robot(itd_params(fam.values(fam.default())))
    for pose in poses:
        q = chain.inverse_kinematics(pose)
        q_a = chain.actuator_positions(q)
        q_fk = chain.assemble(q_a)  # from the reference assembly, not from q
        assert np.abs(chain.tool_pose(q_fk) - pose).max() < IK_TOL_M
        assert np.abs(robot.slider_positions(pose) - q_a).max() < IK_TOL_M  # eqs. (1)-(5)
    ev = design.evaluate(fam, fam.default(), target)
    assert ev.criteria["workspace_ok"] and ev.constraints["workspace"] == 0.0
    assert ev.details["n_reached"] == ev.details["n_samples"] == len(poses)


def test_a_volume_beyond_the_stroke_fails_and_the_closed_form_agrees(itd):
    """A 90 mm tall cylinder: the sliders (stroke -40..+60 mm about home, 5 mm margin)
    cannot follow the tip 45 mm down; the closed form confirms the stroke excess."""
    fam, member = itd
    target = Target(workspace_height_m=0.090)
    ev = design.evaluate(fam, fam.default(), target)
    assert not ev.criteria["workspace_ok"] and ev.constraints["workspace"] > 0
    robot = Robot(itd_params(fam.values(fam.default())))
    q = np.array([robot.slider_positions(p, check_limits=False)
                  for p in workspace_poses(member, target)])  # fmt: skip
    lo, hi = robot.params.stroke_min, robot.params.stroke_max
    span = hi - lo
    excess = np.maximum(lo + 0.05 * span - q, q - (hi - 0.05 * span)) / span
    assert excess.max() > 0 and abs(excess.max() - ev.constraints["workspace"]) < 1e-9


def test_conditioning_matches_the_closed_form_jacobian(itd):
    """``qd = J [v; w]`` in closed form (the ITD II's actuator Jacobian): the reduced
    Jacobian is its inverse, rotation rows scaled by the platform radius."""
    fam, member = itd
    robot = Robot(itd_params(fam.values(fam.default())))
    scale = np.diag([1.0, 1.0, 1.0, *[member.length_scale_m] * 3])
    conds = []
    for pose in workspace_poses(member, Target(tilt_rad=np.deg2rad(2.0))):
        q = member.chain.inverse_kinematics(pose)
        jac = reduced_jacobian(member.chain, q, member.length_scale_m)
        closed = scale @ np.linalg.inv(robot.actuator_jacobian(pose))
        assert np.abs(jac - closed).max() < 1e-9 * np.abs(closed).max()
        conds.append(inverse_condition(closed))
    ev = design.evaluate(fam, fam.default(), Target(tilt_rad=np.deg2rad(2.0)))
    assert abs(ev.criteria["min_conditioning"] - min(conds)) < 1e-9


def test_conditioning_matches_finite_differences_of_the_assembly():
    """Gough–Stewart: the reduced Jacobian by central differences of ``assemble`` (forward
    kinematics through the closures), step 1e-6 m: truncation ~1e-12 relative."""
    fam = design.family("gough-stewart")
    member = fam.member(fam.default())
    chain = member.chain
    q0 = chain.q_reference
    q_a0 = chain.actuator_positions(q0)
    h = 1e-6
    cols = []
    for k in range(chain.n_actuated):
        poses = []
        for s in (1.0, -1.0):
            dq = q_a0.copy()
            dq[k] += s * h
            poses.append(chain.tool_pose(chain.assemble(dq, q0)))
        p1, p2 = poses
        rot = p1[:3, :3] @ p2[:3, :3].T
        ang = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]]) / 2
        cols.append(np.r_[(p1[:3, 3] - p2[:3, 3]) / (2 * h), ang / (2 * h) * member.length_scale_m])
    fd = np.column_stack(cols)
    jac = reduced_jacobian(chain, q0, member.length_scale_m)
    assert np.abs(jac - fd).max() < 1e-6 * np.abs(fd).max()
    assert abs(inverse_condition(jac) - inverse_condition(fd)) < 1e-6


def test_envelope_is_the_widest_joint_circle():
    """The ITD II's slider guides (35 mm) lie outside its tool joints (25 mm + the 2 mm
    volume); the Gough–Stewart's base joints (35 mm) outside its platform's (20 mm)."""
    for name in ("itd-hexapod", "gough-stewart"):
        fam = design.family(name)
        ev = design.evaluate(fam, fam.default())
        assert abs(ev.criteria["envelope_m"] - 0.070) < 1e-12
    fam = design.family("itd-hexapod")
    ev = design.evaluate(fam, fam.default(), Target(max_envelope_m=0.060))
    assert abs(ev.constraints["envelope_m"] - 0.010) < 1e-12 and not ev.constraints_met


def test_evaluate_many_is_evaluate_row_by_row():
    fam = design.family("gough-stewart")
    lo, hi = fam.bounds()
    X = lo + (hi - lo) * np.random.default_rng(3).uniform(size=(3, len(lo)))
    many = design.evaluate_many(fam, X)
    for row, ev in zip(X, many, strict=True):
        one = design.evaluate(fam, row)
        assert one.criteria == ev.criteria and one.constraints == ev.constraints
    with pytest.raises(InvalidInputError, match=r"expected an \(m, 6\) array") as err:
        design.evaluate_many(fam, X[:, :5])
    assert err.value.argument == "X"
    X[1, 0] = 9.0
    with pytest.raises(InvalidInputError) as err:
        design.evaluate_many(fam, X)
    assert err.value.argument == "X[1]" and "'base_radius'" in str(err.value)


def test_a_tilt_the_family_cannot_command_is_refused():
    fam = design.family("delta")
    with pytest.raises(InvalidInputError, match="controls no tool rotation") as err:
        design.evaluate(fam, fam.default(), Target(tilt_rad=0.01))
    assert err.value.argument == "tilt_rad"


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"band_hz": (12.0, 6.0)}, "band_hz"),
        ({"band_hz": (0.0, 6.0)}, "band_hz"),
        ({"workspace_radius_m": -1e-3}, "workspace_radius_m"),
        ({"workspace_box_m": (1e-3, 1e-3)}, "workspace_box_m"),
        ({"tilt_rad": 1.0}, "tilt_rad"),
        ({"stroke_margin": 0.5}, "stroke_margin"),
        ({"min_conditioning": 1.5}, "min_conditioning"),
        ({"max_force_N": 0.0}, "max_force_N"),
        ({"attenuation_db": float("nan")}, "attenuation_db"),
    ],
)
def test_target_refuses_bad_values_naming_them(kwargs, argument):
    with pytest.raises(InvalidInputError) as err:
        Target(**kwargs)
    assert err.value.argument == argument


def test_evaluate_refuses_what_is_no_family_or_target():
    fam = design.family("delta")
    with pytest.raises(InvalidInputError) as err:
        design.evaluate("delta", fam.default())
    assert err.value.argument == "family"
    with pytest.raises(InvalidInputError) as err:
        design.evaluate(fam, fam.default(), {"attenuation_db": 15})
    assert err.value.argument == "target"
