"""The result of closed-loop inverse dynamics (itd_pin.dynamics.forces: ClosedLoopForces), on
both backends: what each part means physically.

The parts are forces on the bodies: the closure force of a spherical loop is the force
[N], world axes, that link 2 exerts on link 1 at the anchor (link 2 feels its reaction),
the root wrench is the hand's on the root body (its local frame). Applied to the open tree
as external forces (Pinocchio's RNEA with ``fext``: an independent path, not the closure
Jacobian), they must leave exactly the actuators' forces on the actuated coordinates and
nothing on the others, while the motion is a moving, closure-consistent one.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import load_closed_loop_model
from itd_pin.dynamics import forces
from itd_pin.dynamics.closed_loop import closed_loop_inverse_dynamics
from itd_pin.model import closures
from itd_pin.numerics import force_system
from tests.conftest import random_rigid
from tests.dynamics.test_closed_loop import _ur5_closed_chain

ROOT_V = np.arange(6)
ACTUATED_V = np.arange(9, 12)  # the wrist; shoulder and elbow follow the loop


def _hand_held_loop_in_motion():
    """The hand-held UR5 with a wrist point held on its base link, in a random motion
    that satisfies the closure (root and wrist given, shoulder and elbow completed)."""
    xml, q_target = _ur5_closed_chain()
    clm = load_closed_loop_model(xml, root_joint="free_flyer")
    data = clm.model.createData()
    rng = np.random.default_rng(21)
    q = pin.neutral(clm.model)
    q[:7] = pin.SE3ToXYZQUAT(pin.SE3(random_rigid(rng)))
    q[7:] = q_target
    given = np.r_[ROOT_V, ACTUATED_V]
    q = closures.project_configuration(clm, data, q, fixed_dofs=given)
    v, a = np.zeros(12), np.zeros(12)
    v[given], a[given] = rng.normal(size=9), rng.normal(size=9)
    v = closures.complete_velocity(clm, data, q, v, fixed_dofs=given)
    a = closures.complete_acceleration(clm, data, q, v, a, fixed_dofs=given)
    return clm, data, q, v, a


def _as_external_forces(clm, data, q, result) -> pin.StdVec_Force:
    """The result's closure forces (link 2 on link 1 at the anchor, world axes; the
    reaction on link 2) and the hand's root wrench (root frame) as forces on the joints,
    each in its joint's local frame (RNEA's ``fext``)."""
    model = clm.model
    pin.framesForwardKinematics(model, data, q)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for k, loop in enumerate(clm.loops):
        assert loop.kind == "spherical"
        force = result.closure[3 * k : 3 * k + 3]
        for frame, sign in ((loop.frame1, 1.0), (loop.frame2, -1.0)):
            point = data.oMf[frame].translation
            world = pin.Force(sign * force, np.cross(point, sign * force))  # about the origin
            joint = model.frames[frame].parentJoint
            fext[joint] = fext[joint] + data.oMi[joint].actInv(world)
    fext[1] = fext[1] + pin.Force(result.root_wrench)  # the free flyer, its local frame
    return fext


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_the_parts_are_the_forces_on_the_bodies(backend):
    clm, data, q, v, a = _hand_held_loop_in_motion()
    result = closed_loop_inverse_dynamics(
        clm, data, q, v, a, actuated_v=ACTUATED_V, root_v=ROOT_V, backend=backend
    )
    assert isinstance(result, forces.ClosedLoopForces)
    np.testing.assert_allclose(result.tau_tree, pin.rnea(clm.model, data, q, v, a), atol=1e-10)
    assert np.abs(result.closure).max() > 1.0  # the loop carries load [N]
    assert np.abs(result.root_wrench[:3]).max() > 1.0  # the hand carries the weight [N]
    left = pin.rnea(clm.model, data, q, v, a, _as_external_forces(clm, data, q, result))
    expected = np.zeros(12)
    expected[ACTUATED_V] = result.actuator
    scale = np.abs(result.tau_tree).max()
    np.testing.assert_allclose(left, expected, rtol=0, atol=1e-9 * scale)
    assert result.residual <= 1e-9 * scale


def test_the_name_is_the_force_systems_solution():
    """The users' path keeps the one class, defined below both backends."""
    assert forces.ClosedLoopForces is force_system.ClosedLoopForces
    assert forces.__all__ == ["ClosedLoopForces"]
