"""Closed-loop inverse dynamics (itd_pin.dynamics.closed_loop) on chains that are not the ITD II:
a serial arm equals RNEA; a UR5 with a loop satisfies virtual power and, hand-held, carries its
weight."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import closed_loop_inverse_dynamics, load_closed_loop_model
from itd_pin.model import closures
from itd_pin.model.examples import example_robot_urdf
from tests.conftest import random_rigid


def test_serial_arm_closed_loop_id_equals_rnea():
    clm = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None)
    model, data = clm.model, clm.model.createData()
    rng = np.random.default_rng(14)
    q, v, a = pin.randomConfiguration(model), rng.normal(size=6), rng.normal(size=6)
    res = closed_loop_inverse_dynamics(clm, data, q, v, a, actuated_v=np.arange(6))
    np.testing.assert_allclose(res.actuator, pin.rnea(model, data, q, v, a), rtol=1e-14, atol=1e-12)
    assert res.closure.size == 0


def _ur5_closed_chain():
    """UR5 with a point of its wrist held on a fixed point of its base link (a spherical loop)."""
    from lxml import etree

    clm0 = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None)
    d0 = clm0.model.createData()
    q_target = np.array([0.4, -1.1, 1.4, -0.7, 1.1, 0.4])
    pin.framesForwardKinematics(clm0.model, d0, q_target)
    base = d0.oMf[clm0.model.getFrameId("base_link")]
    anchor = np.array([0.05, 0.02, 0.03])
    wrist = d0.oMf[clm0.model.getFrameId("wrist_2_link")]
    point = base.actInv(wrist.act(anchor))
    root = etree.parse(str(example_robot_urdf("ur5_robot.urdf"))).getroot()
    loop = etree.SubElement(root, "loop", name="hold", type="spherical")
    etree.SubElement(loop, "link1", link="wrist_2_link", xyz=" ".join(map(str, anchor)))
    etree.SubElement(loop, "link2", link="base_link", xyz=" ".join(repr(float(x)) for x in point))
    return etree.tostring(root).decode(), q_target


def test_closed_chain_on_a_ur5_satisfies_virtual_power():
    """A loop on another robot: actuator power = dE/dt, the closure forces do no work."""
    xml, q_target = _ur5_closed_chain()
    clm = load_closed_loop_model(xml, root_joint=None)
    model, data = clm.model, clm.model.createData()
    actuated = np.array([3, 4, 5])  # the wrist; shoulder and elbow follow the loop
    passive = np.array([0, 1, 2])
    rng = np.random.default_rng(15)
    q = closures.project_configuration(clm, data, q_target + 0.05, fixed_dofs=actuated)
    qd_act, qdd_act = rng.normal(size=3), rng.normal(size=3)

    def motion(t):
        qa = q[actuated] + qd_act * t + 0.5 * qdd_act * t**2
        q_t = q.copy()
        q_t[actuated] = qa
        q_t = closures.project_configuration(clm, data, q_t, fixed_dofs=actuated)
        v = np.zeros(6)
        v[actuated] = qd_act + qdd_act * t
        v = closures.complete_velocity(clm, data, q_t, v, fixed_dofs=actuated)
        a = np.zeros(6)
        a[actuated] = qdd_act
        a = closures.complete_acceleration(clm, data, q_t, v, a, fixed_dofs=actuated)
        return q_t, v, a

    q0, v0, a0 = motion(0.0)
    res = closed_loop_inverse_dynamics(clm, data, q0, v0, a0, actuated_v=actuated)
    assert res.closure.shape == (3,) and np.abs(res.closure).max() > 1e-3
    h = 1e-3
    c1 = np.array([-1, 9, -45, 0, 45, -9, 1]) / 60.0

    def energy(t):
        qt, vt, _ = motion(t)
        return pin.computeKineticEnergy(model, data, qt, vt) + pin.computePotentialEnergy(
            model, data, qt
        )

    de_dt = c1 @ np.array([energy(k * h) for k in range(-3, 4)]) / h
    assert res.actuator @ v0[actuated] == pytest.approx(de_dt, rel=1e-6)
    assert passive.size == 3


def test_closed_chain_on_a_hand_held_ur5_static_equilibrium():
    """Free-flying root held by a hand, loop closed: at rest the hand carries the weight."""
    xml, q_target = _ur5_closed_chain()
    clm = load_closed_loop_model(xml, root_joint="free_flyer")
    model, data = clm.model, clm.model.createData()
    q = pin.neutral(model)
    q[:7] = pin.SE3ToXYZQUAT(pin.SE3(random_rigid(np.random.default_rng(16))))
    q[7:] = q_target
    q = closures.project_configuration(clm, data, q, fixed_dofs=np.r_[np.arange(6), 9, 10, 11])
    res = closed_loop_inverse_dynamics(
        clm, data, q, np.zeros(12), np.zeros(12), actuated_v=np.arange(9, 12), root_v=np.arange(6)
    )
    rot = pin.XYZQUATToSE3(q[:7]).rotation
    weight = pin.computeTotalMass(model) * model.gravity.linear
    np.testing.assert_allclose(rot @ res.root_wrench[:3], -weight, atol=1e-10)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_an_under_actuated_five_bar_is_singular_not_a_huge_closure_force(backend):
    """Issue 26: the planar five-bar (its spherical loop's out-of-plane row is ~3e-18 of the
    others, the rounding of zero) with one of its two motors leaves the square force system
    singular; its LU returned a closure force of -1.2e16 N with a zero residual. Both paths
    refuse it; with both motors the same state solves (in least squares) to forces of a
    newton or less, which still equal the static balance."""
    from itd_pin import ClosedChain
    from itd_pin.exceptions import SingularityError

    five = ClosedChain.example("five-bar")
    clm, q, zero = five.clm, five.q_reference, np.zeros(five.nv)
    with pytest.raises(SingularityError, match="singular"):
        closed_loop_inverse_dynamics(
            clm, clm.model.createData(), q, zero, zero, five.actuated_v[:1], backend=backend
        )
    both = closed_loop_inverse_dynamics(
        clm, clm.model.createData(), q, zero, zero, five.actuated_v, backend=backend
    )
    assert np.abs(both.closure).max() < 10.0 and np.abs(both.actuator).max() < 10.0
    jac = five.closure_jacobian(q)
    gravity = pin.rnea(clm.model, clm.model.createData(), q, zero, zero)
    balance = jac.T @ both.closure
    balance[five.actuated_v] += both.actuator
    np.testing.assert_allclose(balance, gravity, atol=1e-12)


def test_closed_chain_inverse_dynamics_refuses_bad_states_with_the_python_messages(robot):
    """ClosedChain.inverse_dynamics leaves q, v, a to the compiled core's checks (issue 24: no
    NumPy validation first): a wrong shape, a non-finite entry or something that is not
    numbers is still the InvalidInputError of as_float_array, word for word; lists and
    integer arrays are still converted (the same forces)."""
    from itd_pin import InvalidInputError
    from itd_pin._validation import as_float_array
    from tests.conftest import random_motion_pair

    tool, base = random_motion_pair(robot, np.random.default_rng(5))
    q, v, a = robot.state(tool, base, "lumped")
    chain = robot.chain("lumped")
    ref = chain.inverse_dynamics(q, v, a)
    same = chain.inverse_dynamics(list(q), v.tolist(), a)
    np.testing.assert_array_equal(same.actuator, ref.actuator)
    nan = a.copy()
    nan[4] = np.inf
    for bad, name in ((q[:-1], "q"), (q[None], "q"), ("q", "q"), (None, "q")):
        with pytest.raises(InvalidInputError) as err:
            chain.inverse_dynamics(bad, v, a)
        with pytest.raises(InvalidInputError) as want:
            as_float_array(bad, name, (chain.nq,))
        assert str(err.value) == str(want.value)
    for args, name, n in (((q, v[:3], a), "v", chain.nv), ((q, v, nan), "a", chain.nv)):
        with pytest.raises(InvalidInputError) as err:
            chain.inverse_dynamics(*args)
        with pytest.raises(InvalidInputError) as want:
            as_float_array(args["va".index(name) + 1], name, (n,))
        assert str(err.value) == str(want.value)
