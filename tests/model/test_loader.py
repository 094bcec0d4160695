"""The generic loader and closure kinematics, on example-robot-data's UR5 with added loops."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from itd_pin import UrdfLoopError, load_closed_loop_model
from itd_pin.model import closures
from itd_pin.model.examples import example_robot_urdf

Q_TARGET = np.array([0.4, -1.1, 1.4, -0.7, 1.1, 0.4])


def _reachable_anchor() -> tuple[str, str]:
    """The ee_link anchor's pose in base_link at Q_TARGET (so every loop can close)."""
    clm = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None)
    data = clm.model.createData()
    pin.framesForwardKinematics(clm.model, data, Q_TARGET)
    base = data.oMf[clm.model.getFrameId("base_link")]
    ee = data.oMf[clm.model.getFrameId("ee_link")] * pin.SE3(np.eye(3), np.array([0.05, 0, 0]))
    rel = base.actInv(ee)
    rpy = pin.rpy.matrixToRpy(rel.rotation)
    return " ".join(repr(float(x)) for x in rel.translation), " ".join(repr(float(x)) for x in rpy)


XYZ, RPY = _reachable_anchor()


def ur5_with_loop(kind: str, xyz=XYZ, rpy=RPY) -> str:
    root = etree.parse(str(example_robot_urdf("ur5_robot.urdf"))).getroot()
    loop = etree.SubElement(root, "loop", name="close", type=kind)
    etree.SubElement(loop, "link1", link="ee_link", xyz="0.05 0 0")
    etree.SubElement(loop, "link2", link="base_link", xyz=xyz, rpy=rpy)
    return etree.tostring(root).decode()


def test_serial_arm_without_loops():
    clm = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None)
    assert clm.model.nq == 6 and clm.loops == [] and clm.n_constraints == 0
    data = clm.model.createData()
    assert closures.closure_residual(clm, data, pin.neutral(clm.model)).size == 0


@pytest.mark.parametrize("kind, size", [("spherical", 3), ("fixed", 6)])
def test_projection_closes_the_loop(kind, size):
    clm = load_closed_loop_model(ur5_with_loop(kind), root_joint=None)
    model = clm.model
    data = model.createData()
    assert clm.n_constraints == size and len(clm.constraint_models) == 1
    q0 = Q_TARGET + np.array([0.2, -0.2, 0.15, 0.3, -0.2, 0.25])
    q = closures.project_configuration(clm, data, q0)
    assert np.abs(closures.closure_residual(clm, data, q)).max() <= 1e-12


@pytest.mark.parametrize("kind", ["spherical", "fixed"])
def test_jacobian_vs_finite_differences(kind):
    clm = load_closed_loop_model(ur5_with_loop(kind), root_joint=None)
    model = clm.model
    data = model.createData()
    rng = np.random.default_rng(1)
    q = rng.uniform(-2, 2, model.nq)
    jac = closures.closure_jacobian(clm, data, q)
    eps = 1e-6
    fd = np.zeros_like(jac)
    for k in range(model.nv):
        dv = np.zeros(model.nv)
        dv[k] = eps
        rp = closures.closure_residual(clm, data, pin.integrate(model, q, dv))
        rm = closures.closure_residual(clm, data, pin.integrate(model, q, -dv))
        fd[:, k] = (rp - rm) / (2 * eps)
    np.testing.assert_allclose(jac, fd, atol=1e-8)


def test_spherical_drift_vs_second_difference():
    """For a = 0 (straight line in joint space), d²r/dt² equals the drift exactly."""
    clm = load_closed_loop_model(ur5_with_loop("spherical"), root_joint=None)
    model = clm.model
    data = model.createData()
    rng = np.random.default_rng(2)
    q, v = rng.uniform(-2, 2, model.nq), rng.normal(size=model.nv)
    h = 1e-4
    r = [closures.closure_residual(clm, data, q + s * h * v) for s in (-1, 0, 1)]
    fd = (r[0] - 2 * r[1] + r[2]) / h**2
    np.testing.assert_allclose(closures.closure_drift(clm, data, q, v), fd, atol=1e-6)


@pytest.mark.parametrize("kind", ["spherical", "fixed"])
def test_completed_motion_keeps_the_loop_closed(kind):
    """Velocity and acceleration completion: the closure's velocity stays zero along the motion."""
    clm = load_closed_loop_model(ur5_with_loop(kind), root_joint=None)
    model = clm.model
    data = model.createData()
    rng = np.random.default_rng(3)
    q = closures.project_configuration(clm, data, Q_TARGET + 0.1)
    fixed = [3, 4, 5] if kind == "spherical" else []
    v = closures.complete_velocity(clm, data, q, rng.normal(size=6), fixed_dofs=fixed)
    a = closures.complete_acceleration(clm, data, q, v, rng.normal(size=6), fixed_dofs=fixed)
    jac = closures.closure_jacobian(clm, data, q)
    assert np.abs(jac @ v).max() <= 1e-12 * max(1.0, np.abs(v).max())

    def rate(t):
        qt = q + v * t + 0.5 * a * t**2  # revolute joints: q'' = a exactly
        return closures.closure_jacobian(clm, data, qt) @ (v + a * t)

    h = 1e-4
    deriv = (rate(h) - rate(-h)) / (2 * h)
    assert np.abs(deriv).max() <= 1e-6 * max(1.0, np.abs(a).max())
    # a non-completed acceleration breaks it: the check can fail
    a_bad = a + rng.normal(size=6)

    def rate_bad(t):
        qt = q + v * t + 0.5 * a_bad * t**2
        return closures.closure_jacobian(clm, data, qt) @ (v + a_bad * t)

    assert np.abs((rate_bad(h) - rate_bad(-h)) / (2 * h)).max() > 1e-3


@pytest.mark.parametrize(
    "mutate, fragment",
    [
        (lambda loop: loop.set("type", "hinge"), "type 'hinge'"),
        (lambda loop: loop.remove(loop.find("link2")), "missing <link2"),
        (lambda loop: loop.find("link1").set("link", "no_such_link"), "'no_such_link' is not in"),
        (lambda loop: loop.find("link1").set("xyz", "1 2"), "3 finite numbers"),
    ],
)
def test_malformed_loops_are_refused(mutate, fragment):
    root = etree.fromstring(ur5_with_loop("spherical").encode())
    mutate(root.find("loop"))
    with pytest.raises(UrdfLoopError) as err:
        load_closed_loop_model(etree.tostring(root).decode(), root_joint=None)
    assert fragment in str(err.value)
