"""The generated URDF: up to date, loads in yourdfpy and Pinocchio, right inertias."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from itd_pin import InvalidInputError, Robot
from itd_pin.robots.itd2 import RobotParams, generate_urdf
from tests.conftest import random_motion_pair

ROOT = Path(__file__).resolve().parents[3]
COMMITTED = ROOT / "urdf" / "itd2.urdf"


def test_committed_urdf_equals_fresh_generation():
    fresh = generate_urdf(RobotParams.itd2(), "distributed")
    assert COMMITTED.read_text(encoding="utf-8") == fresh, (
        "urdf/itd2.urdf is stale: run `make urdf` and commit the result"
    )


def test_generation_is_deterministic():
    p = RobotParams.itd2()
    assert generate_urdf(p) == generate_urdf(p)


def test_loads_in_yourdfpy(tmp_path):
    urdf = yourdfpy.URDF.load(str(COMMITTED), build_scene_graph=True, load_meshes=False)
    assert set(urdf.actuated_joint_names) >= {f"actuator_{i}" for i in range(6)}
    joint_types = [j.type for j in urdf.robot.joints]
    assert joint_types.count("prismatic") == 6
    assert joint_types.count("revolute") == 12
    assert joint_types.count("floating") == 1
    # its forward kinematics agrees with Pinocchio's at home (floating joint at identity)
    robot = Robot.itd2()
    q = robot.configuration(robot.params.tool_home_in_base)
    cfg = {}
    idx = robot.indices
    for i in range(6):
        cfg[f"actuator_{i}"] = q[idx.slider_q[i]]
        cfg[f"strut_{i}_u1"] = q[idx.strut_q[i, 0]]
        cfg[f"strut_{i}_u2"] = q[idx.strut_q[i, 1]]
    urdf.update_cfg(cfg)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    for i in range(6):
        t_end = urdf.get_transform(f"strut_{i}_end", "base")
        np.testing.assert_allclose(t_end, data.oMf[idx.strut_end_frames[i]].homogeneous, atol=1e-12)


def test_loads_in_pinocchio_with_expected_structure(robot):
    model = robot.model
    assert model.nq == 7 + 7 + 18 and model.nv == 6 + 6 + 18
    names = list(model.names)
    for i in range(6):  # actuator i is slider i, prismatic joints in actuator order
        assert names.index(f"actuator_{i}") < names.index(f"actuator_{i + 1}") if i < 5 else True
        assert model.joints[model.getJointId(f"actuator_{i}")].shortname() == "JointModelPZ"
    assert list(robot.indices.slider_v) == sorted(robot.indices.slider_v)
    assert len(robot.constraint_models) == 6
    assert all(cm.type == pin.ContactType.CONTACT_3D for cm in robot.constraint_models)


@pytest.mark.parametrize("strut_model", ["lumped", "distributed"])
def test_total_mass_and_centre(robot, strut_model):
    p = robot.params
    model = robot.closed_loop(strut_model).model
    data = model.createData()
    q = robot.configuration(p.tool_home_in_base)
    total = pin.computeTotalMass(model)
    expected = p.base_mass + p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()
    assert total == pytest.approx(expected, rel=1e-14)
    com = pin.centerOfMass(model, data, q)
    # independent sum of body centres of mass at home
    pts = [p.base_mass * p.base_com, p.tool_mass * (p.tool_home_in_base[:3, 3] + p.tool_com)]
    home_tj = p.tool_home_in_base[:3, 3] + p.tool_joints
    for i in range(6):
        pts.append(p.slider_masses[i] * (p.slider_home_in_base[i] + p.slider_com_offsets[i]))
        pts.append(p.strut_masses[i] * 0.5 * (p.slider_home_in_base[i] + home_tj[i]))
    np.testing.assert_allclose(com, np.sum(pts, axis=0) / expected, atol=1e-15)


def test_lumped_strut_is_two_end_point_masses(robot):
    """Lumped strut kinetic energy = ½(m/2)|v_slider joint|² + ½(m/2)|v_tool joint|² (the paper)."""
    rng = np.random.default_rng(9)
    clm = robot.closed_loop("lumped")
    model = clm.model
    data = model.createData()
    idx = robot.indices
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(20):
        tool, base = random_motion_pair(robot, rng)
        q, v, _ = robot.state(tool, base, "lumped")
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for i in range(6):
            strut = model.getJointId(f"strut_{i}_u2")
            ke = 0.5 * model.inertias[strut].vtiv(data.v[strut])
            m = robot.params.strut_masses[i]
            vs = pin.getFrameVelocity(model, data, idx.slider_frames[i], lwa).linear
            vt = pin.getFrameVelocity(model, data, idx.tool_joint_frames[i], lwa).linear
            assert ke == pytest.approx(0.25 * m * (vs @ vs + vt @ vt), rel=1e-12)


def test_distributed_strut_inertia_is_a_uniform_rod(robot):
    p = robot.params
    model = robot.closed_loop("distributed").model
    inertia = model.inertias[model.getJointId("strut_0_u2")]
    m, length, r = p.strut_masses[0], p.strut_lengths[0], p.strut_radii[0]
    np.testing.assert_allclose(inertia.lever, [0, 0, length / 2], atol=1e-15)
    expected = np.diag([m * (3 * r**2 + length**2) / 12] * 2 + [m * r**2 / 2])
    np.testing.assert_allclose(inertia.inertia, expected, rtol=1e-12, atol=1e-18)


def test_unknown_strut_model_refused():
    with pytest.raises(InvalidInputError, match="strut_model"):
        generate_urdf(RobotParams.itd2(), "hollow")
