"""The compiled core (itd_pin._core) against the Python reference, its oracle, to 1e-12."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from itd_pin import (
    InvalidInputError,
    SingularityError,
    closed_loop_inverse_dynamics,
    load_closed_loop_model,
)
from itd_pin.compiled import CompiledClosedLoop
from itd_pin.model import closures
from itd_pin.model.examples import example_robot_urdf
from tests.conftest import random_motion_pair, random_rigid
from tests.dynamics.test_closed_loop import _ur5_closed_chain

REL = 1e-12


def _rel(ref: np.ndarray, got: np.ndarray) -> float:
    """Largest difference relative to the reference's largest entry."""
    return float(np.abs(ref - got).max() / max(np.abs(ref).max(), 1e-300))


def _assert_same_forces(ref, got) -> None:
    for field in ("actuator", "closure", "root_wrench", "tau_tree"):
        assert _rel(getattr(ref, field), getattr(got, field)) <= REL, field


@pytest.mark.parametrize("strut_model", ["distributed", "lumped"])
def test_itd_inverse_dynamics_matches_python(robot, strut_model):
    """Seeded random states, tilted, moving and rotating base: both strut models."""
    clm = robot.closed_loop(strut_model)
    data = clm.model.createData()
    core = CompiledClosedLoop.from_closed_loop_model(clm)
    idx = robot.indices
    root = np.arange(6)
    rng = np.random.default_rng(1212)
    states = []
    for _ in range(25):
        tool, base = random_motion_pair(robot, rng)
        q, v, a = robot.state(tool, base, strut_model)
        states.append((q, v, a))
        ref = closed_loop_inverse_dynamics(clm, data, q, v, a, idx.slider_v, root)
        _assert_same_forces(ref, core.inverse_dynamics(q, v, a, idx.slider_v, root))
        assert _rel(closures.closure_jacobian(clm, data, q), core.closure_jacobian(q)) <= REL
        assert _rel(closures.closure_drift(clm, data, q, v), core.closure_drift(q, v)) <= REL
        # on the closures: residual at the projection's tolerance in both
        assert np.abs(core.closure_residual(q)).max() <= 1e-11
    qs, vs, as_ = (np.array(x) for x in zip(*states, strict=True))
    act, clo, wrench, tau = core.inverse_dynamics_batch(qs, vs, as_, idx.slider_v, root)
    for k, (q, v, a) in enumerate(states):
        single = core.inverse_dynamics(q, v, a, idx.slider_v, root)
        np.testing.assert_array_equal(act[k], single.actuator)
        np.testing.assert_array_equal(clo[k], single.closure)
        np.testing.assert_array_equal(wrench[k], single.root_wrench)
        np.testing.assert_array_equal(tau[k], single.tau_tree)


def _ur5_states(clm, rng, actuated, n):
    """Random states of a UR5 with a loop, completed by the Python reference."""
    data = clm.model.createData()
    _, q_target = _ur5_closed_chain()
    nv = clm.model.nv
    out = []
    for _ in range(n):
        q = pin.neutral(clm.model)
        if nv == 12:
            q[:7] = pin.SE3ToXYZQUAT(pin.SE3(random_rigid(rng)))
        q[-6:] = q_target + rng.uniform(-0.05, 0.05, 6)
        fixed = np.r_[np.arange(nv - 6), actuated] if nv == 12 else actuated
        q = closures.project_configuration(clm, data, q, fixed_dofs=fixed)
        v = closures.complete_velocity(clm, data, q, rng.normal(size=nv), fixed_dofs=fixed)
        a = closures.complete_acceleration(clm, data, q, v, rng.normal(size=nv), fixed_dofs=fixed)
        out.append((q, v, a))
    return out


@pytest.mark.parametrize("root_joint", [None, "free_flyer"])
def test_ur5_with_a_loop_matches_python(root_joint):
    """A second model with a loop: fixed and free-flying (moving, rotating) root."""
    xml, _ = _ur5_closed_chain()
    clm = load_closed_loop_model(xml, root_joint=root_joint)
    data = clm.model.createData()
    core = CompiledClosedLoop(clm.model, clm.constraint_models)
    off = 6 if root_joint else 0
    actuated = off + np.array([3, 4, 5])
    root = np.arange(6) if root_joint else None
    for q, v, a in _ur5_states(clm, np.random.default_rng(55), actuated, 10):
        ref = closed_loop_inverse_dynamics(clm, data, q, v, a, actuated, root)
        _assert_same_forces(ref, core.inverse_dynamics(q, v, a, actuated, root))
        assert _rel(closures.closure_drift(clm, data, q, v), core.closure_drift(q, v)) <= REL


def _ur5_fixed_loop_xml() -> str:
    """UR5 whose wrist frame is welded to a frame of its base link (a 6-D loop)."""
    clm0 = load_closed_loop_model(example_robot_urdf("ur5_robot.urdf"), root_joint=None)
    d0 = clm0.model.createData()
    q0 = np.array([0.4, -1.1, 1.4, -0.7, 1.1, 0.4])
    pin.framesForwardKinematics(clm0.model, d0, q0)
    base = d0.oMf[clm0.model.getFrameId("base_link")]
    wrist = d0.oMf[clm0.model.getFrameId("wrist_3_link")]
    rel = base.actInv(wrist)
    root = etree.parse(str(example_robot_urdf("ur5_robot.urdf"))).getroot()
    loop = etree.SubElement(root, "loop", name="weld", type="fixed")
    etree.SubElement(loop, "link1", link="wrist_3_link", xyz="0.01 0.02 0.03", rpy="0.1 0 0")
    rpy = pin.rpy.matrixToRpy(rel.rotation @ pin.rpy.rpyToMatrix(0.1, 0, 0))
    xyz = rel.act(np.array([0.01, 0.02, 0.03]))
    etree.SubElement(
        loop,
        "link2",
        link="base_link",
        xyz=" ".join(repr(float(x)) for x in xyz),
        rpy=" ".join(repr(float(x)) for x in rpy),
    )
    return etree.tostring(root).decode()


def test_fixed_loop_kinematics_and_minimum_norm_dynamics_match_python():
    """A 6-D loop (log6 residual, Jlog6 Jacobian) and a non-square force system (least squares)."""
    clm = load_closed_loop_model(_ur5_fixed_loop_xml(), root_joint="free_flyer")
    data = clm.model.createData()
    core = CompiledClosedLoop.from_closed_loop_model(clm)
    rng = np.random.default_rng(66)
    for _ in range(10):
        q = pin.randomConfiguration(clm.model, -np.ones(13), np.ones(13))
        q[:3] = rng.uniform(-1, 1, 3)
        v, a = rng.normal(size=12), rng.normal(size=12)
        assert _rel(closures.closure_residual(clm, data, q), core.closure_residual(q)) <= REL
        assert _rel(closures.closure_jacobian(clm, data, q), core.closure_jacobian(q)) <= REL
        assert _rel(closures.closure_drift(clm, data, q, v), core.closure_drift(q, v)) <= REL
        # 12 equations, 6 actuators + 6 closure forces + 6 root: the minimum-norm solution
        ref = closed_loop_inverse_dynamics(
            clm, data, q, v, a, np.arange(6, 12), np.arange(6), tol=1e-6
        )
        got = core.inverse_dynamics(q, v, a, np.arange(6, 12), np.arange(6), tol=1e-6)
        _assert_same_forces(ref, got)


def test_the_singularity_error_reports_the_free_columns_singular_values():
    """``free_coordinates`` is the complement of the fixed velocity indices, in order, and
    ``singularity_error`` returns (does not raise) the error whose value and threshold are
    the smallest singular value of the closure Jacobian's free columns and 1e-10 times the
    largest, computed here by NumPy from the Python closures' Jacobian."""
    clm = load_closed_loop_model(_ur5_fixed_loop_xml(), root_joint="free_flyer")
    data = clm.model.createData()
    core = CompiledClosedLoop.from_closed_loop_model(clm)
    q = pin.randomConfiguration(clm.model, -np.ones(13), np.ones(13))
    free = core.free_coordinates([0, 1, 2, 3, 4, 5, 9])
    assert free.tolist() == [6, 7, 8, 10, 11]
    exc = core.singularity_error(q, free)
    assert isinstance(exc, SingularityError) and "rank deficient" in str(exc)
    s = np.linalg.svd(closures.closure_jacobian(clm, data, q)[:, free], compute_uv=False)
    assert abs(exc.value - s[-1]) <= 1e-12 * s[0] and abs(exc.threshold - 1e-10 * s[0]) <= 1e-22
    with pytest.raises(InvalidInputError, match="fixed_dofs"):
        core.free_coordinates([12])


@pytest.mark.parametrize("strut_model", ["distributed", "lumped"])
def test_robot_pinocchio_forces_compiled_matches_python(robot, strut_model):
    """End to end (tool and base motions in): the batched compiled path against Python's."""
    from itd_pin import BodyState

    rng = np.random.default_rng(31)
    pairs = [random_motion_pair(robot, rng) for _ in range(20)]
    tool = BodyState.stack([t for t, _ in pairs])
    base = BodyState.stack([b for _, b in pairs])
    name = f"pinocchio_{strut_model}"
    got = robot.actuator_forces(tool, base, name, backend="compiled")
    ref = robot.actuator_forces(tool, base, name, backend="python")
    for field in ("total", "hand_wrench_base", "closure_forces"):
        assert _rel(getattr(ref, field), getattr(got, field)) <= REL, field
    one = robot.actuator_forces(pairs[3][0], pairs[3][1], name, backend="compiled")
    np.testing.assert_allclose(one.total, ref.total[3], rtol=REL, atol=0)
    # and the generic path (projection-polished state, dense solve) agrees to the solve's accuracy
    generic = robot.closed_loop_forces(*pairs[3], strut_model)
    assert _rel(generic.actuator, one.total) <= 1e-9


def test_itd_known_state_in_cpp_matches_python(robot):
    """src/itd2/itd_state.cpp's known state equals FastClosedLoopID.known_state (the
    quaternions up to sign: the same rotation)."""
    from itd_pin import BodyState
    from itd_pin.robots.itd2 import _fast
    from itd_pin.robots.itd2._pinocchio_fast import FastClosedLoopID
    from itd_pin.robots.itd2.kinematics import SINGULAR_STRUT_Z_RATIO

    fast = FastClosedLoopID(robot, "lumped")
    rng = np.random.default_rng(8)
    pairs = [random_motion_pair(robot, rng) for _ in range(10)]
    tool = BodyState.stack([t for t, _ in pairs])
    base = BodyState.stack([b for _, b in pairs])
    fast.forces_batch(tool, base, True)  # builds the layout
    n, nq, nv = len(pairs), fast.model.nq, fast.model.nv
    q, v, a, info = np.empty((n, nq)), np.empty((n, nv)), np.empty((n, nv)), np.empty((n, 3))
    failed = _fast._require().itd_known_states(
        robot._kernel_constants(True),
        tool.pose,
        tool.twist,
        tool.acceleration,
        base.pose,
        base.twist,
        base.acceleration,
        fast._layout,
        fast._universal,
        SINGULAR_STRUT_Z_RATIO,
        q,
        v,
        a,
        info,
    )
    assert failed == -1
    idx = robot.indices
    for k, (t, b) in enumerate(pairs):
        q_ref, v_ref, a_ref = fast.known_state(t, b)
        for block in (idx.base_q, idx.tool_q):
            quat, quat_ref = q[k, block][3:], q_ref[block][3:]
            assert np.abs(np.abs(quat @ quat_ref) - 1.0) < 1e-14
            np.testing.assert_allclose(q[k, block][:3], q_ref[block][:3], rtol=0, atol=1e-15)
        rest = np.r_[idx.slider_q, np.asarray(idx.strut_q).ravel()]
        np.testing.assert_allclose(q[k, rest], q_ref[rest], rtol=0, atol=1e-14)
        np.testing.assert_allclose(v[k], v_ref, rtol=0, atol=1e-14 * np.abs(v_ref).max())
        np.testing.assert_allclose(a[k], a_ref, rtol=0, atol=1e-14 * np.abs(a_ref).max())


def _known_states(robot, fast, pairs, layout, universal=None):
    """itd_known_states of ``pairs`` with ``layout`` (24: known rates; 42: closed-form rates)."""
    from itd_pin import BodyState
    from itd_pin.robots.itd2 import _fast
    from itd_pin.robots.itd2.kinematics import SINGULAR_STRUT_Z_RATIO

    tool = BodyState.stack([t for t, _ in pairs])
    base = BodyState.stack([b for _, b in pairs])
    n, nq, nv = len(pairs), fast.model.nq, fast.model.nv
    q, v, a, info = np.empty((n, nq)), np.empty((n, nv)), np.empty((n, nv)), np.empty((n, 3))
    failed = _fast._require().itd_known_states(
        robot._kernel_constants(True), tool.pose, tool.twist, tool.acceleration, base.pose,
        base.twist, base.acceleration, layout, fast._universal if universal is None else universal,
        SINGULAR_STRUT_Z_RATIO, q, v, a, info,
    )  # fmt: skip
    return failed, q, v, a, info


@pytest.mark.parametrize("strut_model", ["distributed", "lumped"])
def test_itd_closed_form_rates_equal_the_cores_completion(robot, strut_model):
    """The sliders' and universal joints' rates and accelerations in closed form
    (src/itd2/itd_state.cpp, the 42-entry layout) equal the generic core's completion from the
    closures (the same q), every entry, to 1e-12 of the largest."""
    from itd_pin.robots.itd2._pinocchio_fast import FastClosedLoopID

    fast = FastClosedLoopID(robot, strut_model)
    fast._compiled()
    rng = np.random.default_rng(41)
    pairs = [random_motion_pair(robot, rng) for _ in range(25)]
    failed, q, v, a, _ = _known_states(robot, fast, pairs, fast._layout_rates)
    assert failed == -1
    failed, q0, v0, a0, _ = _known_states(robot, fast, pairs, fast._layout)
    np.testing.assert_array_equal(q, q0)  # the configuration as before, bit for bit
    n, nv = len(pairs), fast.model.nv
    act, clo, hand = np.empty((n, 6)), np.empty((n, fast._core.n_constraints)), np.empty((n, 6))
    tau, res = np.empty((n, nv)), np.empty(n)
    assert fast._core.complete_and_solve_batch_into(
        q0, v0, a0, fast.free, fast.sliders, fast.base, act, clo, hand, tau, res, 1e-8
    ) == (-1, -1)  # fmt: skip
    for k in range(n):
        assert _rel(v0[k], v[k]) <= REL and _rel(a0[k], a[k]) <= REL, k


def test_itd_single_call_solver_equals_the_completed_path_and_reports_errors(robot):
    """Robot.actuator_forces for one sample (FastClosedLoopID.forces_one: one compiled call,
    _kernels.ItdForces) equals the path through the core's completion to 1e-12; a strut near
    its universal joint's gimbal lock is flagged (status 5) and left to that completion; the
    core's errors reach Python typed through the C entry; bad arguments are refused by name."""
    from itd_pin.robots.itd2 import _fast

    rng = np.random.default_rng(43)
    for strut_model in ("lumped", "distributed"):
        robot.actuator_forces(*random_motion_pair(robot, rng), f"pinocchio_{strut_model}")
        fast = robot._fast_id[strut_model]
        for _ in range(10):
            tool, base = random_motion_pair(robot, rng)
            got = fast.forces_one(tool, base, True)
            ref = fast._forces_one_completed(tool, base, True)
            for g, r in zip(got, ref, strict=True):
                assert g.shape == r.shape and _rel(r, g) <= REL
    # a universal joint whose first axis is the strut's direction: cos t2 = 0, status 5
    pairs = [random_motion_pair(robot, rng)]
    failed, q, *_ = _known_states(robot, fast, pairs, fast._layout_rates)
    # strut 2's direction (base axes): its tool joint from its slider joint (the pack's
    # guides, z0 and tool joints: _fast.pack_parameters)
    pack = robot._kernel_constants(True)
    tool_in_base = np.linalg.solve(pairs[0][1].pose, pairs[0][0].pose)
    anchor = tool_in_base[:3, :3] @ pack[24:27] + tool_in_base[:3, 3]
    d = anchor - np.r_[pack[4:6], pack[14] + q[0, robot.indices.slider_q[2]]]
    d /= np.linalg.norm(d)
    e2 = np.cross(d, [1.0, 0.0, 0.0])
    e2 /= np.linalg.norm(e2)
    universal = fast._universal.reshape(6, 3, 3).copy()
    universal[2] = np.column_stack([d, e2, np.cross(d, e2)])
    failed, *_, info = _known_states(robot, fast, pairs, fast._layout_rates, universal.ravel())
    assert failed == 0 and info[0, :2].tolist() == [_fast._RATES, 2] and abs(info[0, 2]) < 1e-6
    failed, *_, info = _known_states(robot, fast, pairs, fast._layout, universal.ravel())
    assert failed == -1  # the known state alone (24 entries) does not flag it
    # forces_one hands a flagged state to the completion (its results)
    tool, base = pairs[0]

    class Flagging:
        n_out = fast._itd_forces.n_out

        def forces_into(self, *args):
            args[-1][:] = (_fast._RATES, 2, 0.0)
            return 1

    fast.__dict__["_itd_forces"] = Flagging()
    try:
        got = fast.forces_one(tool, base, True)
    finally:
        del fast.__dict__["_itd_forces"]
    ref = fast._forces_one_completed(tool, base, True)
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_array_equal(g, r)
    # the core's own checks, through the C entry: a non-finite velocity is named
    solver = fast._single_solver()
    out, status = np.empty(solver.n_out), np.empty(3)
    args = [robot._kernel_constants(True), tool.pose, tool.twist, tool.acceleration, base.pose]
    bad = base.twist.copy()
    bad[0] = np.nan
    with pytest.raises(InvalidInputError, match=r"'v'.*NaN or inf"):
        solver.forces_into(*args, bad, base.acceleration, 1e-8, out, status)
    with pytest.raises(InvalidInputError, match="'out'"):
        solver.forces_into(*args, base.twist, base.acceleration, 1e-8, out[:-1], status)
    kernels = _fast._require()

    class NotACore:  # its c_entry is some other capsule, or no capsule at all
        def __init__(self, entry):
            self.entry = entry

        def c_entry(self):
            return self.entry

    for core in (object(), NotACore(pin_capsule()), NotACore(1.0)):
        with pytest.raises(InvalidInputError, match="'core'"):
            kernels.ItdForces(core, fast._layout_rates, fast._universal, 0.0,
                              fast.sliders, fast.base)  # fmt: skip
    with pytest.raises(InvalidInputError, match="'layout'"):
        kernels.ItdForces(fast._raw, fast._layout, fast._universal, 0.0,
                          fast.sliders, fast.base)  # fmt: skip


def pin_capsule():
    """A capsule that is not the core's entry."""
    import ctypes

    make = ctypes.pythonapi.PyCapsule_New
    make.restype, make.argtypes = (
        ctypes.py_object,
        [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p],
    )
    return make(ctypes.addressof(ctypes.c_int(0)), b"not.the.entry", None)


def test_robot_pinocchio_forces_compiled_errors_match_python(robot):
    """Outside the workspace or the stroke: the compiled path raises the Python path's errors."""
    from itd_pin import BodyState, StrokeLimitError, UnreachablePoseError

    p = robot.params
    far = p.tool_home_in_base.copy()
    far[0, 3] += 0.2
    rest = BodyState.at_rest(np.eye(4))
    for backend in ("compiled", "python"):
        with pytest.raises(UnreachablePoseError):
            robot.actuator_forces(BodyState.at_rest(far), rest, "pinocchio_lumped", backend=backend)
    low = p.tool_home_in_base.copy()
    low[2, 3] += p.stroke_min.min() - 0.02  # every slider below its stroke
    errors = []
    for backend in ("compiled", "python"):
        with pytest.raises(StrokeLimitError) as err:
            robot.actuator_forces(BodyState.at_rest(low), rest, "pinocchio_lumped", backend=backend)
        errors.append(err.value)
    assert errors[0].slider == errors[1].slider
    assert errors[0].position == pytest.approx(errors[1].position, rel=1e-12)
    # check_limits=False computes the forces there (same on both paths)
    got, ref = (
        robot.actuator_forces(
            BodyState.at_rest(low), rest, "pinocchio_lumped", check_limits=False, backend=b
        ).total
        for b in ("compiled", "python")
    )
    assert _rel(ref, got) <= REL


# ----------------------------------------------------------------- bad input
def test_a_missing_or_mismatched_extension_is_refused_by_name(robot, monkeypatch):
    """Each compiled module, the generic core and the ITD's kernels (its own module: the
    generic one has none of them), is refused with CompiledCoreError naming it when its
    import failed or it was built against another Pinocchio than the one loaded."""
    import sys
    import types

    from itd_pin import BodyState, compiled
    from itd_pin.compiled import extension
    from itd_pin.robots import itd2
    from itd_pin.robots.itd2 import _fast

    assert not [name for name in dir(compiled._core) if "closed_form" in name or "itd" in name]
    clm = robot.closed_loop("lumped")
    other = types.SimpleNamespace(pinocchio_version="0.0.0")
    for module, message in ((None, "is not built"), (other, "was built against Pinocchio 0.0.0")):
        monkeypatch.setattr(extension, "_core", module)
        with pytest.raises(compiled.CompiledCoreError, match=f"^itd_pin._core {message}"):
            CompiledClosedLoop(clm.model, clm.constraint_models)
    monkeypatch.undo()
    rest = BodyState.at_rest(robot.params.tool_home_in_base)
    base = BodyState.at_rest(np.eye(4))
    name = "itd_pin.robots.itd2._kernels"
    for module, message in ((None, "is not built"), (other, "was built against Pinocchio 0.0.0")):
        monkeypatch.setattr(_fast, "_KERNELS", None)
        monkeypatch.setitem(sys.modules, name, module)  # None: the import fails
        monkeypatch.delattr(itd2, "_kernels", raising=False)
        if module is not None:
            monkeypatch.setattr(itd2, "_kernels", module, raising=False)
        for model in ("closed_form", "pinocchio_lumped"):
            with pytest.raises(compiled.CompiledCoreError, match=f"^{name} {message}"):
                robot.actuator_forces(rest, base, model)
    monkeypatch.undo()
    assert robot.actuator_forces(rest, base).total.shape == (6,)


def test_unsupported_constraints_and_bad_arguments_are_refused(robot):
    clm = robot.closed_loop("lumped")
    cms = pin.StdVec_RigidConstraintModel()
    cms.append(
        pin.RigidConstraintModel(
            pin.ContactType.CONTACT_UNDEFINED,
            clm.model,
            1,
            pin.SE3.Identity(),
            0,
            pin.SE3.Identity(),
            pin.ReferenceFrame.LOCAL,
        )
    )
    with pytest.raises(InvalidInputError, match="CONTACT_3D"):
        CompiledClosedLoop(clm.model, cms)
    with pytest.raises(InvalidInputError, match=r"pin\.Model"):
        CompiledClosedLoop("not a model", clm.constraint_models)
    core = CompiledClosedLoop.from_closed_loop_model(clm)
    q = pin.neutral(clm.model)
    v = np.zeros(clm.model.nv)
    with pytest.raises(InvalidInputError, match="q"):
        core.inverse_dynamics(q[:-1], v, v, robot.indices.slider_v)
    bad = v.copy()
    bad[3] = np.nan
    with pytest.raises(InvalidInputError, match="non-finite"):
        core.inverse_dynamics(q, v, bad, robot.indices.slider_v)
    with pytest.raises(InvalidInputError, match="actuated_v"):
        core.inverse_dynamics(q, v, v, [0, 99])
    with pytest.raises(InvalidInputError, match="v"):
        core.inverse_dynamics_batch(q[None], v[None].repeat(2, 0), v[None], [0])
    with pytest.raises(InvalidInputError, match="integer"):
        core.inverse_dynamics(q, v, v, np.array([0.5, 1.0]))
    with pytest.raises(InvalidInputError, match="backend"):
        closed_loop_inverse_dynamics(clm, None, q, v, v, [0], backend="fortran")


# --------------------------------------------------------------------- plant
def _hand_motion(rng):
    """A tilted, moving and rotating base: several sines about a random centre pose."""
    from itd_pin.motion import MultiSine

    center = random_rigid(rng, translation=0.2, angle=0.5)
    return MultiSine(
        amplitudes=np.array([2e-3, 1e-3, 1.5e-3, 0.02, 0.03, 0.015]),
        frequencies=np.array([3.0, 5.0, 2.0, 4.0, 1.5, 6.0]),
        phases=rng.uniform(0, 2 * np.pi, 6),
        center=center,
    )


def test_vectorised_base_motion_matches_the_pointwise_one():
    from itd_pin.motion import tremor

    rng = np.random.default_rng(7)
    first = _hand_motion(rng)
    motion = first + tremor(center=first.center)
    times = np.linspace(0.0, 0.7, 15)
    batch = motion.states(times)
    for k, t in enumerate(times):
        one = motion.state(t)
        np.testing.assert_allclose(batch.pose[k], one.pose, rtol=0, atol=1e-15)
        np.testing.assert_allclose(batch.twist[k], one.twist, rtol=0, atol=1e-14)
        np.testing.assert_allclose(batch.acceleration[k], one.acceleration, rtol=0, atol=1e-12)


@pytest.mark.parametrize("strut_model", ["distributed", "lumped"])
def test_plant_matches_python(robot, strut_model):
    """RK4 + projection in C++ against the Python plant, step by step and N steps per call."""
    from itd_pin import BodyState
    from itd_pin.simulation.plant import Friction, Plant, PlantConfig

    rng = np.random.default_rng(99)
    motion = _hand_motion(rng)
    friction = Friction() if strut_model == "distributed" else None
    plants = {
        b: Plant(
            robot,
            PlantConfig(chain_options={"strut_model": strut_model}, friction=friction, backend=b),
        )
        for b in ("python", "compiled")
    }
    base0 = motion.state(0.0)
    tool = BodyState(base0.pose @ robot.params.tool_home_in_base, base0.twist, np.zeros(6))
    q0, v0 = plants["python"].initial_state(tool, base0)
    forces = rng.normal(size=6) * 3.0
    h = plants["python"].config.step
    q, v = q0, v0
    traj = []
    for k in range(12):
        q, v, res = plants["python"].step(q, v, k * h, forces, motion)
        traj.append((q, v, res))
    # one step per call
    qc, vc = q0, v0
    for k in range(12):
        qc, vc, resc = plants["compiled"].step(qc, vc, k * h, forces, motion)
        assert _rel(traj[k][0], qc) <= REL and _rel(traj[k][1], vc) <= REL, k
        assert resc <= 1e-12
    # twelve steps in one call
    qn, vn, _ = plants["compiled"].advance(q0, v0, 0.0, forces, motion, 12)
    assert _rel(q, qn) <= REL and _rel(v, vn) <= REL
    assert np.abs(v - v0).max() > 1e-4  # it moved


def test_simulate_with_the_compiled_plant_matches_python(robot):
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    rng = np.random.default_rng(5)
    motion = _hand_motion(rng)
    from itd_pin.motion import StaticPose

    tool = StaticPose(motion.center @ robot.params.tool_home_in_base)
    out = {
        b: simulate(robot, motion, tool, duration=0.01, plant=PlantConfig(backend=b))
        for b in ("python", "compiled")
    }
    for name in ("tool_in_world", "slider_q", "slider_qd", "force"):
        assert _rel(getattr(out["python"], name), getattr(out["compiled"], name)) <= 1e-11, name


# ------------------------------------------------- every joint type of Pinocchio's collection
def _joint(name: str):
    axis = np.array([0.3, 0.4, 0.866]) / np.linalg.norm([0.3, 0.4, 0.866])
    if name == "Composite":
        j = pin.JointModelComposite()
        j.addJoint(pin.JointModelRX())
        j.addJoint(pin.JointModelPY(), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05])))
        return j
    return {
        "RevoluteUnaligned": lambda: pin.JointModelRevoluteUnaligned(axis),
        "PrismaticUnaligned": lambda: pin.JointModelPrismaticUnaligned(axis),
        "HelicalUnaligned": lambda: pin.JointModelHelicalUnaligned(axis, 0.05),
        "HX": lambda: pin.JointModelHX(0.05),
        "Universal": lambda: pin.JointModelUniversal(np.array([1.0, 0, 0]), np.array([0, 1.0, 0])),
        "Ellipsoid": lambda: pin.JointModelEllipsoid(0.01, 0.02, 0.03),
    }.get(name, lambda: getattr(pin, f"JointModel{name}")())()


JOINTS = ("RX", "PY", "RUBZ", "RevoluteUnaligned", "PrismaticUnaligned", "HelicalUnaligned",
          "HX", "Spherical", "SphericalZYX", "Planar", "Translation", "FreeFlyer", "Universal",
          "Ellipsoid", "Composite")  # fmt: skip


def _loop_with(joint, rng):
    """Branch A: ``joint`` then an actuated RY; branch B: passive PX-PY-PZ (a Cartesian
    stage, so the passive Jacobian is regular everywhere); one spherical loop between
    their tips, closed at a random configuration ``q0``."""
    from itd_pin.model.loader import ClosedLoopModel, LoopClosure

    m = pin.Model()

    def body(parent, jm, offset, name):
        jid = m.addJoint(parent, jm, pin.SE3(np.eye(3), np.asarray(offset, float)), name)
        inertia = pin.Inertia(1 + rng.random(), rng.uniform(-0.05, 0.05, 3),
                              np.diag(0.01 + 0.01 * rng.random(3)))  # fmt: skip
        m.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        return jid

    a2 = body(body(0, joint, [0, 0, 0.1], "test"), pin.JointModelRY(), [0, 0, 0.3], "a2")
    b = 0
    for i, (jm, off) in enumerate(((pin.JointModelPX(), [0.3, 0, 0]),
                                   (pin.JointModelPY(), [0, 0, 0.2]),
                                   (pin.JointModelPZ(), [0, 0, 0.2]))):  # fmt: skip
        b = body(b, jm, off, f"b{i}")
    q0 = pin.integrate(m, pin.neutral(m), 0.2 * rng.normal(size=m.nv))
    d = m.createData()
    pin.forwardKinematics(m, d, q0)
    an2 = pin.SE3(np.eye(3), np.array([0.1, 0.1, 0.1]))
    an1 = pin.SE3(np.eye(3), d.oMi[a2].actInv(d.oMi[b].act(an2.translation)))
    f1 = m.addFrame(pin.Frame("anchor1", a2, an1, pin.FrameType.OP_FRAME))
    f2 = m.addFrame(pin.Frame("anchor2", b, an2, pin.FrameType.OP_FRAME))
    clm = ClosedLoopModel(m, [LoopClosure("loop", "spherical", "a2", "b2", an1, an2, f1, f2)], "")
    return clm, np.arange(m.nv - 3), q0


@pytest.mark.parametrize("name", JOINTS)
def test_every_joint_type_matches_python(name):
    """The core takes the model as Pinocchio serialises it, so every joint type of the
    default collection (quaternion, composite and unbounded ones included) works: its
    closures and closed-loop ID equal the Python reference's to 1e-12."""
    rng = np.random.default_rng(JOINTS.index(name))
    clm, actuated, q0 = _loop_with(_joint(name), rng)
    data = clm.model.createData()
    core = CompiledClosedLoop(clm.model, clm.constraint_models)
    for _ in range(3):
        dv = np.zeros(clm.model.nv)
        dv[actuated] = 0.01 * rng.normal(size=actuated.size)
        q = closures.project_configuration(
            clm, data, pin.integrate(clm.model, q0, dv), fixed_dofs=actuated
        )
        v = closures.complete_velocity(clm, data, q, rng.normal(size=clm.model.nv),
                                       fixed_dofs=actuated)  # fmt: skip
        a = closures.complete_acceleration(clm, data, q, v, rng.normal(size=clm.model.nv),
                                           fixed_dofs=actuated)  # fmt: skip
        ref = closed_loop_inverse_dynamics(clm, data, q, v, a, actuated, backend="python")
        _assert_same_forces(ref, core.inverse_dynamics(q, v, a, actuated, None))
        assert (
            np.abs(core.closure_residual(q) - closures.closure_residual(clm, data, q)).max() < 1e-14
        )
        assert _rel(closures.closure_drift(clm, data, q, v), core.closure_drift(q, v)) <= REL


def test_results_built_without_init_are_the_dataclasses_own(robot):
    """The single calls build their frozen results without the dataclass's __init__
    (compiled.closed_loop._forces, ActuatorForces._pinocchio: issue 24): the same type, every
    field and no other, still frozen, components a new empty dict each time."""
    import dataclasses

    from itd_pin.compiled.closed_loop import _forces
    from itd_pin.numerics.force_system import ClosedLoopForces
    from itd_pin.robots.itd2.inverse import ActuatorForces

    x = [np.zeros(k) for k in (6, 18, 6, 30)]
    fast, ref = _forces(*x, 0.5), ClosedLoopForces(*x, 0.5)
    fast2 = ActuatorForces._pinocchio("pinocchio_lumped", x[0], x[2], x[1])
    ref2 = ActuatorForces("pinocchio_lumped", x[0], {}, x[2], x[1])
    for f, r, cls in ((fast, ref, ClosedLoopForces), (fast2, ref2, ActuatorForces)):
        assert type(f) is cls and set(vars(f)) == {g.name for g in dataclasses.fields(cls)}
        for g in dataclasses.fields(cls):
            got, want = getattr(f, g.name), getattr(r, g.name)
            assert got is want or (isinstance(want, dict) and got == want), g.name
        with pytest.raises(dataclasses.FrozenInstanceError):
            f.model = "x"
    again = ActuatorForces._pinocchio("pinocchio_lumped", x[0], x[2], x[1])
    assert again.components is not fast2.components
