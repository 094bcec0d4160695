"""MuJoCo as an independent plant (cross-check) for any closed chain, on its MJCF export.

Requires the optional ``mujoco`` package (``pip install itd-pin[mujoco]``).
The model is :func:`~itd_pin.model.chain_mjcf.chain_mjcf` of the chain
(the ITD II: ``Robot.chain(strut_model)``): the same masses, inertias and
joints, the loop closures as soft ``connect``/``weld`` equalities, a motor per
actuated joint. Results agree with the Pinocchio plant to the tolerance the
constraints' ``solref`` allows, not to machine precision.

States are exchanged in Pinocchio's convention (``q`` (nq,), ``v`` (nv,) of
the chain's model; a hand-held root held at ``root_in_world``), mapped joint
by joint: a hinge/slide ``qpos`` is Pinocchio's ``q`` (the export places the
bodies at the reference assembly with ``ref`` set); a ball's ``qpos`` is the
rotation from the reference one (w, x, y, z), its ``qvel`` Pinocchio's (body
axes); a free joint's ``qpos`` is
the body's world pose with the quaternion (w, x, y, z), its ``qvel`` the
linear velocity in world axes then the angular velocity in body axes
(Pinocchio: both in body axes, relative to the root, which is held). What is
recorded (tool pose, actuator positions, closure gap) is evaluated by
Pinocchio on the mapped state, so both plants are measured the same way.

A hand-held root can also move along a prescribed motion (``root_motion``):
MuJoCo then simulates the tree in the root's frame (root fixed at the identity,
no gravity of its own) and every forward evaluation, the RK4 stages included
(MuJoCo's ``mjcb_passive`` callback at the stage's state and time), adds the
generalised forces the root's motion and gravity exert on the tree's
coordinates: ``h₀ − h``, with ``h = rnea(q, v, (a_root, 0))`` of the chain
under its world gravity and the root's true pose, velocity and acceleration,
and ``h₀`` the same with the root still at the identity and no gravity (what
MuJoCo computes itself). The tree's mass matrix, velocity terms, loop
closures and integration stay MuJoCo's; the root coupling is Pinocchio's RNEA
(a formulation in relative coordinates, not the prescribed-acceleration
constraint of our plant).

**Stepping.** MuJoCo steps natively: :meth:`MujocoPlant.simulate` sets ``ctrl`` once per
force hold (``hold``: the forces' zero-order hold, e.g. the controller's 1 ms; a constant
force once per run) and advances with ``mj_step(m, d, nstep=k)`` between holds and records,
so that no Python runs between MuJoCo's steps (except the prescribed root's callback).
Without ``hold`` the force function is asked at every step, as before: for forces held
over ``hold`` the two give the same state bit for bit (tests/simulation/test_mujoco.py).
:meth:`MujocoPlant.rollout` runs precomputed forces (one row per step) through
``mujoco.rollout``, MuJoCo's own open-loop loop (benchmarks/bench_plant.py times it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError, ItdError
from itd_pin.model.chain import ClosedChain
from itd_pin.model.chain_mjcf import (
    SOLIMP,
    axis_joints,
    chain_mjcf,
    held_configuration,
    joint_value,
)
from itd_pin.motion import Motion
from itd_pin.state import BodyState


def _import_mujoco():
    try:
        import mujoco
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise InvalidInputError(
            "mujoco",
            "MuJoCo is not installed: pip install 'itd-pin[mujoco]' (or pip install mujoco)",
        ) from None
    return mujoco


@dataclass(frozen=True)
class MujocoRun:
    """Time series of a MuJoCo run (rows = recorded steps), in Pinocchio's convention.

    Attributes:
        time: (n,) [s].
        q: (n, nq) configurations of the chain's Pinocchio model.
        v: (n, nv) their velocities.
        tool_in_world: (n, 4, 4) tool poses (empty (0, 4, 4) for a chain without a tool).
        actuator_q: (n, n_a) actuated joint positions [m] or [rad].
        closure_residual: (n,) largest closure gap [m] (or [rad] for a weld's rotation).
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tool_in_world: np.ndarray
    actuator_q: np.ndarray
    closure_residual: np.ndarray


class MujocoPlant:
    """A :class:`~itd_pin.model.chain.ClosedChain` in MuJoCo, its root held fixed.

    A :class:`~itd_pin.simulation.protocol.RunnablePlant` (:meth:`initial_state`,
    :meth:`run`), as :class:`~itd_pin.simulation.plant.Plant` is; :meth:`set_state` then
    :meth:`simulate` is the same run in two calls.

    Args:
        chain: The chain (its gravity, inertias and loops are exported).
        root_in_world: (4, 4) pose at which a hand-held root is held (default identity);
            not allowed for a fixed root.
        root_motion: The hand-held root's prescribed motion instead (``state(t) ->``
            :class:`~itd_pin.state.BodyState`, world convention; see the module).
        timestep: [s] MuJoCo step (RK4 integrator).
        solref: Loop-closure ``solref`` (time constant [s], damping ratio); default
            ``(2 timestep, 1)``: the stiffest MuJoCo recommends for the step.
        solimp: Loop-closure ``solimp`` (default impedance 0.9999: nearly hard).

    Raises:
        InvalidInputError: MuJoCo missing, a bad argument, or a chain the export refuses.
    """

    def __init__(
        self,
        chain: ClosedChain,
        root_in_world: np.ndarray | None = None,
        timestep: float = 1e-4,
        solref: tuple[float, float] | None = None,
        solimp: tuple[float, ...] = SOLIMP,
        root_motion: Motion | None = None,
    ) -> None:
        mujoco = _import_mujoco()
        if not (np.isfinite(timestep) and timestep > 0):
            raise InvalidInputError("timestep", f"must be a finite time > 0 s, got {timestep}")
        gravity = None
        if root_motion is not None:
            if chain.root != "free" or root_in_world is not None:
                raise InvalidInputError(
                    "root_motion",
                    "a prescribed root motion needs a hand-held root (root='free') and no "
                    "root_in_world",
                )
            if not callable(getattr(root_motion, "state", None)):
                raise InvalidInputError("root_motion", "expected a motion with state(t)")
            root_in_world, gravity = np.eye(4), np.zeros(3)  # MuJoCo works in the root's frame
        self.root_motion = root_motion
        self._held_pose = None  # where a hand-held root is held still (run's base motion)
        if chain.root == "free" and root_motion is None:
            self._held_pose = np.eye(4) if root_in_world is None else np.array(root_in_world)
        solref = (2.0 * timestep, 1.0) if solref is None else solref
        self.xml = chain_mjcf(
            chain,
            root_in_world,
            timestep=timestep,
            solref=solref,
            solimp=solimp,
            gravity_world=gravity,
        )
        self.solref, self.solimp = tuple(solref), tuple(solimp)
        self._mj = mujoco
        self.chain = chain
        self._q_held = held_configuration(chain, root_in_world)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        pm, m = chain.model, self.model
        held = pm.createData()
        pin.forwardKinematics(pm, held, self._q_held)
        self._hinges = []  # (one-axis pinocchio joint, mujoco qpos adr, mujoco dof adr)
        self._balls = []  # (spherical joint, adr, dof, its reference rotation)
        self._free = []  # (free-flyer, adr, dof, its frame at q = identity, in the world)
        for j in range(1 + int(chain.root_v.size > 0), pm.njoints):
            joint, name = pm.joints[j], pm.names[j]
            short = joint.shortname()
            if short in ("JointModelFreeFlyer", "JointModelSpherical"):
                mj_joint = m.joint(name)
                row = (joint, int(mj_joint.qposadr[0]), int(mj_joint.dofadr[0]))
                if short == "JointModelSpherical":
                    quat = self._q_held[joint.idx_q : joint.idx_q + 4]
                    self._balls.append((*row, pin.XYZQUATToSE3(np.r_[0, 0, 0, quat]).rotation))
                else:
                    self._free.append((*row, held.oMi[pm.parents[j]] * pm.jointPlacements[j]))
                continue
            for mj_name, part in axis_joints(joint, name, chain.source):
                mj_joint = m.joint(mj_name)
                self._hinges.append((part, int(mj_joint.qposadr[0]), int(mj_joint.dofadr[0])))
        self._ctrl = np.array([m.actuator(name).id for name in chain.actuated])
        if root_motion is not None:
            self._still = pin.Model(pm)  # the root still at the identity, no gravity
            self._still.gravity = pin.Motion.Zero()
            self._still_data, self._rnea_data = self._still.createData(), pm.createData()

    # ------------------------------------------------------------ state map
    def initial_state(
        self, tool: BodyState, base: BodyState | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` on the closures for a tool and base state (the chain's
        ``initial_state``; ``base`` only for a hand-held root), as
        :meth:`Plant.initial_state <itd_pin.simulation.plant.Plant.initial_state>`."""
        return self.chain.initial_state(tool, base if self.chain.root == "free" else None)

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set MuJoCo's state from a Pinocchio ``(q, v)`` of the chain at t = 0 (the root's
        coordinates are ignored: the root is held, or moves along ``root_motion``); the
        constraint solver's warm start is cleared, so that a run from here is the same
        whatever ran before."""
        q = as_float_array(q, "q", (self.chain.nq,))
        v = as_float_array(v, "v", (self.chain.nv,))
        d = self.data
        for joint, adr, dof in self._hinges:
            d.qpos[adr] = joint_value(joint, q)
            d.qvel[dof] = v[joint.idx_v]
        for joint, adr, dof, rotation in self._balls:
            r = pin.XYZQUATToSE3(np.r_[0, 0, 0, q[joint.idx_q : joint.idx_q + 4]]).rotation
            quat = pin.Quaternion(rotation.T @ r)
            d.qpos[adr : adr + 4] = [quat.w, quat.x, quat.y, quat.z]
            d.qvel[dof : dof + 3] = v[joint.idx_v : joint.idx_v + 3]
        for joint, adr, dof, origin in self._free:
            world = origin * pin.XYZQUATToSE3(q[joint.idx_q : joint.idx_q + 7])
            quat = pin.Quaternion(world.rotation)
            d.qpos[adr : adr + 3] = world.translation
            d.qpos[adr + 3 : adr + 7] = [quat.w, quat.x, quat.y, quat.z]
            nu = v[joint.idx_v : joint.idx_v + 6]  # body twist in body axes
            d.qvel[dof : dof + 3] = world.rotation @ nu[:3]
            d.qvel[dof + 3 : dof + 6] = nu[3:]
        d.time = 0.0
        d.qacc_warmstart[:] = 0.0  # the solver's warm start: a run does not depend on the last
        self._mj.mj_forward(self.model, d)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's current state as a Pinocchio ``(q, v)`` of the chain (with a prescribed
        root motion: the root's pose and twist at the current time)."""
        q, v = self._state(self.data)
        if self.root_motion is not None:
            root_q, root_v, _ = self.chain.root_motion(self.root_motion.state(self.data.time))
            q[self.chain.root_q], v[self.chain.root_v] = root_q, root_v
        return q, v

    def _state(self, d) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` of MuJoCo's data ``d``, the root where the export holds it."""
        chain = self.chain
        q, v = np.empty(chain.nq), np.zeros(chain.nv)
        q[chain.root_q] = self._q_held[chain.root_q]
        for joint, adr, dof in self._hinges:
            if joint.nq == 1:
                q[joint.idx_q] = d.qpos[adr]
            else:
                q[joint.idx_q], q[joint.idx_q + 1] = np.cos(d.qpos[adr]), np.sin(d.qpos[adr])
            v[joint.idx_v] = d.qvel[dof]
        for joint, adr, dof, rotation in self._balls:
            w, x, y, z = d.qpos[adr : adr + 4]
            quat = pin.Quaternion(rotation @ pin.Quaternion(w, x, y, z).normalized().matrix())
            q[joint.idx_q : joint.idx_q + 4] = quat.coeffs()  # x y z w
            v[joint.idx_v : joint.idx_v + 3] = d.qvel[dof : dof + 3]
        for joint, adr, dof, origin in self._free:
            w, x, y, z = d.qpos[adr + 3 : adr + 7]
            world = pin.XYZQUATToSE3(np.r_[d.qpos[adr : adr + 3], x, y, z, w])
            q[joint.idx_q : joint.idx_q + 7] = pin.SE3ToXYZQUAT(origin.actInv(world))
            v[joint.idx_v : joint.idx_v + 3] = world.rotation.T @ d.qvel[dof : dof + 3]
            v[joint.idx_v + 3 : joint.idx_v + 6] = d.qvel[dof + 3 : dof + 6]
        return q, v

    def _root_forces(self, m, d) -> None:
        """MuJoCo's passive callback: add ``h₀ − h`` (module notes) at the stage's state."""
        chain = self.chain
        q, v = self._state(d)
        zero = np.zeros(chain.nv)
        h0 = pin.rnea(self._still, self._still_data, q, v, zero)
        root_q, root_v, root_a = chain.root_motion(self.root_motion.state(d.time))
        q[chain.root_q], v[chain.root_v], zero[chain.root_v] = root_q, root_v, root_a
        f = h0 - pin.rnea(chain.model, self._rnea_data, q, v, zero)
        out = d.qfrc_passive
        for joint, _, dof in self._hinges:
            out[dof] += f[joint.idx_v]
        for joint, _, dof, _ in self._balls:  # torque in the body's axes, as Pinocchio's
            out[dof : dof + 3] += f[joint.idx_v : joint.idx_v + 3]
        for joint, adr, dof, _ in self._free:  # MuJoCo's force in its world axes
            w, x, y, z = d.qpos[adr + 3 : adr + 7]
            rotation = pin.Quaternion(w, x, y, z).matrix()
            out[dof : dof + 3] += rotation @ f[joint.idx_v : joint.idx_v + 3]
            out[dof + 3 : dof + 6] += f[joint.idx_v + 3 : joint.idx_v + 6]

    # ----------------------------------------------------------------- run
    def run(
        self,
        base_motion: Motion | None,
        forces: Callable[[float], np.ndarray] | np.ndarray,
        duration: float,
        q0: np.ndarray,
        v0: np.ndarray,
        record_every: int = 1,
        hold: float | None = None,
    ) -> MujocoRun:
        """:meth:`set_state` ``(q0, v0)``, then :meth:`simulate` (the run of
        :class:`~itd_pin.simulation.protocol.RunnablePlant`).

        Args:
            base_motion: the root's motion: ``None`` for a fixed root or one held where
                the plant holds it; the ``root_motion`` the plant was built with; or a
                motion at rest (``max_frequency`` 0) at the held ``root_in_world``.
            forces: ``f(t) -> (n_a,)`` [N or N m], held over each step, or a constant.
            duration: [s] simulated time.
            q0, v0: the initial state (Pinocchio's, of the chain).
            record_every: keep every k-th step (and the last).
            hold: [s] the forces' zero-order hold (see :meth:`simulate`).

        Raises:
            InvalidInputError: a base motion this plant does not follow (MuJoCo's model is
                built for one: pass ``root_motion`` to the constructor), or a bad argument
                of :meth:`simulate`.
            ItdError: see :meth:`simulate`.
        """
        self._check_base_motion(base_motion)
        self.set_state(q0, v0)
        return self.simulate(forces, duration, record_every, hold)

    def _check_base_motion(self, base_motion) -> None:
        """Refuse a base motion other than the one the MuJoCo model follows."""
        if base_motion is None or base_motion is self.root_motion:
            if self.root_motion is None or base_motion is not None:
                return
            why = "this plant moves its root along its root_motion: pass that motion"
        elif self._held_pose is None:
            why = (
                "the chain's root is fixed in the world: pass None"
                if self.root_motion is None
                else "this plant moves its root along the root_motion it was built with"
            )
        else:
            start = base_motion.state(0.0)
            if float(getattr(base_motion, "max_frequency", np.inf)) == 0.0 and np.allclose(
                start.pose, self._held_pose, rtol=0, atol=1e-12
            ):
                return
            why = (
                "this plant holds its root still at root_in_world; for a moving root build "
                "it with MujocoPlant(chain, root_motion=the motion)"
            )
        raise InvalidInputError("base_motion", why)

    def simulate(
        self,
        forces: Callable[[float], np.ndarray] | np.ndarray,
        duration: float,
        record_every: int = 1,
        hold: float | None = None,
    ) -> MujocoRun:
        """Run with actuator ``forces`` (``f(t) -> (n_a,)`` [N or N m], held over each step,
        or a constant) for ``duration`` [s] from the state last set.

        Args:
            forces: the force function or a constant vector.
            duration: [s] simulated time.
            record_every: keep every k-th step (and the last).
            hold: [s] the forces' zero-order hold, a multiple of the step: ``ctrl`` is set
                once per hold, from ``forces(t)`` at the hold's start ``t = j · hold``, and
                MuJoCo steps natively in between (``mj_step`` with ``nstep``). ``None``: the
                force function is asked at every step (a constant: once per run).

        Raises:
            InvalidInputError: Bad duration, ``record_every``, ``hold`` or force vector.
            ItdError: MuJoCo's state blew up (non-finite, or reset by MuJoCo's bad-acceleration
                check): unstable settings.
        """
        mj, chain = self._mj, self.chain
        if not (np.isfinite(duration) and duration > 0):
            raise InvalidInputError("duration", f"must be a finite time > 0 s, got {duration}")
        if not (isinstance(record_every, int | np.integer) and record_every >= 1):
            raise InvalidInputError("record_every", f"must be an integer >= 1, got {record_every}")
        h = self.model.opt.timestep
        n = round(duration / h)
        steps_per_hold = 1 if hold is None else self._hold_steps(hold, h)
        if callable(forces):
            as_float_array(forces(0.0), "forces", (chain.n_actuated,))  # shape, finite
            force_fn = forces
        else:
            constant = as_float_array(forces, "forces", (chain.n_actuated,))
            steps_per_hold = max(n, 1)  # held over the whole run

            def force_fn(t):
                return constant

        if self.root_motion is not None:
            mj.set_mjcb_passive(self._root_forces)
        try:
            return self._run(force_fn, n, h, record_every, steps_per_hold)
        finally:
            if self.root_motion is not None:
                mj.set_mjcb_passive(None)

    def rollout(self, forces: np.ndarray, record_every: int = 1) -> MujocoRun:
        """Open loop through ``mujoco.rollout`` (MuJoCo's native loop) from the state last set.

        Args:
            forces: (n, n_a) [N or N m] the actuator forces, row ``k`` over step ``k`` (n
                steps of the model's timestep).
            record_every: keep every k-th step (and the last).

        Returns:
            The run, recorded as :meth:`simulate` records it; MuJoCo's data is left at the
            final state.

        Raises:
            InvalidInputError: a prescribed root motion (its callback runs in Python: use
                :meth:`simulate`), bad forces or ``record_every``.
            ItdError: MuJoCo's state blew up (see :meth:`simulate`).
        """
        if self.root_motion is not None:
            raise InvalidInputError(
                "root_motion", "rollout runs a held or fixed root only; use simulate"
            )
        forces = as_float_array(forces, "forces")
        if forces.ndim != 2 or forces.shape[1] != self.chain.n_actuated or not len(forces):
            raise InvalidInputError(
                "forces", f"expected (n >= 1, {self.chain.n_actuated}), got {forces.shape}"
            )
        if not (isinstance(record_every, int | np.integer) and record_every >= 1):
            raise InvalidInputError("record_every", f"must be an integer >= 1, got {record_every}")
        from mujoco import rollout as native

        mj, m, d = self._mj, self.model, self.data
        spec = mj.mjtState.mjSTATE_FULLPHYSICS
        start = np.empty(mj.mj_stateSize(m, spec))
        mj.mj_getState(m, d, start, spec)
        control = np.zeros((len(forces), m.nu))
        control[:, self._ctrl] = forces
        states = native.rollout(m, d, start[None], control[None])[0][0]
        n, h = len(forces), m.opt.timestep
        rows = {"time": [], "q": [], "v": [], "tool": [], "actuator": [], "gap": []}
        for k in [*range(0, n, record_every), n]:
            mj.mj_setState(m, d, start if k == 0 else states[k - 1], spec)
            q, v = self._state(d)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                raise ItdError(
                    f"MuJoCo's state blew up by t = {k * h:.6g} s (step {h:g} s, solref "
                    f"{self.solref}): unstable settings; a smaller step or a softer solref"
                )
            self._record(rows, k * h, q, v)
        return self._as_run(rows)

    @staticmethod
    def _hold_steps(hold, h: float) -> int:
        """The number of MuJoCo steps in a force hold of ``hold`` [s] (a multiple of ``h``)."""
        if isinstance(hold, bool) or not isinstance(hold, int | float | np.floating):
            raise InvalidInputError("hold", f"expected a time [s], got {hold!r}")
        k = round(hold / h) if np.isfinite(hold) else 0
        if k < 1 or abs(k * h - hold) > 1e-9 * hold:
            raise InvalidInputError(
                "hold", f"must be a multiple of the MuJoCo step {h:g} s, got {hold!r}"
            )
        return k

    def _run(self, force_fn, n: int, h: float, record_every: int, steps_per_hold: int) -> MujocoRun:
        """Record at every ``record_every``-th step, set ``ctrl`` at every
        ``steps_per_hold``-th, and step natively (``nstep``) from one of those to the next."""
        mj = self._mj
        rows = {"time": [], "q": [], "v": [], "tool": [], "actuator": [], "gap": []}
        ctrl = self.data.ctrl
        bad = self.data.warning[mj.mjtWarning.mjWARN_BADQACC]
        resets = bad.number
        k = 0
        while True:
            if k % record_every == 0 or k == n:
                q, v = self.state()
                if bad.number != resets or not np.all(np.isfinite(q)):
                    raise ItdError(
                        f"MuJoCo's state blew up by t = {k * h:.6g} s (step {h:g} s, solref "
                        f"{self.solref}): unstable settings; a smaller step or a softer solref"
                    )
                self._record(rows, k * h, q, v)
            if k == n:
                break
            if k % steps_per_hold == 0:
                ctrl[self._ctrl] = force_fn(k * h)
            upto = min(n, (k // record_every + 1) * record_every)
            upto = min(upto, (k // steps_per_hold + 1) * steps_per_hold)
            mj.mj_step(self.model, self.data, upto - k)
            k = upto
        return self._as_run(rows)

    def _record(self, rows: dict, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Append one recorded instant: time, state, and what Pinocchio reads of it."""
        chain = self.chain
        rows["time"].append(t)
        rows["q"].append(q)
        rows["v"].append(v)
        if chain.tool_frame is not None:
            rows["tool"].append(chain.tool_pose(q))
        rows["actuator"].append(chain.actuator_positions(q))
        gap = chain.closure_residual(q)
        rows["gap"].append(float(np.abs(gap).max()) if gap.size else 0.0)

    @staticmethod
    def _as_run(rows: dict) -> MujocoRun:
        return MujocoRun(
            time=np.array(rows["time"]),
            q=np.array(rows["q"]),
            v=np.array(rows["v"]),
            tool_in_world=np.array(rows["tool"]).reshape(-1, 4, 4),
            actuator_q=np.array(rows["actuator"]),
            closure_residual=np.array(rows["gap"]),
        )
