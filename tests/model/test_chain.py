"""ClosedChain: every shipped robot, the ITD II, and two robots written here (extended URDF, MJCF).

The identities: closures after ``assemble``; velocity/acceleration constraints after
``complete``; virtual power of the inverse dynamics; ID → constrained FD round trip;
closed-loop FK ∘ IK over the workspace. Then the three ways in, the typed errors.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, Robot
from itd_pin.description import examples
from itd_pin.exceptions import ActuationError, AssemblyError, InvalidInputError, UrdfLoopError
from itd_pin.model import closures
from itd_pin.model.chain import ClosedChain, Workspace

ROOT = Path(__file__).resolve().parents[2]

# A planar four-bar (crank, coupler, rocker) assembled at qpos0, closed by a <connect>.
FOUR_BAR_MJCF = """<mujoco model="four-bar">
  <worldbody>
    <body name="ground">
      <body name="crank">
        <joint name="crank_hinge" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.004" mass="0.05"/>
        <body name="coupler" pos="0 0 0.05">
          <joint name="coupler_hinge" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0.09 0 0.02" size="0.004" mass="0.04"/>
        </body>
      </body>
      <body name="rocker" pos="0.1 0 0">
        <joint name="rocker_hinge" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 -0.01 0 0.07" size="0.004" mass="0.03"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="coupler_rocker" body1="coupler" body2="rocker" anchor="0.09 0 0.02"/>
  </equality>
  <actuator>
    <motor joint="crank_hinge"/>
  </actuator>
</mujoco>
"""


PAIR = "closed_loop: [['closedloop1_A', 'closedloop1_B']]\n"


def _link(name, mass=0.05, com=(0, 0, 0.05)):
    i = 1e-5
    return (
        f'<link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/>'
        f'<mass value="{mass}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial></link>"
    )


def _revolute(name, parent, child, xyz="0 0 0", axis="0 1 0"):
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>'
        '<limit lower="-3" upper="3" effort="1" velocity="10"/></joint>'
    )


def four_bar_extended(folder: Path, yaml_text: str | None = None) -> Path:
    """The four-bar in Gepetto's convention: a plain URDF, a 6d frame pair, a revolute joint
    (``closedloop1_A``) before the rocker's closure frame."""
    urdf = (
        '<?xml version="1.0"?><robot name="four-bar">'
        + _link("ground", 1.0)
        + _link("crank", 0.05, (0, 0, 0.025))
        + _link("coupler", 0.04, (0.045, 0, 0.01))
        + _link("rocker", 0.03, (-0.005, 0, 0.035))
        + _link("pin", 0.001, (0, 0, 0))
        + _revolute("mot_crank", "ground", "crank")
        + _revolute("free_coupler", "crank", "coupler", "0 0 0.05")
        + _revolute("free_rocker", "ground", "rocker", "0.1 0 0")
        + _revolute("closedloop1_A", "rocker", "pin", "-0.01 0 0.07")
        + '<joint name="closedloop1_B" type="fixed"><parent link="coupler"/>'
        + '<child link="coupler_end"/><origin xyz="0.09 0 0.02"/></joint>'
        + '<link name="coupler_end"/>'
        + "</robot>"
    )
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "robot.urdf").write_text(urdf)
    (folder / "robot.yaml").write_text(
        yaml_text or PAIR + "type: ['6d']\nname_mot: ['mot_crank']\n"
    )
    return folder


def _rocker_workspace(chain: ClosedChain) -> Workspace:
    home = chain.tool_pose(chain.q_reference)
    return Workspace(home, np.array([0, 0, 0, 0, 0.15, 0]))


@pytest.fixture(scope="module")
def mjcf_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mjcf") / "four_bar.xml"
    path.write_text(FOUR_BAR_MJCF)
    return path


def _chain(name: str, tmp: Path) -> ClosedChain:
    if name in examples.EXAMPLES:
        return ClosedChain.example(name)
    if name == "itd2":
        return Robot.itd2().chain("lumped")
    if name == "four-bar-mjcf":
        path = tmp / "four_bar.xml"
        path.write_text(FOUR_BAR_MJCF)
        chain = ClosedChain.from_mjcf(path, tool="rocker", task_axes=("ry",))
    else:
        folder = four_bar_extended(tmp / "four_bar")
        chain = ClosedChain.from_extended_urdf(folder, tool="rocker", task_axes=("ry",))
    chain.workspace = _rocker_workspace(chain)
    return chain


ROBOTS = [*examples.EXAMPLES, "itd2", "four-bar-extended", "four-bar-mjcf"]


@pytest.fixture(scope="module", params=ROBOTS)
def chain(request, tmp_path_factory) -> ClosedChain:
    return _chain(request.param, tmp_path_factory.mktemp(request.param))


def _base(chain, rng):
    if chain.root != "free":
        return None
    pose = np.eye(4)
    pose[:3, :3] = pin.rpy.rpyToMatrix(*rng.uniform(-0.3, 0.3, 3))
    pose[:3, 3] = rng.uniform(-0.2, 0.2, 3)
    return BodyState(pose, rng.normal(size=6) * 0.3, rng.normal(size=6) * 3.0)


def _samples(chain, n=6, seed=0):
    """(q_actuated, qd, qdd, base) over the workspace: IK of sampled tool poses."""
    rng = np.random.default_rng(seed)
    out = []
    for target in chain.workspace.sample(n, seed):
        qa = chain.actuator_positions(chain.inverse_kinematics(target))
        qd = rng.normal(size=chain.n_actuated) * 0.2
        qdd = rng.normal(size=chain.n_actuated) * 2.0
        out.append((qa, qd, qdd, _base(chain, rng)))
    return out


def test_assemble_closes_and_complete_satisfies_the_constraints(chain):
    for qa, qd, qdd, base in _samples(chain):
        q, v, a = chain.state(qa, qd, qdd, base)
        assert np.abs(chain.closure_residual(q)).max() <= 1e-10
        np.testing.assert_allclose(chain.actuator_positions(q), qa, atol=1e-14, rtol=0)
        jac = chain.closure_jacobian(q)
        drift = closures.closure_drift(chain.clm, chain.data, q, v)
        assert np.abs(jac @ v).max() <= 1e-10
        assert np.abs(jac @ a + drift).max() <= 1e-10
        np.testing.assert_array_equal(v[chain.actuated_v], qd)
        np.testing.assert_array_equal(a[chain.actuated_v], qdd)


def test_virtual_power_and_the_forward_dynamics_round_trip(chain):
    for qa, qd, qdd, base in _samples(chain, seed=1):
        q, v, a = chain.state(qa, qd, qdd, base)
        f = chain.inverse_dynamics(q, v, a)
        tree = pin.rnea(chain.model, chain.data, q, v, a)
        power = f.actuator @ v[chain.actuated_v]
        if chain.root == "free":
            power += f.root_wrench @ v[chain.root_v]
        assert abs(power - v @ tree) <= 1e-9 * max(abs(v @ tree), np.abs(tree).max() * 1e-3)
        wrench = f.root_wrench if chain.root == "free" else None
        a_fd = chain.forward_dynamics(q, v, f.actuator, root_wrench=wrench)
        assert np.abs(a_fd - a).max() <= 1e-8 * max(1.0, np.abs(a).max())
        if chain.root == "free":  # the hand-held way: the root's acceleration prescribed
            a_pr = chain.forward_dynamics(q, v, f.actuator, root_acceleration=a[chain.root_v])
            assert np.abs(a_pr - a).max() <= 1e-8 * max(1.0, np.abs(a).max())


def test_fk_of_ik_is_the_identity_over_the_workspace(chain):
    for target in chain.workspace.sample(12, seed=2):
        q_ik = chain.inverse_kinematics(target)
        q = chain.assemble(chain.actuator_positions(q_ik))  # from the reference, not q_ik
        assert np.abs(chain.task_error(q, target)).max() <= 1e-10
        assert np.abs(chain.closure_residual(q)).max() <= 1e-10


def test_hand_held_tool_state_matches_the_actuator_state():
    """Tool motion → (q, v, a) and actuator motion → (q, v, a) agree (Gough–Stewart)."""
    chain = ClosedChain.example("gough-stewart")
    rng = np.random.default_rng(4)
    for qa, qd, qdd, base in _samples(chain, 3, seed=4):
        q, v, a = chain.state(qa, qd, qdd, base)
        pin.forwardKinematics(chain.model, chain.data, q, v, a)
        fid = chain.tool_frame
        pose = pin.updateFramePlacement(chain.model, chain.data, fid).homogeneous
        twist = pin.getFrameVelocity(chain.model, chain.data, fid, closures.LWA).vector
        acc = pin.getFrameClassicalAcceleration(chain.model, chain.data, fid, closures.LWA).vector
        _, v2, a2 = chain.tool_state(BodyState(pose, twist, acc), base)
        np.testing.assert_allclose(v2, v, atol=1e-10)
        np.testing.assert_allclose(a2, a, atol=1e-9)
        assert rng is not None


def test_itd_generic_path_equals_closed_form_and_robot():
    robot = Robot.itd2()
    chain = robot.chain("lumped")
    rng = np.random.default_rng(5)
    for tool_in_base in robot.workspace_poses(8, seed=5)[60:]:
        base = _base(chain, rng)
        tool = BodyState(
            base.pose @ tool_in_base, rng.normal(size=6) * 0.05, rng.normal(size=6) * 1.0
        )
        q, v, a = chain.tool_state(tool, base)
        f = chain.inverse_dynamics(q, v, a)
        closed = robot.actuator_forces(tool, base, "closed_form").total
        today = robot.closed_loop_forces(tool, base, "lumped")
        scale = np.abs(closed).max()
        assert np.abs(f.actuator - closed).max() <= 1e-10 * scale
        assert np.abs(f.actuator - today.actuator).max() <= 1e-10 * scale
        np.testing.assert_allclose(f.root_wrench, today.root_wrench, rtol=0, atol=1e-10 * scale)


def test_mobility_and_the_ranks():
    five = ClosedChain.example("five-bar")
    assert (five.mobility, five.closure_rank, five.clm.n_constraints) == (2, 2, 3)
    assert ClosedChain.example("delta").mobility == 3
    assert ClosedChain.example("gough-stewart").mobility == 6
    assert Robot.itd2().chain().mobility == 6


def test_over_actuation_refused_under_actuation_accepted():
    """Issue 27: a passive degree of freedom is physics; only an over-driven loop is refused."""
    actuated = ["motor_0", "motor_1", "elbow_0"]
    with pytest.raises(ActuationError, match=r"over-actuated.*mobility 2") as info:
        ClosedChain.from_urdf(examples.five_bar_urdf(), actuated)
    assert (info.value.mobility, info.value.n_actuated) == (2, len(actuated))
    under = ClosedChain.from_urdf(examples.five_bar_urdf(), ["motor_0"])
    assert (under.mobility, under.n_actuated, under.fully_actuated) == (2, 1, False)


def test_actuators_that_leave_passive_motion_refused():
    """A pendulum hangs from the five-bar's end (mobility 3): actuating both motors and an
    elbow has the right count but leaves the pendulum free (and the loop over-driven)."""
    urdf = examples.five_bar_urdf().replace(
        "</robot>",
        _revolute("pendulum", "end_effector", "bob") + _link("bob") + "</robot>",
    )
    ClosedChain.from_urdf(urdf, ["motor_0", "motor_1", "pendulum"])  # fine
    with pytest.raises(ActuationError, match="passive coordinate"):
        ClosedChain.from_urdf(urdf, ["motor_0", "motor_1", "elbow_0"])


def test_assemble_out_of_reach_raises_with_the_residual():
    chain = ClosedChain.example("five-bar")
    with pytest.raises(AssemblyError) as info:
        chain.assemble([-1.0, 1.0])  # cranks turned apart: the elbows are beyond 2 distal lengths
    assert info.value.residual > 1e-3
    with pytest.raises(AssemblyError):
        chain.inverse_kinematics(
            np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.5], [0, 0, 0, 1.0]])
        )


def test_mjcf_anchors_follow_mujoco(mjcf_path):
    """Away from qpos0 the connect residual is MuJoCo's (second anchor placed from qpos0)."""
    mujoco = pytest.importorskip("mujoco")
    chain = ClosedChain.from_mjcf(mjcf_path)
    m = mujoco.MjModel.from_xml_path(str(mjcf_path))
    d = mujoco.MjData(m)
    for q in np.random.default_rng(6).uniform(-0.4, 0.4, (5, 3)):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        ours = chain.closure_residual(q)
        assert np.abs(ours).max() > 1e-3
        np.testing.assert_allclose(ours, d.efc_pos[:3], atol=1e-12)


def test_two_formats_give_the_same_kinematics(tmp_path, mjcf_path):
    """The four-bar from MJCF (3-D connect) and from the extended URDF (6-D pair after a
    revolute joint, 3 of its 6 rows redundant in the plane) assemble and move alike."""
    mj = ClosedChain.from_mjcf(mjcf_path)
    ext = ClosedChain.from_extended_urdf(four_bar_extended(tmp_path / "fb"))
    assert (mj.mobility, ext.mobility) == (1, 1)
    assert (ext.closure_rank, ext.clm.n_constraints) == (3, 6)
    for qa, qd, qdd in [(0.1, 0.5, -2.0), (-0.2, -1.0, 3.0)]:
        q1, v1, a1 = mj.state([qa], [qd], [qdd])
        q2, v2, a2 = ext.state([qa], [qd], [qdd])
        for a, b in [
            ("crank_hinge", "mot_crank"),
            ("coupler_hinge", "free_coupler"),
            ("rocker_hinge", "free_rocker"),
        ]:
            i = mj.model.joints[mj.model.getJointId(a)].idx_v
            k = ext.model.joints[ext.model.getJointId(b)].idx_v
            np.testing.assert_allclose([q1[i], v1[i], a1[i]], [q2[k], v2[k], a2[k]], atol=1e-11)


def test_load_dispatches_by_format(tmp_path, mjcf_path):
    assert ClosedChain.load(mjcf_path).actuated == ("crank_hinge",)
    assert ClosedChain.load(four_bar_extended(tmp_path / "x")).actuated == ("mot_crank",)
    urdf = tmp_path / "five.urdf"
    urdf.write_text(examples.five_bar_urdf())
    assert ClosedChain.load(urdf, ["motor_0", "motor_1"]).mobility == 2
    with pytest.raises(InvalidInputError, match="actuated"):
        ClosedChain.load(urdf)


# ------------------------------------------------------------------ bad input
def test_loop_naming_a_missing_link_names_it_and_the_file(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(
        examples.five_bar_urdf().replace('<link2 link="distal_1_end"', '<link2 link="nowhere"')
    )
    with pytest.raises(UrdfLoopError, match=r"bad\.urdf.*'nowhere'"):
        ClosedChain.from_urdf(path, ["motor_0", "motor_1"])


def test_urdf_pinocchio_cannot_read_names_the_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text(examples.five_bar_urdf().replace('child link="distal_1_end"', 'child link="x"'))
    with pytest.raises(UrdfLoopError, match=r"broken\.urdf"):
        ClosedChain.from_urdf(path, ["motor_0", "motor_1"])


def test_nonexistent_actuated_joint(tmp_path):
    path = tmp_path / "five.urdf"
    path.write_text(examples.five_bar_urdf())
    with pytest.raises(InvalidInputError, match=r"five\.urdf.*no joint 'motor_9'"):
        ClosedChain.from_urdf(path, ["motor_0", "motor_9"])


@pytest.mark.parametrize(
    "yaml_text, match",
    [
        (
            "closed_loop: [['closedloop1_A', 'nope']]\ntype: ['6d']\nname_mot: ['mot_crank']\n",
            "frame 'nope'",
        ),
        (
            "closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d']\nname_mot: ['motX']\n",
            "joint 'motX'",
        ),
        (
            PAIR + "type: ['2d']\nname_mot: ['mot_crank']\n",
            "'2d'",
        ),
        ("closed_loop: [['closedloop1_A', 'closedloop1_B']]\ntype: ['6d', '3d']\n", "one of"),
        ("closed_loop: [['closedloop1_A']]\n", "pairs"),
        (  # issue 27: the re-typing keys are read; an unknown type is refused
            PAIR + "joint_name: ['x']\njoint_type: ['BALL']\n",
            r"joint_type\[0\] = 'BALL' \(for joint 'x'\)",
        ),
    ],
)
def test_robot_yaml_not_matching_its_urdf(tmp_path, yaml_text, match):
    folder = four_bar_extended(tmp_path / "fb", yaml_text)
    with pytest.raises(UrdfLoopError, match=match) as info:
        ClosedChain.from_extended_urdf(folder)
    assert "robot.yaml" in str(info.value)


@pytest.mark.parametrize(
    "equality, match",
    [
        ('<joint joint1="crank_hinge" joint2="rocker_hinge"/>', "<joint>.*cannot be expressed"),
        ('<connect site1="a" site2="b"/>', "site"),
        ('<connect body1="coupler" body2="nobody" anchor="0 0 0"/>', "nobody|Pinocchio"),
        # Pinocchio 4.1 reads this anchor silently as garbage
        ('<connect body1="coupler" body2="rocker" anchor="0 0 oops"/>', "anchor='0 0 oops'"),
    ],
)
def test_mjcf_equalities_pinocchio_cannot_express(tmp_path, equality, match):
    path = tmp_path / "bad.xml"
    path.write_text(FOUR_BAR_MJCF.replace("</equality>", equality + "</equality>"))
    with pytest.raises(UrdfLoopError, match=match) as info:
        ClosedChain.from_mjcf(path)
    assert "bad.xml" in str(info.value)


def test_mjcf_weld_is_read(tmp_path):
    """Pinocchio 4.1 drops <weld>; ours reads it: welding the rocker to the ground locks it."""
    path = tmp_path / "weld.xml"
    path.write_text(FOUR_BAR_MJCF.replace("</equality>", '<weld body1="rocker"/></equality>'))
    with pytest.raises(ActuationError, match="mobility 0"):
        ClosedChain.from_mjcf(path)


def test_bad_arguments():
    chain = ClosedChain.example("five-bar")
    with pytest.raises(InvalidInputError, match="q_actuated"):
        chain.assemble([0.0])
    with pytest.raises(InvalidInputError, match="root"):
        ClosedChain.from_urdf(examples.five_bar_urdf(), ["motor_0", "motor_1"], root="hand")
    with pytest.raises(InvalidInputError, match="name"):
        ClosedChain.example("hexapod")
    with pytest.raises(InvalidInputError, match="base"):
        chain.state([0, 0], [0, 0], [0, 0], BodyState.at_rest(np.eye(4)))
