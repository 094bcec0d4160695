"""The public closed-chain zoo (issue 27): Gepetto's example-parallel-robots, all 16
extended-URDF models (tests/data/example-parallel-robots, BSD-3, their LICENSE beside
them), loaded, assembled and let fall in the plant.

What does not hold yet is marked ``xfail(strict=True)`` with the reason: such a case
fails the suite the day it starts to pass, so the table stays true.
"""

from __future__ import annotations

import functools
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ClosedChain
from itd_pin.exceptions import AssemblyError, ItdWarning
from itd_pin.model.limits import ActuatorLimits
from itd_pin.simulation.plant import Plant, PlantConfig

ZOO = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"

COUNTS = {  # mobility, actuators, passive directions, idle among them
    "5bar_linkage": (3, 2, 1, 1),
    "5bar_linkage_iso3d": (2, 2, 0, 0),
    "5bar_linkage_iso6d": (2, 2, 0, 0),
    "battobot_6d": (12, 12, 0, 0),
    "cassie_like": (7, 5, 2, 2),
    "digit_like": (9, 6, 3, 3),
    "digit_like_2legs": (12, 12, 0, 0),
    "digit_like_2legs_6D": (12, 12, 0, 0),
    "digit_like_2legs_old": (12, 12, 0, 0),
    "disney_like": (9, 6, 3, 0),
    "disney_robot": (14, 12, 4, 0),
    "kangaroo_like": None,
    "kangaroo_like_2legs": (40, 12, 28, 28),
    "robot_delta": (5, 2, 3, 3),
    "talos_like": (7, 6, 1, 0),
    "wl16_like": (12, 6, 6, 0),
}
OPTIONS = {"kangaroo_like_2legs": {"spherical_named": "spherical"}}
"""Load options: kangaroo_like_2legs' robot.yaml has no joint_name/joint_type, its 26
revolute joints named ``*spherical*`` are spherical by the convention's naming rule (the
yaml generator's); read as written, its loop closedloop10 stays 0.04 m open
(:func:`test_kangaroo_biped_closes_with_its_spherical_joints_re_typed`)."""
NOT_ASSEMBLED = pytest.mark.xfail(
    raises=AssemblyError,
    strict=True,
    reason="a defect of the file, measured: kangaroo_like's robot.yaml types all 11 loops "
    "6d (the convention's yaml generator's default), where kangaroo_like_2legs, built from "
    "the same leg, types 8 of them 3d. The 6d loops are contradictory, not redundant: with "
    "the biped's types the leg assembles (test_kangaroo_leg_closes_with_the_bipeds_loop_types)"
    " and there its 8 loops typed 3d have their frames' orientations apart by 0.35 to 3.09 "
    "rad (closedloop7: 0.35 rad); typed 6d, closedloop7 alone (sherical_4bar, axis (0.32, 0, "
    "-0.95), 4barlink_knee, upper_knee, axes -y and y: 3 degrees of freedom for 6 equations) "
    "stays 0.024 open from every start (test_kangaroo_legs_loop7_typed_6d_cannot_close), all "
    "11 together 0.080; the peer's own procedure (its loader with simplifyModel and "
    "closedLoopMountScipy) ends 3.1 off too",
)
STEP = {"cassie_like": 1e-4, "talos_like": 1e-4, "kangaroo_like_2legs": 5e-5}
"""[s] The plant step that conserves the energy to 1e-6 (default 5e-4 s: 1e-8 or better on
the others; cassie_like 2e-5 and talos_like 1e-4 at 5e-4 s, 3e-8 and 4e-7 at 1e-4 s;
kangaroo_like_2legs, its 28 idle spins on spherical joints simulated, leaves the closures
by 1.6e-6 m at t = 0.168 s at 5e-4 s, and conserves 2.4e-4 at 2.5e-4 s, 6.9e-6 at 1e-4 s,
4.5e-7 at 5e-5 s: fourth order, RK4's)."""
METHOD = {"5bar_linkage": "dop853"}
"""The plant integrator where a fixed step does not conserve the energy to 1e-6 in
reasonable time: 5bar_linkage's two 'sphere' links weigh 654 t each (robot.urdf: 5 cm
spheres, a density error) at the loop's closing point; falling, the linkage passes 4.2 mrad
from both legs stretched (elbows free1, free2 at -/+0.0042 rad, 250 rad/s, t = 0.040 s;
free2 again at -0.0037 rad, 328 rad/s, t = 0.124 s), each leg's serial singularity, where
the heavy tip stops against its reach within a millisecond (the closure Jacobian stays
regular: smallest singular value 0.21 to 0.28). RK4 leaves the closures at 5e-4 to 5e-5 s
and loses 0.24 and 3.3e-3 of the kinetic energy (1e5 J) at 2.5e-5 s and 5e-6 s (order 2.7
measured); the adaptive pair (DOP853, rtol 1e-10, :mod:`itd_pin.simulation.adaptive`) keeps
it to 1.9e-10 in 661 accepted sub-steps (rtol 1e-8: 7.0e-9, 539; 1e-6: 2.2e-6, 483)."""


def _params():
    out = []
    for name, counts in COUNTS.items():
        marks = []
        if counts is None:  # 3 s of restarts before the error: not the quick loop
            marks += [NOT_ASSEMBLED, pytest.mark.slow]
        out.append(pytest.param(name, marks=marks, id=name))
    return out


def _load(name: str, **kwargs) -> ClosedChain:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ItdWarning)  # disney_robot's misspelt joint name
        return ClosedChain.load(ZOO / name, **OPTIONS.get(name, {}), **kwargs)


def test_the_zoo_is_the_peers_sixteen_with_their_licence():
    folders = sorted(p.name for p in ZOO.iterdir() if p.is_dir())
    assert folders == sorted(COUNTS)
    assert all((ZOO / f / "robot.urdf").is_file() and (ZOO / f / "robot.yaml").is_file()
               for f in folders)  # fmt: skip
    assert (ZOO / "LICENSE").read_text().startswith("BSD 3-Clause License")


@pytest.mark.parametrize("name", _params())
def test_loads_and_assembles(name):
    chain = _load(name)
    assert np.abs(chain.closure_residual(chain.q_reference)).max() <= 1e-10
    _, idle = chain.split_passive_directions()
    counts = (chain.mobility, chain.n_actuated, chain.n_passive, idle.shape[1])
    assert counts == COUNTS[name]
    assert chain.fully_actuated == (chain.n_passive == 0)


@functools.cache
def _fall(name: str):
    """``(chain, plant, run)``: 0.2 s with zero actuator forces from the reference assembly
    at rest, recorded every 1 ms. The actuators' end stops are off (battobot reaches its
    ankle's at t = 0.128 s, a real event but not these tests')."""
    n = _load(name).n_actuated
    free = ActuatorLimits(
        np.full(n, np.inf), np.full(n, np.inf), np.tile([-np.inf, np.inf], (n, 1))
    )
    chain = _load(name, limits=free)
    step = STEP.get(name, 5e-4)
    plant = Plant(chain, PlantConfig(step=step, method=METHOD.get(name, "rk4")))
    run = plant.simulate(
        None,
        np.zeros(n),
        0.2,
        chain.q_reference,
        np.zeros(chain.nv),
        record_every=round(1e-3 / step),
    )
    return chain, plant, run


def _centres_of_mass(chain: ClosedChain, qs: np.ndarray) -> np.ndarray:
    """(k, bodies, 3) [m] world positions of the bodies' centres of mass (bodies with mass)."""
    model, data = chain.model, chain.model.createData()
    bodies = [j for j in range(1, model.njoints) if model.inertias[j].mass > 0]
    out = np.empty((len(qs), len(bodies), 3))
    for k, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        out[k] = [data.oMi[j].act(model.inertias[j].lever) for j in bodies]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", _params())
def test_falls_under_gravity_conserving_energy(name):
    """No friction: the closures hold to 1e-9 m and the energy to 1e-6 of the kinetic
    energy gained (at the step of :data:`STEP`)."""
    _, plant, run = _fall(name)
    assert run.status == "ok" and run.time[-1] == pytest.approx(0.2)
    assert np.max(run.closure_residual) <= 1e-9
    energy = np.array([plant.energy(q, v) for q, v in zip(run.q, run.v, strict=True)])
    kinetic = np.array(
        [e - plant.energy(q, 0 * v) for e, q, v in zip(energy, run.q, run.v, strict=True)]
    )
    assert kinetic.max() > 1e-6  # it fell
    assert np.abs(energy - energy[0]).max() <= 1e-6 * kinetic.max()


@pytest.mark.slow
def test_the_adaptive_pairs_tolerance_is_what_it_conserves():
    """On 5bar_linkage's fall (:data:`METHOD`) the pair's tolerance is what holds the
    energy: at rtol 1e-6 it takes fewer sub-steps and loses more than 100x what it loses at
    its default 1e-10 (measured 2.2e-6 and 1.9e-10 of the kinetic energy, 483 and 661)."""
    from itd_pin.simulation.adaptive import AdaptiveScheme, register_adaptive

    def drift(plant, run):
        energy = np.array([plant.energy(q, v) for q, v in zip(run.q, run.v, strict=True)])
        kinetic = max(
            e - plant.energy(q, 0 * v) for e, q, v in zip(energy, run.q, run.v, strict=True)
        )
        return np.abs(energy - energy[0]).max() / kinetic

    chain, tight, run = _fall("5bar_linkage")
    register_adaptive(AdaptiveScheme("dop853-1e-6", rtol=1e-6, atol=1e-8), replace=True)
    loose = Plant(chain, PlantConfig(step=5e-4, method="dop853-1e-6"))
    rough = loose.simulate(None, np.zeros(2), 0.2, run.q[0], run.v[0], record_every=2)
    # the closures computed anew (not the plant's record): the projection after each
    # sub-step holds them (without it the loose pair leaves them by more than 1e-9 m)
    assert rough.ok and max(np.abs(chain.closure_residual(q)).max() for q in rough.q) <= 1e-9
    assert loose.adaptive_substeps < tight.adaptive_substeps
    assert drift(loose, rough) > 100 * drift(tight, run)


CONVERGED = {"robot_delta", "kangaroo_like_2legs"}
"""Models whose centres of mass MuJoCo's soft loops displace by more than twice their gap:
robot_delta's by 28x its gap (2.2e-8 m at solref 0.2 ms; its inertias are compiled as
exported, none raised by MuJoCo's bounds), kangaroo_like_2legs' by 55x (3.5e-5 m; its 28
idle spins). The displacement is the constraints' compliance: robot_delta's falls as solref
squared (8.8e-8, 2.2e-8, 5.5e-9, 1.4e-9 m at solref 0.4, 0.2, 0.1, 0.05 ms, 28x the gap each
time), kangaroo_like_2legs' faster (3.5e-5, 7.2e-6, 1.2e-6 m at 0.2, 0.1, 0.05 ms), so the
test halves solref and asserts that convergence to our plant instead."""
SINGULAR = {"5bar_linkage": 1e-5}
"""[s] MuJoCo's step (solref twice it) for a fall through near-singular passages (see
:data:`METHOD`): at 0.1 ms MuJoCo's velocities blow up at the first passage (t = 0.041 s);
at 10 us (solref 20 us) its loops hold to 1.2e-9 m and its bodies follow ours to 1e-10 m
up to t = 0.040 s; through the passages (237 to 328 rad/s) its compliance shifts them
(median 1.7e-4 m over the run, 1.2e-3 m at the fast passage at t = 0.193 s, a time shift
of it), and with step and solref halved it comes 38x nearer (median 4.4e-6 m): it converges
to our plant. The median, not the largest, is compared: one sample in a passage at 237
rad/s measures the shift's timing, not the run."""


def _mujoco_fall(chain: ClosedChain, run, timestep: float, solref: float):
    """``(MuJoCo's run, its largest closure gap [m], each record's largest centre-of-mass
    distance [m])``."""
    from itd_pin.simulation.mujoco_plant import MujocoPlant

    mj = MujocoPlant(chain, timestep=timestep, solref=(solref, 1.0))
    mj.set_state(run.q[0], run.v[0])
    theirs = mj.simulate(np.zeros(chain.n_actuated), 0.2, record_every=round(1e-3 / timestep))
    assert theirs.time.shape == run.time.shape
    ours, others = _centres_of_mass(chain, run.q), _centres_of_mass(chain, theirs.q)
    distance = np.abs(ours - others).reshape(len(ours), -1).max(axis=1)
    return theirs, theirs.closure_residual.max(), distance


@pytest.mark.slow
@pytest.mark.parametrize("name", _params())
def test_the_mujoco_export_falls_the_same(name):
    """MuJoCo (its export: RK4, 0.1 ms, solref 0.2 ms, solimp 0.9999) over the same fall:
    every body's centre of mass where ours is, to twice the closure gap MuJoCo's soft
    constraints (its solref) let open over the run, while the bodies move centimetres.
    Where the compliance moves the bodies more than that (:data:`CONVERGED`), MuJoCo with
    solref and step halved comes at least 3.5x nearer ours (its softness is of second order
    in solref): it converges to our plant as its loops stiffen. Through near-singular
    passages (:data:`SINGULAR`) the same holds of MuJoCo at a smaller step, up to the first
    passage and, through them, of the median distance."""
    pytest.importorskip("mujoco")
    chain, _, run = _fall(name)
    step = SINGULAR.get(name, 1e-4)
    _, gap, distance = _mujoco_fall(chain, run, step, 2 * step)
    ours = _centres_of_mass(chain, run.q)
    assert gap < 1e-3  # [m] MuJoCo's loops hold
    assert np.abs(ours[-1] - ours[0]).max() > 5e-3  # [m] a real motion
    if name in SINGULAR:
        before = run.time < 0.039  # [s] the first passage: t = 0.040 s
        assert distance[before].max() <= 2.0 * gap
        _, _, stiffer = _mujoco_fall(chain, run, step / 2, step)
        assert np.median(distance) / np.median(stiffer) >= 3.5
        return
    if name not in CONVERGED:
        assert distance.max() <= 2.0 * gap
        return
    _, _, stiffer = _mujoco_fall(chain, run, 5e-5, 1e-4)
    assert distance.max() / stiffer.max() >= 3.5


@pytest.mark.slow
def test_kangaroo_biped_closes_with_its_spherical_joints_re_typed():
    """kangaroo_like_2legs' robot.yaml re-types none of its 26 revolute joints named
    ``*spherical*``: read as written, its loop closedloop10 stays 0.04 m open (the peer's
    loader and closedLoopMountScipy end 0.19 off, at its loop 17); with
    ``spherical_named="spherical"`` (the convention's naming rule) they are spherical
    joints, and its 24 loops close (mobility 40 for 12 motors; the peer's mounting closes
    it then too, to its tolerance 3e-8)."""
    with pytest.raises(AssemblyError, match="closedloop10"):
        ClosedChain.load(ZOO / "kangaroo_like_2legs")
    chain = _load("kangaroo_like_2legs")
    spherical = [chain.model.names[j] for j in range(1, chain.model.njoints)
                 if chain.model.joints[j].shortname() == "JointModelSpherical"]  # fmt: skip
    assert len(spherical) == 26 and all("spherical" in n for n in spherical)
    assert np.abs(chain.closure_residual(chain.q_reference)).max() <= 1e-10


def _kangaroo_with_biped_types(tmp_path) -> Path:
    """A copy of kangaroo_like in ``tmp_path`` whose robot.yaml types its loops as
    kangaroo_like_2legs does (closedloop3-5 6d, the rest 3d); returns its folder."""
    import shutil

    import yaml

    folder = tmp_path / "kangaroo_like"
    shutil.copytree(ZOO / "kangaroo_like", folder)
    spec = yaml.safe_load((folder / "robot.yaml").read_text())
    six = ("closedloop3_", "closedloop4_", "closedloop5_")
    spec["type"] = ["6d" if a.startswith(six) else "3d" for a, _ in spec["closed_loop"]]
    (folder / "robot.yaml").write_text(yaml.safe_dump(spec))
    return folder


@pytest.mark.slow
def test_kangaroo_leg_closes_with_the_bipeds_loop_types(tmp_path):
    """kangaroo_like's yaml types every loop 6d; the biped made of the same leg types its
    loops 3, 4, 5 6d and the others 3d. With those types (nothing else changed) the leg's
    11 loops close (mobility 22 for 6 motors): the leg's file is the defect."""
    folder = _kangaroo_with_biped_types(tmp_path)
    chain = ClosedChain.load(folder)
    assert np.abs(chain.closure_residual(chain.q_reference)).max() <= 1e-10
    assert (chain.mobility, chain.n_actuated, chain.n_passive) == (22, 6, 18)


@pytest.mark.slow
def test_kangaroo_legs_loop7_typed_6d_cannot_close(tmp_path):
    """The proof behind kangaroo_like's xfail. Assembled with the biped's loop types, the
    leg's closedloop7 (typed 3d there) has its two frames at one point but their
    orientations 0.35 rad apart: not a redundant 6d closure. Typed 6d, the only loop
    (every other joint free), does not close from the reference configuration nor from
    random configurations (each start with the robust assembly's 8 perturbed restarts):
    the best residual stays 0.024 (measured, the same from 12 starts), eight orders above
    the 1e-10 m an assembly reaches, and the error names the loop."""
    import yaml

    folder = _kangaroo_with_biped_types(tmp_path)
    spec = yaml.safe_load((folder / "robot.yaml").read_text())
    leg = ClosedChain.load(folder)  # the biped's types: it assembles
    model, data = leg.model, leg.model.createData()
    pin.framesForwardKinematics(model, data, leg.q_reference)
    ends = [data.oMf[model.getFrameId(f)] for f in ("closedloop7_B", "closedloop7_A")]
    gap = pin.log6(ends[0].inverse() * ends[1]).vector
    assert np.abs(gap[:3]).max() <= 1e-10 and np.linalg.norm(gap[3:]) > 0.3  # [m], [rad]
    spec["closed_loop"], spec["type"] = [["closedloop7_B", "closedloop7_A"]], ["6d"]
    (folder / "robot.yaml").write_text(yaml.safe_dump(spec))
    residuals = []
    for k in range(3):
        guess = None if k == 0 else pin.randomConfiguration(
            model, np.full(model.nq, -np.pi), np.full(model.nq, np.pi)
        )  # fmt: skip
        with pytest.raises(AssemblyError, match="closedloop7") as caught:
            ClosedChain.load(folder, q_guess=guess)
        residuals.append(caught.value.residual)
    assert min(residuals) >= 1e-2  # [m] bounded away from any assembly (1e-10 m)


@pytest.mark.slow
def test_simulate_with_a_q_guess_names_the_best_residual_and_the_open_loop():
    """``itd-pin simulate --robot <kangaroo_like> --q-guess ...``: no assembly from that
    start (nor the restarts around it); the command fails (status 2) naming the loop that
    stays open and the best residual (0.0797 m, as from the reference configuration)."""
    import subprocess
    import sys

    nq = pin.buildModelFromUrdf(str(ZOO / "kangaroo_like" / "robot.urdf")).nq
    guess = ",".join(["0.1"] * nq)
    done = subprocess.run(
        [sys.executable, "-m", "itd_pin.cli", "simulate", "--robot", str(ZOO / "kangaroo_like"),
         "--q-guess", guess, "--duration", "0.01"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "loop 'closedloop7_B-closedloop7_A' stays open by 7.9" in done.stderr
    assert "residual 7.9" in done.stderr
    # the start it names is the user's, and so is the advice (not "pass q_guess")
    assert "do not close from q_guess" in done.stderr and "give a q_guess nearer" in done.stderr


def _qp_forces(chain: ClosedChain, q: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, bool]:
    r"""The actuator forces of the peer's QP inverse dynamics (toolbox-parallel-robots,
    ``closedLoopInverseDynamicsCasadi`` with ``u_0 = 0``: minimise :math:`\|u\|^2` subject
    to :math:`S^T u + J^T f = \tau`, the contact forces free), in closed form: with
    :math:`P` the projector onto the complement of :math:`\mathrm{range}(J^T)`,
    :math:`u = (P S^T)^+ P \tau`. Also whether it is well-posed (feasible, one ``u``)."""
    jac = chain.closure_jacobian(q)
    selection = np.zeros((chain.nv, chain.n_actuated))
    selection[chain.actuated_v, np.arange(chain.n_actuated)] = 1.0
    projector = np.eye(chain.nv) - jac.T @ np.linalg.pinv(jac.T, rcond=1e-10)
    reduced = projector @ selection
    u = np.linalg.pinv(reduced, rcond=1e-10) @ (projector @ tau)
    feasible = np.abs(reduced @ u - projector @ tau).max() <= 1e-9 * np.abs(tau).max()
    unique = np.linalg.matrix_rank(reduced, tol=1e-10 * np.abs(reduced).max()) == u.size
    return u, bool(feasible and unique)


@pytest.mark.parametrize("name", _params())
def test_least_squares_inverse_dynamics_is_the_peers_qp(name):
    """At the reference assembly, at rest, the acceleration that seeded actuator forces give
    (forward dynamics): our inverse dynamics (least squares where under-actuated) returns
    the peer QP's forces to 1e-8 relative where that QP is well-posed, and those forces."""
    chain = _load(name)
    q, rest = chain.q_reference, np.zeros(chain.nv)
    forces = np.random.default_rng(5).uniform(-1.0, 1.0, chain.n_actuated)
    acc = chain.forward_dynamics(q, rest, forces)
    tau = pin.rnea(chain.model, chain.model.createData(), q, rest, acc)
    theirs, well_posed = _qp_forces(chain, q, tau)
    ours = chain.inverse_dynamics(q, rest, acc, least_squares=True).actuator
    if not well_posed:  # disney_robot: loops lock some actuators to others
        assert name == "disney_robot"
        return
    scale = np.abs(theirs).max()
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(theirs, forces, rtol=0, atol=1e-8 * scale)
