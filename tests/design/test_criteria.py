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
from itd_pin.design._workspace import (
    inverse_condition,
    moving_mass,
    reduced_jacobian,
    workspace_poses,
)
from itd_pin.design.criteria import Target
from itd_pin.design.families import itd_params
from itd_pin.exceptions import ConvergenceError, InvalidInputError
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
    assert abs(moving_mass(member.chain) - expected) < 1e-12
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


@pytest.mark.parametrize("name", ["itd-hexapod", "gough-stewart", "delta"])
def test_envelope_spans_every_frame_at_every_sample(name):
    """The envelope's diameter and length are those of every frame of the model, placed by
    Pinocchio's own forward kinematics at each workspace sample (the chain's IK), bit for
    bit (the compiled batch the criterion uses: a sample left out fails it)."""
    import pinocchio as pin

    fam = design.family(name)
    member = fam.member(fam.default())
    chain = member.chain
    pos = []
    for pose in workspace_poses(member, Target()):
        pin.framesForwardKinematics(chain.model, chain.data, chain.inverse_kinematics(pose))
        pos.extend(f.translation.copy() for f in chain.data.oMf)
    pos = np.array(pos)
    ev = design.evaluate(fam, fam.default(), Target(load_duration_s=0.1))
    assert ev.criteria["envelope_m"] == 2.0 * np.hypot(pos[:, 0], pos[:, 1]).max()
    assert ev.details["envelope_length_m"] == pos[:, 2].max() - pos[:, 2].min()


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
        ({"activity": "resting"}, "activity"),
        ({"delay_s": -1e-3}, "delay_s"),
        ({"sensing": "consumer-imu"}, "sensing"),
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


# ------------------------------------------------------------------ the loop
ATTENUATION_TOL_DB = 0.5
"""[dB] the issue's bound between the linear prediction and the time-domain simulation."""


def _tip_error(result, member, settle):
    keep = result.time >= settle - 1e-9
    tip = member.tip_in_tool
    real, wanted = result.tool_in_world[keep], result.tool_desired[keep]
    err = (real[:, :3, :3] @ tip + real[:, :3, 3]) - (wanted[:, :3, :3] @ tip + wanted[:, :3, 3])
    return result.time[keep], err


@pytest.mark.slow
@pytest.mark.parametrize("name", ["gough-stewart", "itd-hexapod"])
def test_attenuation_and_residual_match_a_time_domain_simulation(name):
    """(1) The band's tremor tones on the handle's x alone, weighted by the tremor's shape,
    simulated over 2 s after settling (every tone whole periods) with the design's own
    controller model (the chain's closed-loop ID; the ITD II's closed forms): the tip's error
    RMS against the handle's gives the x-axis attenuation; (2) Gough–Stewart: the whole
    design load on x, y, z: the simulated tip error RMS against the criterion's broadband
    residual, evaluated on the same window from the same tones (the drift's are not whole
    periods there). Both within 0.5 dB."""
    from itd_pin import motion
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.design import _response
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    fam = design.family(name)
    member = fam.member(fam.default())
    target = Target()
    ev = design.evaluate(fam, fam.default(), target)
    f, w = _response.band_frequencies(target.band_hz)
    amp = np.zeros((f.size, 6))
    amp[:, 0] = np.sqrt(2 * w / w.sum()) * 1e-4  # 0.1 mm RMS in all
    phases = np.zeros((f.size, 6))
    phases[:, 0] = np.random.default_rng(0).uniform(0, 2 * np.pi, f.size)
    settle, window = 0.3, 2.0

    def run(base):
        res = simulate(
            member.loop_robot, base, motion.StaticPose(member.chain.workspace.home),
            target.controller(), Sensors(BaseSensor(delay=target.delay_s)),
            PlantConfig(step=target.sample_time_s), duration=settle + window,
            settle=settle, progress=False,
        )  # fmt: skip
        t, err = _tip_error(res, member, settle)
        return t[:-1], err[:-1]  # [settle, settle + window): whole periods of 0.5 Hz

    _, err = run(motion.MultiSine(amp, np.tile(f[:, None], (1, 6)), phases))
    simulated_db = -20 * np.log10(np.sqrt((err**2).sum(axis=1).mean()) / 1e-4)
    assert abs(simulated_db - ev.details["attenuation_per_axis_db"][0]) < ATTENUATION_TOL_DB
    if name != "gough-stewart":
        return
    load = target.load()
    t, err = run(load.motion)
    fr = _response.response(member, target.controller(), f_all := np.unique(
        load.motion.frequencies[:, :3]), target.delay_s)  # fmt: skip
    transfer = _response.tip_transfer(fr, np.zeros(3))
    lin = np.zeros((t.size, 3))
    m = load.motion
    for k in range(m.amplitudes.shape[0]):
        for j in range(3):
            g = transfer[np.searchsorted(f_all, m.frequencies[k, j]), :, j]
            phasor = m.amplitudes[k, j] * np.exp(1j * (m.phases[k, j] - np.pi / 2))
            lin += (g[None] * phasor * np.exp(2j * np.pi * m.frequencies[k, j] * t)[:, None]).real
    rms_sim = np.sqrt((err**2).sum(axis=1).mean())
    rms_lin = np.sqrt((lin**2).sum(axis=1).mean())
    assert abs(20 * np.log10(rms_sim / rms_lin)) < ATTENUATION_TOL_DB
    # the criterion is the same tones' long-time RMS
    assert abs(20 * np.log10(ev.criteria["broadband_rms_m"] / rms_lin)) < ATTENUATION_TOL_DB


def test_tip_transfer_is_the_robots_own_drill_tip_point():
    """The ITD II's linearisation carries its drill tip as an output point of its own: the
    lever-arm map ``δp - [r]x δθ`` from the tool's transfer reproduces it."""
    from itd_pin.analysis import frequency_response
    from itd_pin.design import _response

    robot = Robot.itd2()
    home = robot.params.tool_home_in_base
    fr = frequency_response(robot, home, None, [6.5, 9.0, 11.5])
    r = home[:3, :3] @ np.array([0.0, 0.0, robot.params.drill_length])
    mine = _response.tip_transfer(fr, r)
    theirs = fr.matrix("drill_tip")[:, :3, :3]
    assert np.abs(mine - theirs).max() < 1e-12 * np.abs(theirs).max()


def test_attenuation_weights_the_band_by_the_tremor_shape():
    """A transfer of 0.1 on one axis and 0.01 on the others, constant over the band:
    20 dB on that axis (the worst), 40 dB on the others, and the isotropic mean of powers."""
    from itd_pin.design import _response

    f, w = _response.band_frequencies((6.0, 12.0))
    assert f[0] == 6.5 and f[-1] == 11.5 and np.argmax(w) == 5  # 9 Hz
    transfer = np.zeros((f.size, 3, 3), dtype=complex)
    transfer[:, 0, 0], transfer[:, 1, 1], transfer[:, 2, 2] = 0.1j, 0.01, 0.01
    att, worst, per_axis = _response.attenuation(transfer, w)
    assert np.allclose(per_axis, [20.0, 40.0, 40.0], atol=1e-12) and abs(worst - 20.0) < 1e-12
    assert abs(att + 10 * np.log10((0.01 + 2e-4) / 3)) < 1e-12
    # the tremor's shape weighs the tones: 0.1 at 9 Hz alone (weight 1 of a sum of 6
    # for sin^2 at 6.5 ... 11.5 Hz) is 20 + 10 log10(6) dB, not 20 + 10 log10(11)
    transfer[:, 0, 0] = np.where(f == 9.0, 0.1, 0.0)
    assert abs(w.sum() - 6.0) < 1e-12
    assert abs(_response.attenuation(transfer, w)[2][0] - (20 + 10 * np.log10(6.0))) < 1e-12


def test_attenuation_target_is_a_constraint_and_an_unstable_servo_is_refused():
    fam = design.family("gough-stewart")
    ev = design.evaluate(fam, fam.default(), Target(attenuation_db=30.0))
    assert abs(ev.constraints["attenuation_db"] - (30.0 - ev.criteria["attenuation_db"])) < 1e-12
    assert not ev.constraints_met and ev.constraints["stable_loop"] == 0.0
    with pytest.raises(InvalidInputError, match="Ω·T = 3") as err:
        Target(omega_rad_s=3000.0)  # the sampled PD servo's bound, Ω T < 1
    assert err.value.argument == "omega_rad_s"


# ------------------------------------------------------------------ the load's peaks
FORCE_RTOL = 1e-9
"""Both paths close the loops to 1e-12 and solve the forces to a relative residual of 1e-8
of the tree torques (far below it in practice): the forces agree far inside 1e-9."""


@pytest.mark.parametrize("name", ["itd-hexapod", "delta"])
def test_peaks_over_the_load_are_per_sample_inverse_dynamics(name):
    """The batched path (compiled projection and solve) against the generic per-sample path:
    ``ClosedChain.tool_state`` (closed-loop IK, completion) then ``inverse_dynamics``, at
    every sample of a 0.2 s load; the criteria are the per-sample maxima."""
    from itd_pin.state import BodyState

    fam = design.family(name)
    chain = fam.robot(fam.default())
    target = Target(load_duration_s=0.2)
    load = target.load()
    states = load.motion.states(load.times)
    tool = BodyState(chain.workspace.home, np.zeros(6), np.zeros(6))
    forces, speeds = [], []
    for k in range(load.times.size):
        base = BodyState(states.pose[k], states.twist[k], states.acceleration[k])
        q, v, a = chain.tool_state(tool, base)
        forces.append(chain.inverse_dynamics(q, v, a).actuator)
        speeds.append(v[chain.actuated_v])
    forces, speeds = np.abs(forces), np.abs(speeds)
    ev = design.evaluate(fam, fam.default(), target)
    peak_f, peak_v = ev.details["peak_force_per_actuator"], ev.details["peak_speed_per_actuator"]
    assert np.allclose(peak_f, forces.max(axis=0), rtol=FORCE_RTOL, atol=0)
    assert np.allclose(peak_v, speeds.max(axis=0), rtol=FORCE_RTOL, atol=0)
    assert abs(ev.criteria["peak_force_N"] - forces.max()) <= FORCE_RTOL * forces.max()
    assert abs(ev.criteria["peak_speed_m_s"] - speeds.max()) <= FORCE_RTOL * speeds.max()


def test_the_deltas_tool_rotation_rates_solved_are_zero_and_change_no_force():
    """The Delta commands no rotation: the load's completion solves the tool joint's angular
    rates with the passive ones (a square system) instead of holding them at zero (an
    overdetermined one); they come out zero to rounding and the rates and forces equal the
    held completion's to rounding."""
    from itd_pin.compiled.closed_loop import CompiledClosedLoop
    from itd_pin.design._load_forces import ID_TOL, load_forces, tool_joint

    chain = design.family("delta").robot(design.family("delta").default())
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    got = load_forces(chain, Target(load_duration_s=0.4).load())
    j = chain.model.joints[tool_joint(chain)]
    spin = got.v[:, j.idx_v + 3 : j.idx_v + 6], got.a[:, j.idx_v + 3 : j.idx_v + 6]
    assert np.abs(spin[0]).max() <= 1e-15 and np.abs(spin[1]).max() <= 1e-13
    n = len(got.q)
    v, a = got.v.copy(), got.a.copy()
    held = np.r_[chain.root_v, np.arange(j.idx_v, j.idx_v + 6)].astype(np.int64)
    passive = core.free_coordinates(held)
    v[:, passive], a[:, passive] = 0.0, 0.0
    v[:, j.idx_v + 3 : j.idx_v + 6], a[:, j.idx_v + 3 : j.idx_v + 6] = 0.0, 0.0
    out = [np.empty((n, k)) for k in (chain.n_actuated, core.n_constraints, 6, chain.nv)]
    res = np.empty(n)
    status = core.complete_and_solve_batch_into(
        got.q, v, a, passive, chain.actuated_v.astype(np.int64),
        chain.root_v.astype(np.int64), *out, res, ID_TOL,
    )  # fmt: skip
    assert status == (-1, -1)
    assert np.abs(v - got.v).max() <= 1e-14 * np.abs(got.v).max()
    assert np.abs(a - got.a).max() <= 1e-13 * np.abs(got.a).max()
    assert np.abs(out[0] - got.force).max() <= 1e-13 * np.abs(got.force).max()


@pytest.mark.parametrize("name", ["itd-hexapod", "gough-stewart", "delta"])
def test_the_loads_chord_steps_close_the_gauss_newton_configurations(name):
    """The load's configurations in one compiled call (chord steps with the last factorised
    Jacobian, ``src/design_load.cpp``) against the Gauss-Newton of every sample in Python:
    each closed to the tolerance, the same configurations to it, the same forces to 1e-9."""
    from itd_pin.compiled.closed_loop import CompiledClosedLoop
    from itd_pin.design._load_forces import PROJECT_TOL, load_forces

    chain = design.family(name).robot(design.family(name).default())
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    assert core.has_project_sequence  # the extension built with it
    load = Target(load_duration_s=0.4).load()
    fast, slow = load_forces(chain, load), load_forces(chain, load, compiled=False)
    assert max(np.abs(core.closure_residual(q)).max() for q in fast.q) <= PROJECT_TOL
    assert np.abs(fast.q - slow.q).max() <= 1e-10
    assert np.abs(fast.force - slow.force).max() <= FORCE_RTOL * np.abs(slow.force).max()
    assert np.abs(fast.speed - slow.speed).max() <= FORCE_RTOL * np.abs(slow.speed).max()


def test_project_sequence_checks_its_arguments_and_names_the_sample_not_closed():
    """A wrong shape is refused by name; a held coordinate out of reach stops the sequence
    at its sample (the rows before it written)."""
    from itd_pin.compiled.closed_loop import CompiledClosedLoop
    from itd_pin.design._load_forces import _EXTRAPOLATION, _free_q, tool_joint

    chain = design.family("delta").robot(design.family("delta").default())
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    joint = chain.model.joints[tool_joint(chain)]
    known = np.r_[chain.root_v, np.arange(joint.idx_v, joint.idx_v + 6)].astype(np.int64)
    free = core.free_coordinates(known)
    held = np.arange(joint.idx_q, joint.idx_q + 7, dtype=np.int64)  # the tool's pose
    values = np.tile(chain.q_reference[held], (4, 1))
    values[2:, 2] -= 0.5  # half a metre down, past the 0.22 m rods: out of reach from sample 2
    weights = np.zeros((2, 2))
    weights[0, :1], weights[1, :2] = _EXTRAPOLATION[1], _EXTRAPOLATION[2]
    q = np.zeros((4, chain.nq))
    args = (chain.q_reference, values, held, free, _free_q(chain.model, free), weights, 1e-12, 50)
    assert core.project_sequence(*args, q) == 2
    assert np.allclose(q[:2], chain.q_reference, atol=1e-12) and not q[2:].any()
    with pytest.raises(InvalidInputError, match="q_out"):
        core.project_sequence(*args, np.zeros((3, chain.nq)))
    # free_q must be free's own q indices, none of them held; tol positive and finite
    free_q = _free_q(chain.model, free)
    for bad in (free_q[::-1], np.r_[held[:1], free_q[1:]]):
        with pytest.raises(InvalidInputError, match="free_q"):
            core.project_sequence(*args[:4], bad.astype(np.int64), *args[5:], q)
    for tol in (0.0, -1e-12, np.nan, np.inf):
        with pytest.raises(InvalidInputError, match="tol"):
            core.project_sequence(*args[:6], tol, 50, q)


def test_the_batched_solves_equal_the_row_by_row_ones_to_rounding():
    """The evaluation's batched linear algebra against the row-by-row calls it replaces:
    the multi-column closure solve, the controller linearisation's rate rows at one pose,
    the workspace samples' reduced Jacobians and their conditioning (1e-12 relative)."""
    from itd_pin.design._workspace import inverse_conditions, reduced_jacobians
    from itd_pin.model import closures
    from itd_pin.state import BodyState

    fam = design.family("gough-stewart")
    member = fam.member(fam.default())
    chain = member.chain
    q0 = chain.q_reference
    jac = chain._closure_jacobian(q0)
    jf, rhs = jac[:, chain.passive_v], jac[:, chain.actuated_v]
    cols = np.stack([closures._solve(jf, rhs[:, k]) for k in range(rhs.shape[1])], axis=1)
    assert np.abs(closures._solve_columns(jf, rhs) - cols).max() <= 1e-12 * np.abs(cols).max()
    # rate rows: twists and accelerations of the base at rest, the tool held at home
    n = 6
    rates = np.zeros((n, 6))
    rates[np.arange(n), np.arange(n)] = 1e-2
    home = np.repeat(chain.workspace.home[None], 2 * n, axis=0)
    tool = BodyState(home, np.zeros((2 * n, 6)), np.zeros((2 * n, 6)))
    still = np.zeros((n, 6))
    eye = np.repeat(np.eye(4)[None], 2 * n, axis=0)
    base = BodyState(eye, np.vstack([rates, still]), np.vstack([still, rates]))
    qs, vs, accs = chain.tool_states(tool, base)
    system, free = chain._tool_system(qs[0])
    v, a = chain._tool_motions_at(qs[0], system, free, tool, base)
    assert np.abs(v - vs).max() <= 1e-12 * np.abs(vs).max()
    assert np.abs(a - accs).max() <= 1e-12 * np.abs(accs).max()
    # the workspace samples
    qs = [chain.inverse_kinematics(pose) for pose in workspace_poses(member, Target())]
    one = np.array([reduced_jacobian(chain, q, member.length_scale_m) for q in qs])
    many = reduced_jacobians(chain, np.array(qs), member.length_scale_m)
    assert np.abs(many - one).max() <= 1e-12 * np.abs(one).max()
    conds = np.array([inverse_condition(j) for j in one])
    assert np.abs(inverse_conditions(many) - conds).max() <= 1e-12


def test_the_loads_projection_is_the_cores_project_bit_for_bit():
    """``CompiledClosedLoop.project_free`` (the load's per-sample projection, its free set
    computed once) is :meth:`project` on the same coordinates, bit for bit, and says when it
    did not converge."""
    from itd_pin.compiled.closed_loop import CompiledClosedLoop
    from itd_pin.design._load_forces import tool_joint

    chain = design.family("delta").robot(design.family("delta").default())
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    joint = chain.model.joints[tool_joint(chain)]
    known = np.r_[chain.root_v, np.arange(joint.idx_v, joint.idx_v + 6)].astype(np.int64)
    free = core.free_coordinates(known)
    guess = chain.q_reference.copy()
    guess[joint.idx_q : joint.idx_q + 3] += [3e-4, -2e-4, 1e-4]  # the tool moved: open
    q, ok = core.project_free(guess.copy(), free, 1e-12, 50)
    assert ok and np.array_equal(q, core.project(guess, known, 1e-12, 50))
    assert np.abs(core.closure_residual(q)).max() <= 1e-12
    assert np.array_equal(q[joint.idx_q : joint.idx_q + 7], guess[joint.idx_q : joint.idx_q + 7])
    assert not core.project_free(guess.copy(), free, 1e-12, 0)[1]  # no iteration: still open


def test_force_and_speed_limits_are_constraints():
    """The ITD II's sliders hold the tool against gravity: 1.75 kg on six sliders, about
    2.9 N each, far below their 40 N; a 1 N limit is violated by the peak less 1 N."""
    fam = design.family("itd-hexapod")
    ev = design.evaluate(fam, fam.default(), Target(load_duration_s=0.2))
    assert ev.constraints["peak_force_N"] == 0.0 and ev.constraints["peak_speed_m_s"] == 0.0
    assert 1.748 * 9.81 / 6 < ev.criteria["peak_force_N"] < 40.0
    tight = design.evaluate(
        fam, fam.default(), Target(load_duration_s=0.2, max_force_N=1.0, max_speed_m_s=1e-3)
    )
    assert abs(tight.constraints["peak_force_N"] - (ev.criteria["peak_force_N"] - 1.0)) < 1e-12
    assert abs(tight.constraints["peak_speed_m_s"] - (ev.criteria["peak_speed_m_s"] - 1e-3)) < 1e-12


# ------------------------------------------------------------------ side load
def _static_actuator_forces(member):
    """An independent static equilibrium at home: the tree's generalized gravity and a tip
    force ``F`` balanced by actuator forces, closure forces and the hand's wrench,
    ``g(q) - J_tip^T F = S_a^T τ_a + J_c^T λ + S_r^T w`` (Pinocchio frame Jacobians, least
    squares: redundant closure rows). Returns ``F -> τ_a`` and the residual's bound."""
    import pinocchio as pin

    from itd_pin.model import closures

    chain = member.chain
    model, data = chain.model, chain.model.createData()
    q = chain.inverse_kinematics(chain.workspace.home)
    jc = closures.closure_jacobian(chain.clm, chain.data, q)
    gravity = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    j6 = pin.getFrameJacobian(model, data, chain.tool_frame, pin.LOCAL_WORLD_ALIGNED)
    r = chain.workspace.home[:3, :3] @ member.tip_in_tool
    j_tip = j6[:3] - pin.skew(r) @ j6[3:]
    select = np.eye(model.nv)
    system = np.hstack([select[chain.actuated_v].T, jc.T, select[chain.root_v].T])
    n_a = chain.n_actuated

    def forces(force):
        rhs = gravity - j_tip.T @ force
        sol = np.linalg.lstsq(system, rhs, rcond=None)[0]
        assert np.abs(system @ sol - rhs).max() < 1e-12 * max(1.0, np.abs(rhs).max())
        return sol[:n_a]

    return forces


@pytest.mark.parametrize("name", ["itd-hexapod", "gough-stewart", "delta"])
def test_side_load_is_held_at_the_limit_and_not_beyond(name):
    """At the found load in its weakest direction the binding actuator is at its limit (to
    1e-9 relative) and none beyond; 1e-6 more exceeds it; and a brute-force sweep of 3600
    side directions through the static equilibrium finds no weaker one (the disc inscribed
    in the polytope; the sweep's step costs at most 1 - cos(0.05°) = 4e-7 relative)."""
    fam = design.family(name)
    member = fam.member(fam.default())
    ev = design.evaluate(fam, fam.default(), Target(load_duration_s=0.1))
    load, direction = ev.criteria["side_load_N"], np.array(ev.details["side_load_direction"])
    limit = member.chain.limits.force
    forces = _static_actuator_forces(member)
    axis = member.chain.workspace.home[:3, :3][:, 2]
    assert abs(direction @ axis) < 1e-12 and abs(np.linalg.norm(direction) - 1) < 1e-12
    at = np.abs(forces(load * direction))
    assert np.all(at <= limit * (1 + 1e-9)) and np.any(at >= limit * (1 - 1e-9))
    assert np.any(np.abs(forces(load * (1 + 1e-6) * direction)) > limit)
    # brute force: the largest scale held along each side direction, by the equilibrium
    hold = forces(np.zeros(3))
    basis = np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, :2]
    sens = np.column_stack([forces(e) - hold for e in basis.T])  # linear in F
    phi = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
    rates = sens @ np.vstack([np.cos(phi), np.sin(phi)])  # (n_a, 3600)
    with np.errstate(divide="ignore"):
        scale = np.where(
            rates > 0,
            (limit[:, None] - hold[:, None]) / rates,
            np.where(rates < 0, (-limit[:, None] - hold[:, None]) / rates, np.inf),
        )
    brute = scale.min(axis=0).min()  # fmt: skip
    assert load <= brute * (1 + 1e-12) and load >= brute * (1 - 4e-7)


def test_side_load_target_is_a_constraint():
    fam = design.family("gough-stewart")
    ev = design.evaluate(fam, fam.default(), Target(load_duration_s=0.1, side_load_N=50.0))
    assert abs(ev.constraints["side_load_N"] - (50.0 - ev.criteria["side_load_N"])) < 1e-12
    assert (
        design.evaluate(fam, fam.default(), Target(load_duration_s=0.1)).constraints["side_load_N"]
        == 0.0
    )  # 0.25 N, Micron's, is held


# ------------------------------------------------------------------ clearances
N_POINTS = 201
"""Points sampled along each strut's axis for the brute-force distance: the sampled minimum
exceeds the true one by at most half of each segment's point spacing (the nearest samples
to the closest points), and never falls below it."""


@pytest.mark.parametrize("name", ["itd-hexapod", "gough-stewart", "delta"])
def test_clearances_match_a_brute_force_sampled_distance(name):
    """Over every workspace sample: the strut–strut clearance from coal's capsules against
    the smallest distance between points sampled along the capsules' axes (less both
    radii), over the same pairs; the strut–housing clearance against the sampled points'
    largest distance from the handle's axis."""
    from itd_pin.design._clearance import clearances, segments, strut_geometry

    fam = design.family(name)
    member = fam.member(fam.default())
    chain = member.chain
    geometry = strut_geometry(member)
    pairs = [(p.first, p.second) for p in geometry.model.collisionPairs]
    # every pair but those joined: a Gough–Stewart leg's two parts (6 of 66), a Delta
    # arm with its two forearm rods (6 of 36); the ITD II's six struts share no joint
    assert len(pairs) == {"itd-hexapod": 15, "gough-stewart": 60, "delta": 30}[name]
    s = np.linspace(0.0, 1.0, N_POINTS)
    brute_min, coal_min = np.inf, np.inf
    for pose in workspace_poses(member, Target()):
        q = chain.inverse_kinematics(pose)
        ends = segments(geometry, chain, q)
        pts = ends[:, :1] + s[None, :, None] * (ends[:, 1:] - ends[:, :1])  # (n, N, 3)
        spacing = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1) / (N_POINTS - 1)
        strut, housing = clearances(geometry, member, q)
        brute = min(
            np.linalg.norm(pts[i][:, None] - pts[j][None], axis=2).min()
            - geometry.radii[i] - geometry.radii[j]
            for i, j in pairs
        )  # fmt: skip
        bound = spacing.max()
        assert strut - 1e-12 <= brute <= strut + bound
        if member.housing_radius_m is not None:
            radial = np.hypot(pts[..., 0], pts[..., 1]).max(axis=1)
            sampled = (member.housing_radius_m - radial - geometry.radii).min()
            assert abs(sampled - housing) < 1e-12
            brute = min(brute, sampled)
        brute_min, coal_min = min(brute_min, brute), min(coal_min, min(strut, housing))
    ev = design.evaluate(fam, fam.default(), Target(load_duration_s=0.1))
    # the criterion's assemblies are ToolIK's, these the chain's IK's: both close the loops
    # and place the tool to IK_TOL, so the clearances agree to that order, not bit for bit
    assert abs(ev.criteria["min_clearance_m"] - coal_min) <= 1e-12
    assert coal_min - 1e-12 <= brute_min <= coal_min + bound


@pytest.mark.parametrize("name", ["itd-hexapod", "gough-stewart", "delta"])
def test_the_capsules_are_pinocchios_urdf_visuals_bit_for_bit(name):
    """strut_geometry reads the struts' cylinders from the URDF itself: each capsule is the
    strut link's visual cylinder as ``pin.buildGeomFromUrdfString`` builds it (name, joint,
    frame, placement, radius, half length: equal, in the same order), at the default and
    at four designs drawn in the box, with every strut visual's origin turned (the
    families write none turned: each its own roll, pitch and yaw, up to +-3 rad) and with
    the first strut link written last in the file."""
    import dataclasses

    import coal
    import pinocchio as pin
    from lxml import etree

    from itd_pin.design._clearance import strut_geometry

    fam = design.family(name)
    lo, hi = fam.bounds()
    X = [fam.default(), *(lo + (hi - lo) * np.random.default_rng(3).uniform(size=(4, lo.size)))]
    members = [fam.member(x) for x in X]
    root = etree.fromstring(members[0].urdf.encode())
    struts = [link for link in root.iterfind("link") if link.get("name") in members[0].strut_links]
    angles = np.random.default_rng(4).uniform(-3.0, 3.0, size=(len(struts), 3))
    for link, rpy in zip(struts, angles, strict=True):
        for visual in link.iterfind("visual"):
            origin = visual.find("origin")
            origin = etree.SubElement(visual, "origin") if origin is None else origin
            origin.set("rpy", " ".join(repr(float(a)) for a in rpy))
    turned = dataclasses.replace(members[0], urdf=etree.tostring(root).decode())
    # the same robot with its first strut link written last: Pinocchio's order is the
    # tree's, not the file's
    shuffled_root = etree.fromstring(members[0].urdf.encode())
    first = next(
        k for k in shuffled_root.iterfind("link") if k.get("name") in members[0].strut_links
    )
    shuffled_root.remove(first)
    shuffled_root.append(first)
    shuffled = dataclasses.replace(members[0], urdf=etree.tostring(shuffled_root).decode())
    for member in [*members, turned, shuffled]:
        model = member.chain.model
        visual = pin.buildGeomFromUrdfString(model, member.urdf, pin.GeometryType.VISUAL)
        want = [
            (o.name, o.parentJoint, o.parentFrame, o.placement.homogeneous,
             o.geometry.radius, o.geometry.halfLength)
            for o in visual.geometryObjects
            if model.frames[o.parentFrame].name in member.strut_links
            and isinstance(o.geometry, coal.Cylinder)
        ]  # fmt: skip
        geometry = strut_geometry(member)
        got = [
            (o.name, o.parentJoint, o.parentFrame, o.placement.homogeneous,
             o.geometry.radius, o.geometry.halfLength)
            for o in geometry.model.geometryObjects
        ]  # fmt: skip
        assert len(got) == len(want) == len(member.strut_links) > 0
        for g, w in zip(got, want, strict=True):
            assert g[:3] == w[:3] and np.array_equal(g[3], w[3]) and g[4:] == w[4:], g[0]
        assert np.array_equal(geometry.radii, [w[4] for w in want])
        assert np.array_equal(geometry.half_lengths, [w[5] for w in want])


def test_itd_capsules_are_the_struts_joint_to_joint():
    """The ITD II's capsules run from each slider joint to its tool joint (the strut frames
    ``strut_i`` and ``strut_i_end``), radius the strut's."""
    import pinocchio as pin

    from itd_pin.design._clearance import segments, strut_geometry

    fam = design.family("itd-hexapod")
    member = fam.member(fam.default())
    chain = member.chain
    geometry = strut_geometry(member)
    q = chain.inverse_kinematics(workspace_poses(member, Target())[5])
    ends = segments(geometry, chain, q)
    pin.framesForwardKinematics(chain.model, chain.data, q)
    for i in range(6):
        a = chain.data.oMf[chain.model.getFrameId(f"strut_{i}")].translation
        b = chain.data.oMf[chain.model.getFrameId(f"strut_{i}_end")].translation
        assert np.abs(ends[i] - [a, b]).max() < 1e-12
    assert np.all(geometry.radii == 0.002)
    ev = design.evaluate(fam, fam.default(), Target(load_duration_s=0.1, min_clearance_m=0.01))
    assert abs(ev.constraints["min_clearance_m"] - (0.01 - ev.criteria["min_clearance_m"])) < 1e-12


# ------------------------------------------------------------------ sensing
def test_sensed_criteria_are_design_sensing_at_the_tip():
    """With a Sensing the loop's criteria are design.sensing's prediction (the estimator's
    run on the design load through the loop): on the Gough–Stewart, whose tip is its tool
    frame's origin, exactly its ``attenuation``; a consumer IMU with a 60 Hz / 20 ms tracker
    attenuates less than a tactical one with 100 Hz / 10 ms (docs/ESTIMATION.md's ranking)."""
    from itd_pin.design.sensing import Sensing, attenuation, estimation_error, loop_response

    fam = design.family("gough-stewart")
    member = fam.member(fam.default())
    got = {}
    for s in (Sensing(60.0, 20e-3, imu="consumer"), Sensing(100.0, 10e-3, imu="tactical")):
        target = Target(sensing=s, load_duration_s=1.0)
        ev = design.evaluate(fam, fam.default(), target)
        est = estimation_error(s, target.load().motion, 1.0, 1e-3, target.load_seed)
        theirs = attenuation(loop_response(member.chain, est.time.size), est, target.band_hz)
        assert abs(ev.criteria["attenuation_db"] - theirs.attenuation_db) < 1e-12
        assert abs(ev.criteria["broadband_rms_m"] - theirs.broadband_rms_m) < 1e-12 * (
            theirs.broadband_rms_m
        )
        assert ev.criteria["worst_axis_attenuation_db"] <= ev.criteria["attenuation_db"] + 1e-12
        got[s.imu] = ev.criteria["attenuation_db"]
    assert got["consumer"] < got["tactical"]


@pytest.mark.slow
def test_sensed_attenuation_matches_a_time_domain_simulation():
    """The Gough–Stewart on the design load with a consumer IMU and a 60 Hz / 20 ms tracker,
    simulated with the same seed: the hand's band RMS over the simulated tool error's gives
    the criterion within 0.5 dB, and the broadband RMS within 0.5 dB."""
    from itd_pin import motion
    from itd_pin.control.sensors import Sensors
    from itd_pin.design.sensing import Sensing, band_rms
    from itd_pin.simulation.loop import simulate

    fam = design.family("gough-stewart")
    member = fam.member(fam.default())
    s = Sensing(60.0, 20e-3, imu="consumer")
    target = Target(sensing=s, load_duration_s=1.0)
    ev = design.evaluate(fam, fam.default(), target)
    res = simulate(
        member.chain, target.load().motion, motion.StaticPose(member.chain.workspace.home),
        target.controller(), Sensors(s.base_sensing()), None, 1.0, seed=target.load_seed,
        progress=False,
    )  # fmt: skip
    keep = res.time >= res.time[-1] / 3.0
    hand = res.base_in_world[keep, :3, 3] - res.base_in_world[0, :3, 3]
    err = res.tool_error[keep, :3]
    band = band_rms(hand, 1e-3, target.band_hz) / band_rms(err, 1e-3, target.band_hz)
    assert abs(20 * np.log10(band) - ev.criteria["attenuation_db"]) < ATTENUATION_TOL_DB
    rms = np.sqrt(np.mean(np.sum(err**2, axis=1)))
    assert abs(20 * np.log10(rms / ev.criteria["broadband_rms_m"])) < ATTENUATION_TOL_DB


@pytest.mark.parametrize("name", ["itd-hexapod", "gough-stewart", "delta"])
def test_the_workspace_assembly_is_the_chains_inverse_kinematics(name):
    """design._workspace.ToolIK (the compiled projection the workspace criteria assemble
    with) against ClosedChain.inverse_kinematics at every workspace sample of a tilted target
    (untilted for the Delta): the tool at the pose on the chain's task axes and the loops
    closed (both to IK_TOL = 1e-12), the same assembly branch (q within 1e-9: both solve from
    the reference assembly); a pose 10 m away is None exactly where the chain's IK fails (the
    ITD II's and the Delta's fixed struts cannot reach it; the Gough-Stewart's unlimited
    prismatic legs can, its stroke criterion refuses it)."""
    import pinocchio as pin

    from itd_pin.design._workspace import IK_TOL, ToolIK

    fam = design.family(name)
    member = fam.member(fam.default())
    chain = member.chain
    ik = ToolIK(chain)
    axes = list(chain.task_axes)
    tilt = 0.0 if name == "delta" else np.deg2rad(2.0)  # the Delta commands no rotation
    poses = workspace_poses(member, Target(tilt_rad=tilt))
    for pose in poses:
        q, q_chain = ik(pose), chain.inverse_kinematics(pose)
        assert q is not None
        err = pin.log6(pin.SE3(pose).actInv(pin.SE3(chain.tool_pose(q)))).vector
        assert np.abs(err[axes]).max() <= 10 * IK_TOL
        assert np.abs(chain.closure_residual(q)).max() <= 10 * IK_TOL
        assert np.abs(pin.difference(chain.model, q_chain, q)).max() <= 1e-9
    far = poses[0].copy()
    far[:3, 3] += 10.0
    try:
        chain.inverse_kinematics(far)
        reached = True
    except ConvergenceError:
        reached = False
    assert (ik(far) is not None) == reached
    assert reached == (name == "gough-stewart")


@pytest.mark.parametrize("name", ["gough-stewart", "delta"])
def test_controller_pose_gains_on_the_closures_tangent_are_the_ik_derivative(name):
    """The loop's controller linearisation of a chain family (its pose rows on the closures'
    tangent, no IK per row): the desired positions' base-pose gain is the rates' base-twist
    gain (the held tool's kinematics: the same map) to roundoff, and the gravity forces'
    pose gain is a Richardson-extrapolated central difference through the tool IK."""
    import pinocchio as pin

    from itd_pin import BodyState
    from itd_pin.analysis.linear_controller import linearise_controller
    from itd_pin.control.controller import Controller

    fam = design.family(name)
    member = fam.member(fam.default())
    ctrl = Controller(member.loop_robot, Target().controller())
    home = member.chain.workspace.home
    lin = linearise_controller(ctrl, home, np.eye(4))
    scale = np.abs(lin.qd_d["twist"]).max()
    np.testing.assert_allclose(lin.q_d["pose"], lin.qd_d["twist"], rtol=0, atol=1e-14 * scale)

    def ik_gain(h):  # (n_a, 6) central difference of the plan's gravity forces, tool IK per row
        poses = [np.eye(4)]
        for k in range(6):
            for sign in (1.0, -1.0):
                d = np.zeros(6)
                d[k] = sign * h
                poses.append(pin.exp6(pin.Motion(d[:3], d[3:])).homogeneous)
        base = BodyState.at_rest(np.array(poses))
        plan = ctrl.plan(BodyState.at_rest(np.repeat(home[None], len(poses), axis=0)), base)
        ff = plan.feedforward
        return ((ff[1::2] - ff[2::2]) / (2.0 * h)).T

    want = (4.0 * ik_gain(1e-4) - ik_gain(2e-4)) / 3.0
    got = lin.gravity["pose"]
    assert np.abs(want).max() > 0.1  # N or N m per m or rad: the gravity acts
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7 * np.abs(want).max())


@pytest.mark.parametrize("compiled", [True, False])
def test_a_load_out_of_reach_raises_a_convergence_error_with_a_real_residual(compiled):
    """The handle half a metre above the Delta's reach (the tool held still): the load's
    configurations cannot close, and the error's residual is a closure gap [m] of a real
    configuration, finite, above the projection's tolerance and below the excursion (the
    compiled sequence leaves the failed row unwritten: its residual must not be read from
    it)."""
    import dataclasses

    from itd_pin.design._load_forces import PROJECT_TOL, load_forces

    chain = design.family("delta").robot(design.family("delta").default())
    load = Target(load_duration_s=0.05).load()
    far = dataclasses.replace(load, positions=load.positions + np.array([0.0, 0.0, 0.5]))
    with pytest.raises(ConvergenceError) as err:
        load_forces(chain, far, compiled=compiled)
    assert np.isfinite(err.value.residual) and PROJECT_TOL < err.value.residual < 0.5


def test_a_strut_link_missing_from_the_model_is_named():
    """A member whose ``strut_links`` names a link its model has no body for is refused by
    name (it was an IndexError off the model's frames)."""
    import dataclasses

    from itd_pin.design._clearance import strut_geometry
    from itd_pin.exceptions import InvalidInputError

    fam = design.family("gough-stewart")
    member = fam.member(fam.default())
    name = member.strut_links[0]
    urdf = member.urdf.replace(f'<link name="{name}"', '<link name="not_in_the_model"', 1)
    assert urdf != member.urdf
    bad = dataclasses.replace(member, urdf=urdf, strut_links=("not_in_the_model",))
    with pytest.raises(InvalidInputError, match="not_in_the_model"):
        strut_geometry(bad)
