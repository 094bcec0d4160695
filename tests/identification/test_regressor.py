"""The closed-chain regressor (itd_pin.identification.regressor): Y(q, v, a) times the
standard parameters equals the closed-loop inverse dynamics, on the ITD II, a hand-held
five-bar (redundant loop rows) and the Gough-Stewart example."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin import load_closed_loop_model
from itd_pin.dynamics.closed_loop import closed_loop_inverse_dynamics
from itd_pin.identification.friction import FrictionModel
from itd_pin.identification.regressor import ClosedChainRegressor, robot_states
from itd_pin.identification.states import random_states
from itd_pin.model import closures
from itd_pin.state import BodyState
from tests.conftest import random_motion_pair


def five_bar_urdf() -> str:
    """A planar five-bar (two actuated cranks on a hand-held base), closed by a spherical loop."""

    def link(name, length, mass):
        ixx = mass * length**2 / 12
        return (
            f'<link name="{name}"><inertial><origin xyz="{length / 2} 0.003 -0.002"/>'
            f'<mass value="{mass}"/><inertia ixx="{ixx * 0.1}" ixy="0" ixz="0" iyy="{ixx}" '
            f'iyz="0" izz="{ixx * 1.05}"/></inertial></link>'
        )

    def joint(name, parent, child, x, y, angle=0.0):
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{x} {y} 0" rpy="0 0 {angle}"/><axis xyz="0 0 1"/>'
            '<limit lower="-3" upper="3" effort="10" velocity="10"/></joint>'
        )

    base = (
        '<link name="base"><inertial><mass value="1.0"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
    )
    parts = [base, link("crank_a", 0.10, 0.2), link("rod_a", 0.15, 0.1),
             link("crank_b", 0.10, 0.25), link("rod_b", 0.15, 0.12)]  # fmt: skip
    parts += [
        joint("motor_a", "base", "crank_a", -0.05, 0.0, 1.9),
        joint("elbow_a", "crank_a", "rod_a", 0.10, 0.0, -1.2),
        joint("motor_b", "base", "crank_b", 0.05, 0.0, 1.2),
        joint("elbow_b", "crank_b", "rod_b", 0.10, 0.0, 1.2),
    ]
    loop = (
        '<loop name="tip" type="spherical"><link1 link="rod_a" xyz="0.15 0 0"/>'
        '<link2 link="rod_b" xyz="0.15 0 0"/></loop>'
    )
    return '<robot name="five_bar">' + "".join(parts) + loop + "</robot>"


def five_bar():
    clm = load_closed_loop_model(five_bar_urdf(), root_joint="free_flyer")
    model = clm.model
    act = np.array([model.joints[clm.joint_id(n)].idx_v for n in ("motor_a", "motor_b")])
    reg = ClosedChainRegressor(clm, act, np.arange(6), FrictionModel(1e-2))
    q = pin.neutral(model)
    qa = [model.joints[clm.joint_id(n)].idx_q for n in ("motor_a", "motor_b")]
    elbows = [model.joints[clm.joint_id(n)].idx_q for n in ("elbow_a", "elbow_b")]
    q[qa] = 0.0
    q[elbows] = [-0.6, 0.6]
    q = closures.project_configuration(clm, reg.data, q, fixed_dofs=np.r_[np.arange(6), act])
    return clm, reg, q


def test_regressor_reproduces_closed_loop_inverse_dynamics_on_the_itd2(robot):
    """Y(q, v, a) π_true = F (closed-loop RNEA + closure solve), moving tilted base."""
    reg = ClosedChainRegressor.for_robot(robot, friction=FrictionModel())
    pi = reg.standard_parameters()
    rng = np.random.default_rng(3)
    pairs = [random_motion_pair(robot, rng) for _ in range(12)]
    tool, base = BodyState.stack([p[0] for p in pairs]), BodyState.stack([p[1] for p in pairs])
    qs, vs, accs, jacs = robot_states(robot, tool, base)
    for k, (t, b) in enumerate(pairs):
        ref = robot.closed_loop_forces(t, b, check_limits=False).actuator
        q, v, a = robot.state(t, b)
        for y in (reg(q, v, a), reg(qs[k], vs[k], accs[k], jacs[k])):
            assert np.abs(y @ pi - ref).max() <= 1e-9 * np.abs(ref).max()


def test_regressor_on_a_hand_held_five_bar_matches_its_closed_loop_id():
    """Another closed chain: planar five-bar, 3-D loop (redundant rows), moving root."""
    clm, reg, q0 = five_bar()
    pi = reg.standard_parameters()
    rng = np.random.default_rng(5)
    qs, vs, accs = random_states(reg, q0, 10, rng, amplitude=0.2, root_motion=True)
    for q, v, a in zip(qs, vs, accs, strict=True):
        ref = closed_loop_inverse_dynamics(clm, reg.data, q, v, a, reg.actuated_v, reg.root_v)
        f = reg(q, v, a) @ pi - reg.friction.force(pi[reg.n_rigid :], v[reg.actuated_v])
        assert np.abs(f - ref.actuator).max() <= 1e-9 * np.abs(ref.actuator).max()


def test_regressor_accepts_a_closed_chain_hand_held_gough_stewart():
    """A ClosedChain (the Gough-Stewart example, free root): the regressor takes its
    actuators and root, and reproduces its own closed-loop inverse dynamics."""
    from itd_pin.model.chain import ClosedChain

    chain = ClosedChain.example("gough-stewart")
    reg = ClosedChainRegressor(chain, friction=None)
    pi = reg.standard_parameters()
    rng = np.random.default_rng(8)
    q0 = chain.q_reference
    base = BodyState(np.eye(4), rng.normal(size=6) * 0.2, rng.normal(size=6))
    qa0 = chain.actuator_positions(q0)
    for _ in range(4):
        qa = qa0 + rng.uniform(-0.005, 0.005, qa0.size)
        q, v, a = chain.state(qa, rng.normal(size=qa.size) * 0.1, rng.normal(size=qa.size), base)
        ref = chain.inverse_dynamics(q, v, a).actuator
        assert np.abs(reg(q, v, a) @ pi - ref).max() <= 1e-9 * np.abs(ref).max()
