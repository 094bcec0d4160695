"""Cross-check of the ITD's Pinocchio plant against MuJoCo on the generic MJCF export of the
same robot (``itd_pin.model.chain_mjcf`` of ``Robot.chain()``).

MuJoCo settings (stated, as its constraints are soft): RK4, timestep 1e-4 s,
loop closures as ``connect`` equalities with solref = (2e-4 s, 1) and
solimp = (0.9999, 0.9999, 0.001, 0.5, 2), Newton solver, tolerance 1e-14,
contacts disabled. Conventions handled explicitly in
``itd_pin.simulation.mujoco_plant``: quaternion (w, x, y, z) vs (x, y, z, w),
free-joint linear velocity in world axes vs body axes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_rigid

mujoco = pytest.importorskip("mujoco")

from itd_pin import BodyState, ClosedChain, Robot, motion  # noqa: E402
from itd_pin.description import examples  # noqa: E402
from itd_pin.exceptions import InvalidInputError  # noqa: E402
from itd_pin.model.chain_mjcf import chain_mjcf  # noqa: E402
from itd_pin.simulation.mujoco_plant import MujocoPlant  # noqa: E402
from itd_pin.simulation.plant import Plant, PlantConfig  # noqa: E402
from itd_pin.simulation.protocol import PlantRecord, RunnablePlant  # noqa: E402


def test_mjcf_loads_with_the_same_masses():
    robot = Robot()
    m = mujoco.MjModel.from_xml_string(robot.mjcf_string())
    p = robot.params
    total = p.base_mass + p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()
    assert sum(m.body_mass) == pytest.approx(total, rel=1e-12)
    assert m.neq == 6 and m.nv == 6 + 6 + 12


@pytest.mark.parametrize("strut_model", ["distributed", "lumped"])
@pytest.mark.slow
def test_pinocchio_plant_matches_mujoco_over_0_2_s(strut_model):
    robot = Robot()
    rng = np.random.default_rng(31)
    base_pose = random_rigid(rng, 0.1, 0.5)  # fixed, tilted base
    tool0 = BodyState(
        base_pose @ robot.params.tool_home_in_base,
        np.r_[0.005, -0.003, 0.004, 0.1, -0.05, 0.08],
        np.zeros(6),
    )
    static = robot.actuator_forces(
        BodyState.at_rest(tool0.pose), BodyState.at_rest(base_pose)
    ).total
    omega = 2 * np.pi * np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0])

    def forces(t):
        return static + 0.3 * np.sin(omega * t)

    plant = Plant(robot, PlantConfig(chain_options={"strut_model": strut_model}, step=1e-4))
    base = motion.StaticPose(base_pose)
    q0, v0 = plant.initial_state(tool0, base.state(0.0))
    ours = plant.simulate(base, lambda t, q, v: forces(t), 0.2, q0, v0, record_every=50)
    mj = MujocoPlant(robot.chain(strut_model), root_in_world=base_pose, timestep=1e-4)
    mj.set_state(q0, v0)
    theirs = mj.simulate(forces, 0.2, record_every=50)
    np.testing.assert_allclose(theirs.time, ours.time, atol=1e-12)
    tool_err = np.abs(theirs.tool_in_world[:, :3, 3] - ours.tool_in_world[:, :3, 3]).max()
    slider_err = np.abs(theirs.actuator_q - ours.actuator_q).max()
    assert tool_err <= 1e-5, tool_err
    assert slider_err <= 1e-5, slider_err
    assert np.ptp(ours.actuator_q, axis=0).max() > 5e-3  # a real motion, not a standstill


def _closure_gap_estimate(chain, q, v, forces, solref, solimp) -> float:
    """MuJoCo's quasi-static closure gap [m] at ``(q, v)`` under ``forces`` (root held).

    MuJoCo's soft equality (impedance d, solref (τ, ζ)) realises the constraint-space
    acceleration a = (1 − d)·a₀ + d·a_ref, with a₀ the acceleration the open tree would have
    there and a_ref = −b ṙ − k r, k = 1/(d²τ²ζ²). At rest in constraint space (ṙ = r̈ = 0) the
    gap settles at r = (1 − d)/d · a₀/k = (1 − d)·d·τ²ζ²·a₀. a₀ = J·ä of the tree under the
    same forces (Pinocchio: CRBA and RNEA, the root's coordinates held).
    """
    m = chain.model
    data = m.createData()
    mass = pin.crba(m, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.rnea(m, data, q, v, np.zeros(chain.nv))
    free = np.setdiff1d(np.arange(chain.nv), chain.root_v)
    acc = np.zeros(chain.nv)
    rhs = (chain.generalized_force(forces) - bias)[free]
    acc[free] = np.linalg.solve(mass[np.ix_(free, free)], rhs)
    a0 = float(np.abs(chain.closure_jacobian(q) @ acc).max())
    d, (tau, zeta) = solimp[0], solref
    return (1.0 - d) * d * tau**2 * zeta**2 * a0


@pytest.mark.parametrize("name", [*examples.EXAMPLES, "wrist"])
def test_every_example_plant_matches_mujoco_over_0_2_s(name, tmp_path):
    """Every shipped chain (and the MJCF wrist with a ball joint), released from home with
    1.2x its holding forces (a hand-held root held), through the same generic export and
    MuJoCo plant as the ITD: our plant (RKMK-4,
    1 ms, projection; its own error ≤ 1e-12 m) and MuJoCo (RK4, 0.1 ms, solref 0.2 ms,
    solimp 0.9999) agree to the closure gap MuJoCo's stiffness allows while the tool moves
    centimetres.

    Tolerance: the gap estimate r of :func:`_closure_gap_estimate` at the start (~1e-10 m
    here: (1 − d) τ² = 4e-12 s² times a₀ ≈ 16–26 m/s²), times 10: the chains speed up
    over the run (a₀ grows with the velocity terms), and the tool's deviation is that gap
    carried through the mechanism (a lever of order one at home).
    """
    if name == "wrist":  # the MJCF wrist below: a ball joint, two hinges in one body
        (tmp_path / "wrist.xml").write_text(wrist_mjcf())
        chain = ClosedChain.from_mjcf(tmp_path / "wrist.xml", tool="tip")
    else:
        chain = ClosedChain.example(name)
    q0, v0 = pin.neutral(chain.model), np.zeros(chain.nv)
    forces = 1.2 * chain.inverse_dynamics(q0, v0, np.zeros(chain.nv)).actuator
    if name == "wrist":  # the ball carries the platform: its holding forces are tiny
        forces += np.array([0.05, -0.05, 0.02])  # [N]
    base = motion.StaticPose() if chain.root == "free" else None
    plant = Plant(chain, PlantConfig(step=1e-3))
    q, v = q0, v0
    ours = [chain.tool_pose(q)[:3, 3]]
    for k in range(200):
        q, v, _ = plant.step(q, v, k * 1e-3, forces, base)
        ours.append(chain.tool_pose(q)[:3, 3])
    mj = MujocoPlant(chain, timestep=1e-4)
    mj.set_state(q0, v0)
    theirs = mj.simulate(forces, 0.2, record_every=10)
    tol = 10.0 * _closure_gap_estimate(chain, q0, v0, forces, mj.solref, mj.solimp)
    ours = np.array(ours)
    assert theirs.time.shape == (201,)
    assert np.abs(ours[-1] - ours[0]).max() > 5e-3  # [m] a real motion
    assert 1e-11 < tol < 2e-9, tol
    assert theirs.closure_residual.max() <= tol, (theirs.closure_residual.max(), tol)
    assert np.abs(ours - theirs.tool_in_world[:, :3, 3]).max() <= tol


def _tool_path(plant: RunnablePlant, base, forces, duration: float, tool, every: int):
    """Any plant's tool path [m] through the run protocol alone (no question which plant)."""
    assert isinstance(plant, RunnablePlant)
    q0, v0 = plant.initial_state(tool, None if base is None else base.state(0.0))
    record = plant.run(base, forces, duration, q0, v0, record_every=every)
    assert isinstance(record, PlantRecord)
    assert record.q.shape == (record.time.size, plant.chain.nq)
    assert record.v.shape == (record.time.size, plant.chain.nv)
    np.testing.assert_allclose(record.q[0], q0, rtol=0, atol=1e-15)
    return record.time, record.tool_in_world[:, :3, 3], (q0, v0)


@pytest.mark.parametrize(("name", "duration"), [("five-bar", 0.2), ("gough-stewart", 0.08)])
def test_both_plants_run_through_one_protocol(name, duration):
    """Plant and MujocoPlant through one function (RunnablePlant: initial_state, run; the
    PlantRecord read back): released from home with 1.2x the holding forces (a fixed root,
    a hand-held one held still: the base motion a StaticPose for both), the tool paths agree
    to the bound of test_every_example_plant_matches_mujoco_over_0_2_s (10x MuJoCo's
    quasi-static closure gap for its solref, solimp). The Gough-Stewart runs 80 ms: its
    legs reach their 10 mm stroke ends after 0.1 s."""
    chain = ClosedChain.example(name)
    home = pin.neutral(chain.model)
    forces = 1.2 * chain.inverse_dynamics(home, np.zeros(chain.nv), np.zeros(chain.nv)).actuator
    base = motion.StaticPose() if chain.root == "free" else None
    tool = BodyState.at_rest(chain.tool_pose(home))
    ours_plant, mj = Plant(chain, PlantConfig(step=1e-3)), MujocoPlant(chain, timestep=1e-4)
    t_ours, ours, (q0, v0) = _tool_path(ours_plant, base, forces, duration, tool, 1)
    t_mj, theirs, (q0_mj, _) = _tool_path(mj, base, lambda t: forces, duration, tool, 10)
    np.testing.assert_allclose(q0_mj, q0, rtol=0, atol=1e-15)  # the same chain's state
    np.testing.assert_allclose(t_mj, t_ours, rtol=0, atol=1e-12)
    tol = 10.0 * _closure_gap_estimate(chain, q0, v0, forces, mj.solref, mj.solimp)
    assert np.abs(ours[-1] - ours[0]).max() > 5e-3  # [m] a real motion
    assert 1e-11 < tol < 2e-9, tol
    assert np.abs(ours - theirs).max() <= tol


def test_native_stepping_equals_the_per_step_harness():
    """ctrl set once per 1 ms hold with MuJoCo stepping natively (mj_step's nstep), and the
    same forces precomputed through mujoco.rollout, end where the per-step harness (the force
    function asked at every 0.1 ms step) ends, to 1e-12, at every recorded instant: the
    forces are a zero-order hold, so the three give MuJoCo the same ctrl at every step. The
    ITD II on a tilted, held base, 50 ms, records every 3 steps (not a divisor of the hold)."""
    robot = Robot()
    rng = np.random.default_rng(3)
    base_pose = random_rigid(rng, 0.1, 0.5)
    static = robot.actuator_forces(
        BodyState.at_rest(base_pose @ robot.params.tool_home_in_base), BodyState.at_rest(base_pose)
    ).total
    omega = 2 * np.pi * np.arange(3.0, 9.0)

    def forces(t):
        return static + 0.3 * np.sin(omega * np.floor(t / 1e-3 + 1e-9) * 1e-3)

    mj = MujocoPlant(robot.chain(), root_in_world=base_pose, timestep=1e-4)
    q0, v0 = mj.initial_state(
        BodyState.at_rest(base_pose @ robot.params.tool_home_in_base), BodyState.at_rest(base_pose)
    )
    per_step = mj.run(None, forces, 0.05, q0, v0, record_every=3)
    native = mj.run(None, forces, 0.05, q0, v0, record_every=3, hold=1e-3)
    mj.set_state(q0, v0)
    rolled = mj.rollout(np.array([forces(k * 1e-4) for k in range(500)]), record_every=3)
    assert np.ptp(per_step.actuator_q, axis=0).max() > 1e-4  # [m] a real motion
    for run in (native, rolled):
        np.testing.assert_allclose(run.time, per_step.time, rtol=0, atol=1e-15)
        np.testing.assert_allclose(run.q, per_step.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(run.v, per_step.v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mj.state()[0], per_step.q[-1], rtol=0, atol=1e-12)
    with pytest.raises(InvalidInputError, match="hold"):
        mj.simulate(forces, 0.01, hold=1.5e-4)
    with pytest.raises(InvalidInputError, match="forces"):
        mj.rollout(np.zeros((10, 5)))


def test_mujoco_plant_refuses_a_base_motion_it_does_not_follow():
    """MuJoCo's model is built for one root motion: run() refuses another by name, accepts
    the held pose at rest (the plant's own base motion for Plant) and its root_motion."""
    chain = ClosedChain.example("gough-stewart")
    q0, v0 = pin.neutral(chain.model), np.zeros(chain.nv)
    forces = chain.inverse_dynamics(q0, v0, np.zeros(chain.nv)).actuator
    held = MujocoPlant(chain)
    assert held.run(motion.StaticPose(), forces, 1e-3, q0, v0).time.shape == (11,)
    shaken = motion.MultiSine(
        amplitudes=np.array([1e-3, 0, 0, 0, 0, 0]), frequencies=np.full(6, 5.0)
    )
    with pytest.raises(InvalidInputError, match=r"base_motion.*root_motion"):
        held.run(shaken, forces, 1e-3, q0, v0)
    elsewhere = motion.StaticPose(pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])).homogeneous)
    with pytest.raises(InvalidInputError, match="base_motion"):
        held.run(elsewhere, forces, 1e-3, q0, v0)
    moving = MujocoPlant(chain, root_motion=shaken)
    with pytest.raises(InvalidInputError, match="base_motion"):
        moving.run(None, forces, 1e-3, q0, v0)
    assert moving.run(shaken, forces, 1e-3, q0, v0).time.shape == (11,)
    fixed = MujocoPlant(ClosedChain.example("five-bar"))
    five = fixed.chain
    with pytest.raises(InvalidInputError, match="fixed in the world"):
        fixed.run(
            motion.StaticPose(), np.zeros(2), 1e-3, pin.neutral(five.model), np.zeros(five.nv)
        )


def test_state_map_round_trips_and_places_every_body():
    """Pinocchio (q, v) → MuJoCo (qpos, qvel) → back is the identity for a hand-held chain
    held at a tilted pose away from its reference assembly; MuJoCo's bodies then sit where
    Pinocchio's joints are."""
    robot = Robot()
    chain = robot.chain()
    rng = np.random.default_rng(5)
    base_pose = random_rigid(rng, 0.1, 0.5)
    tool = BodyState(
        base_pose @ robot.params.tool_home_in_base @ random_rigid(rng, 0.005, 0.1),
        rng.normal(size=6) * 0.05,
        np.zeros(6),
    )
    q, v, _ = chain.tool_state(tool, BodyState.at_rest(base_pose))
    mj = MujocoPlant(chain, root_in_world=base_pose)
    mj.set_state(q, v)
    q2, v2 = mj.state()
    np.testing.assert_allclose(q2, q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-15)
    data = chain.model.createData()
    pin.forwardKinematics(chain.model, data, q, v)
    for j in range(2, chain.model.njoints):
        name = chain.model.names[j]
        if name.endswith("_u1"):  # merged into the universal joint's second body
            continue
        body = mj.model.body(name).id
        np.testing.assert_allclose(mj.data.xpos[body], data.oMi[j].translation, atol=1e-15)
        np.testing.assert_allclose(
            mj.data.xmat[body].reshape(3, 3), data.oMi[j].rotation, atol=1e-14
        )
    mujoco.mj_forward(mj.model, mj.data)
    assert np.abs(mj.data.efc_pos).max() < 1e-12  # MuJoCo sees the loops closed


def test_bad_input_is_refused(tmp_path):
    chain = ClosedChain.example("five-bar")
    with pytest.raises(InvalidInputError, match="root_in_world"):
        MujocoPlant(chain, root_in_world=np.eye(4))
    with pytest.raises(InvalidInputError, match="timestep"):
        MujocoPlant(chain, timestep=0.0)
    mj = MujocoPlant(chain)
    with pytest.raises(InvalidInputError, match="q"):
        mj.set_state(np.zeros(3), np.zeros(chain.nv))
    with pytest.raises(InvalidInputError, match="duration"):
        mj.simulate(np.zeros(2), float("nan"))
    with pytest.raises(InvalidInputError, match="forces"):
        mj.simulate(np.zeros(3), 0.01)
    with pytest.raises(InvalidInputError, match="forces"):
        mj.simulate(lambda t: np.full(2, np.nan), 0.01)
    with pytest.raises(InvalidInputError, match="record_every"):
        mj.simulate(np.zeros(2), 0.01, record_every=0)
    chain_path = tmp_path / "a--b" / "five.xml"  # an XML comment cannot hold "--"
    chain_path.parent.mkdir()
    chain_path.write_text(chain_mjcf(chain))
    back = ClosedChain.from_mjcf(chain_path)
    assert "- -" in chain_mjcf(back)
    mujoco.MjModel.from_xml_string(chain_mjcf(back))


@pytest.mark.parametrize("name", ["itd2", "gough-stewart"])
@pytest.mark.slow
def test_a_hand_held_root_moving_along_a_prescribed_motion_matches_mujoco(name):
    """The hand shakes the root on all six axes (3-8 Hz, mm and degrees); holding forces plus
    sines drive the actuators for 0.2 s. Our plant (the root's motion a 6-D constraint on
    Pinocchio's constraintDynamics, RKMK-4 at 1 ms, projection) against MuJoCo simulating
    the tree in the root's frame with the root's inertial and gravity forces added at every
    RK4 stage (MujocoPlant(root_motion=...)): the actuators and the tool agree to 1e-8 m while
    the actuators move 6 cm; measured 1.5e-10 to 6e-10 m, the order of the soft closures' gap
    (the fixed-root bound above). Without the root forces MuJoCo misses by 4 cm."""
    chain = Robot.itd2().chain() if name == "itd2" else ClosedChain.example(name)
    base = motion.MultiSine(
        amplitudes=np.array([3e-3, -2e-3, 2e-3, 0.03, -0.02, 0.025]),
        frequencies=np.array([5.0, 6.0, 7.0, 4.0, 8.0, 3.0]),
    )
    q0, v0, _ = chain.state(
        chain.actuator_positions(chain.q_reference),
        np.zeros(chain.n_actuated),
        np.zeros(chain.n_actuated),
        base.state(0.0),
    )
    held = chain.inverse_dynamics(q0, np.zeros(chain.nv), np.zeros(chain.nv)).actuator
    omega = 2 * np.pi * np.linspace(3.0, 8.0, chain.n_actuated)

    def forces(t):
        return held + 0.2 * np.abs(held).max() * np.sin(omega * t)

    plant = Plant(chain, PlantConfig(step=1e-3))
    q, v = q0, v0
    ours = [chain.actuator_positions(q)]
    tool = [chain.tool_pose(q)[:3, 3]]
    for k in range(200):
        q, v, _ = plant.step(q, v, k * 1e-3, forces(k * 1e-3), base)
        ours.append(chain.actuator_positions(q))
        tool.append(chain.tool_pose(q)[:3, 3])
    ours, tool = np.array(ours), np.array(tool)
    held_fn = lambda t: forces(np.floor(t / 1e-3 + 1e-9) * 1e-3)  # noqa: E731 - 1 ms hold
    mj = MujocoPlant(chain, root_motion=base, timestep=1e-4)
    mj.set_state(q0, v0)
    theirs = mj.simulate(held_fn, 0.2, record_every=10)
    assert np.ptp(ours, axis=0).max() > 1e-3  # [m] the actuators move
    assert np.abs(theirs.actuator_q - ours).max() < 1e-8
    assert np.abs(theirs.tool_in_world[:, :3, 3] - tool).max() < 1e-8
    assert theirs.closure_residual.max() < 1e-8
    still = MujocoPlant(chain, timestep=1e-4)  # the same run with the root held still
    still.set_state(q0, v0)
    assert np.abs(still.simulate(held_fn, 0.2, record_every=10).actuator_q - ours).max() > 1e-3


def wrist_mjcf() -> str:
    """A 3-UPS/S spherical wrist written as MJCF: the platform on a central ball joint, three
    prismatic legs whose universal joint is two hinges in one body (Pinocchio: a composite
    joint), each leg's end joined to the platform by a <connect> (a spherical joint)."""
    centre = np.array([0.0, 0.0, 0.15])
    legs, connects = [], []
    for i in range(3):
        a = 2 * np.pi * i / 3
        base = np.array([0.1 * np.cos(a), 0.1 * np.sin(a), 0.0])
        top = centre + np.array([0.05 * np.cos(a + 0.5), 0.05 * np.sin(a + 0.5), 0.02])
        z = (top - base) / np.linalg.norm(top - base)
        x = np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        quat = pin.Quaternion(np.column_stack([x, np.cross(z, x), z]))
        length = float(np.linalg.norm(top - base))
        pos = " ".join(repr(float(c)) for c in base)
        wxyz = " ".join(repr(float(c)) for c in (quat.w, quat.x, quat.y, quat.z))
        legs.append(
            f'<body name="leg_{i}" pos="{pos}" quat="{wxyz}">'
            f'<joint name="leg_{i}_u1" type="hinge" axis="1 0 0"/>'
            f'<joint name="leg_{i}_u2" type="hinge" axis="0 1 0"/>'
            f'<geom type="cylinder" fromto="0 0 0 0 0 {0.6 * length!r}" size="0.006" mass="0.02"/>'
            f'<body name="rod_{i}"><joint name="leg_{i}_slide" type="slide" axis="0 0 1"/>'
            f'<geom type="cylinder" fromto="0 0 {0.4 * length!r} 0 0 {length!r}" size="0.004" '
            'mass="0.01"/></body></body>'
        )
        connects.append(
            f'<connect name="top_{i}" body1="rod_{i}" body2="platform" anchor="0 0 {length!r}"/>'
        )
    motors = "".join(f'<motor joint="leg_{i}_slide"/>' for i in range(3))
    return (
        '<mujoco model="wrist"><worldbody><body name="ground">'
        '<geom type="cylinder" size="0.11 0.005" mass="1"/>'
        '<body name="platform" pos="0 0 0.15"><joint name="wrist" type="ball"/>'
        '<geom type="cylinder" size="0.06 0.005" pos="0 0 0.02" mass="0.1"/>'
        '<body name="tip" pos="0.05 0 0.02"/></body>'  # a point on the rim, the tool
        f"{''.join(legs)}</body></worldbody><equality>{''.join(connects)}</equality>"
        f"<actuator>{motors}</actuator></mujoco>"
    )


def test_a_wrist_with_ball_and_multi_joint_bodies_reads_as_mujoco_sees_it(tmp_path):
    """MJCF with a ball joint and two hinges in one body (a 3-UPS/S wrist): mobility 3; away
    from qpos0 our closure residuals are MuJoCo's constraint violations (efc_pos); the
    export maps such a state to MuJoCo and back exactly."""
    path = tmp_path / "wrist.xml"
    path.write_text(wrist_mjcf())
    chain = ClosedChain.from_mjcf(path, tool="tip")
    assert chain.mobility == 3 and chain.closure_rank == 9
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for _ in range(5):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)  # w x y z
        rest = rng.uniform(-0.3, 0.3, chain.nq - 4)
        d.qpos[:] = np.r_[quat, rest]
        q = np.r_[quat[1:], quat[0], rest]  # Pinocchio's ball: x y z w, then the same order
        mujoco.mj_forward(m, d)
        ours = chain.closure_residual(q)
        assert np.abs(ours).max() > 1e-3
        np.testing.assert_allclose(ours, d.efc_pos[:9], atol=1e-12)
    plant = MujocoPlant(chain)  # the ball and the two-hinge bodies map one to one
    v = rng.normal(size=chain.nv)
    plant.set_state(q, v)
    q_back, v_back = plant.state()
    q_back[:4] *= np.sign(q_back[3] * q[3])  # a quaternion and its negative: one rotation
    np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v_back, v, rtol=0, atol=1e-15)


@pytest.mark.parametrize("source", ["mjcf", "extended"])
def test_test_robots_match_mujoco(source, tmp_path):
    """The two robots written in tests/model/test_chain.py through MuJoCo too: the MJCF four-bar
    as written (its connect made stiff), the extended-URDF one through our export (a weld)."""
    mujoco = pytest.importorskip("mujoco")
    from tests.model.test_chain import FOUR_BAR_MJCF, four_bar_extended

    if source == "mjcf":
        path = tmp_path / "four_bar.xml"
        text = FOUR_BAR_MJCF.replace(
            'anchor="0.09 0 0.02"/>',
            'anchor="0.09 0 0.02" solref="2e-4 1" solimp="0.9999 0.9999 0.001 0.5 2"/>',
        ).replace("<worldbody>", '<option timestep="1e-4" integrator="RK4"/><worldbody>')
        path.write_text(text)
        chain = ClosedChain.from_mjcf(path, tool="rocker", task_axes=("ry",))
        xml = text
    else:
        chain = ClosedChain.from_extended_urdf(
            four_bar_extended(tmp_path / "fb"), tool="rocker", task_axes=("ry",)
        )
        xml = chain_mjcf(chain, timestep=1e-4)
    q, v = pin.neutral(chain.model), np.zeros(chain.nv)
    torque = chain.inverse_dynamics(q, v, np.zeros(chain.nv)).actuator + 0.002
    plant = Plant(chain, PlantConfig(step=1e-3))
    rocker = chain.model.joints[
        chain.model.getJointId("rocker_hinge" if source == "mjcf" else "free_rocker")
    ].idx_q
    ours = []
    for k in range(200):
        q, v, _ = plant.step(q, v, k * 1e-3, torque)
        ours.append(q[rocker])
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    jid = mujoco.mj_name2id(
        m, mujoco.mjtObj.mjOBJ_JOINT, "rocker_hinge" if source == "mjcf" else "free_rocker"
    )
    d.ctrl[:] = torque
    theirs = []
    for k in range(2000):
        mujoco.mj_step(m, d)
        if k % 10 == 9:
            theirs.append(d.qpos[m.jnt_qposadr[jid]])
    ours, theirs = np.array(ours), np.array(theirs)
    assert np.abs(ours[-1]) > 0.05  # [rad] the rocker swings
    assert np.abs(ours - theirs).max() < 1e-6
