"""A lean path for the robot's Pinocchio closed-loop inverse dynamics (one sample).

The same computation as :meth:`itd_pin.Robot.closed_loop_forces` (state
completion from the closure equations, RNEA, one solve for actuator, closure and
hand forces), with fewer Python-level calls: the closure Jacobian comes from
Pinocchio's ``getConstraintsJacobian`` (rows in each loop's anchor frame), the
drift from the anchors' classical accelerations, and every index set is
precomputed. ``tests/robots/itd2/test_dynamics.py`` checks it against the generic path.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.compiled import CompiledClosedLoop, check_residual
from itd_pin.robots.itd2 import _fast
from itd_pin.robots.itd2 import kinematics as closed_form
from itd_pin.state import BodyState, local_motion

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class FastClosedLoopID:
    """Precomputed pieces for one robot (an :class:`itd_pin.Robot`) and strut model."""

    def __init__(self, robot, strut_model: str) -> None:
        self.robot = robot
        clm = robot.closed_loop(strut_model)
        self.clm = clm
        self.model = clm.model
        self.data = self.model.createData()
        self.cms = clm.constraint_models
        self.cds = pin.StdVec_RigidConstraintData()
        for cm in self.cms:
            self.cds.append(cm.createData())
        idx = robot.indices
        self.idx = idx
        nv = self.model.nv
        base = np.arange(idx.base_v.start, idx.base_v.stop)
        tool = np.arange(idx.tool_v.start, idx.tool_v.stop)
        struts = idx.strut_v.ravel()
        self.known = np.r_[base, tool]
        self.free = np.r_[idx.slider_v, struts].astype(np.int64)  # solved by the closure equations
        self.passive = np.r_[tool, struts]  # rows without an actuator or the hand
        self.base = base
        self.sliders = np.asarray(idx.slider_v, dtype=np.int64)
        self.anchors = [(loop.frame1, loop.frame2) for loop in clm.loops]
        self.zeros = np.zeros(nv)

    def known_state(self, tool: BodyState, base: BodyState):
        """``(q, v, a)``: the closed-form configuration and the known (base, tool) rates."""
        model, idx = self.model, self.idx
        base_se3 = pin.SE3(base.pose)
        tool_in_base = base_se3.actInv(pin.SE3(tool.pose))
        poses = closed_form._slider_poses(self.robot.params, tool_in_base.homogeneous[None])
        angles = closed_form.strut_universal_angles(
            self.robot.params, poses, idx.universal_rotations
        )
        q = np.empty(model.nq)
        q[idx.base_q] = pin.SE3ToXYZQUAT(base_se3)
        q[idx.tool_q] = pin.SE3ToXYZQUAT(tool_in_base)
        q[idx.slider_q] = poses.q[0]
        q[idx.strut_q] = angles[0]
        # known velocities and accelerations (base; tool relative to the base)
        nu_b, acc_b = local_motion(base)
        nu_t, acc_t = local_motion(tool)
        v_joint = nu_t - tool_in_base.actInv(nu_b)
        a_joint = acc_t - tool_in_base.actInv(acc_b) - nu_t.cross(v_joint)
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        v[idx.base_v], a[idx.base_v] = nu_b.vector, acc_b.vector
        v[idx.tool_v], a[idx.tool_v] = v_joint.vector, a_joint.vector
        return q, v, a

    def state(self, tool: BodyState, base: BodyState):
        """Closure-consistent ``(q, v, a, jac)`` for one sample (``jac``: rows in anchor frames)."""
        model, data = self.model, self.data
        q, v, a = self.known_state(tool, base)
        # closure Jacobian, rows in each loop's anchor-1 frame
        pin.computeJointJacobians(model, data, q)
        for cm, cd in zip(self.cms, self.cds, strict=True):
            cm.calc(model, data, cd)
        jac = pin.getConstraintsJacobian(model, data, self.cms, self.cds)
        jf = jac[:, self.free]
        v[self.free] = np.linalg.solve(jf, -jac[:, self.known] @ v[self.known])
        # drift: relative classical acceleration of the anchors at a = 0, in anchor-1 axes
        pin.forwardKinematics(model, data, q, v, self.zeros)
        drift = np.empty(jac.shape[0])
        rot1 = []
        for k, (f1, f2) in enumerate(self.anchors):
            r1 = pin.updateFramePlacement(model, data, f1).rotation
            rot1.append(r1)
            a1 = pin.getFrameClassicalAcceleration(model, data, f1, LWA).linear
            a2 = pin.getFrameClassicalAcceleration(model, data, f2, LWA).linear
            drift[3 * k : 3 * k + 3] = r1.T @ (a1 - a2)
        a[self.free] = np.linalg.solve(jf, -(jac[:, self.known] @ a[self.known] + drift))
        self._rot1 = rot1
        return q, v, a, jac

    def forces(self, tool: BodyState, base: BodyState):
        """``(actuator (6,) [N], closure (18,) [N] world axes, hand wrench (6,) base frame, q)``."""
        model, data = self.model, self.data
        q, v, a, jac = self.state(tool, base)
        rot1 = self._rot1
        tau = pin.rnea(model, data, q, v, a)
        lam = np.linalg.solve(jac[:, self.passive].T, tau[self.passive])
        actuator = tau[self.sliders] - jac[:, self.sliders].T @ lam
        hand = tau[self.base] - jac[:, self.base].T @ lam
        # closure forces in world axes (the generic path's convention: on strut i's end)
        closure = np.concatenate([r @ lam[3 * k : 3 * k + 3] for k, r in enumerate(rot1)])
        return actuator, closure, hand, q

    def forces_batch(self, tool: BodyState, base: BodyState, check_limits: bool):
        """:meth:`forces` over a batch in two compiled calls, no Python per sample.

        The known state (the closed-form configuration, the base's and tool's
        rates: :meth:`known_state`) comes from the ITD's own kernels
        (``src/itd2/itd_state.cpp``); the completion of the passive rates and the
        solve from the generic core
        (:meth:`~itd_pin.compiled.closed_loop.CompiledClosedLoop.complete_and_solve_batch_into`).

        Returns:
            ``(actuator (N, 6), closure (N, 18) world axes, hand (N, 6), q (N, nq))``.

        Raises:
            UnreachablePoseError, SingularityError: as :meth:`known_state`.
            StrokeLimitError: a slider outside its stroke (``check_limits``).
        """
        return self._solve(
            (tool.pose, tool.twist, tool.acceleration, base.pose, base.twist, base.acceleration),
            check_limits,
        )

    def forces_one(self, tool: BodyState, base: BodyState, check_limits: bool):
        """:meth:`forces_batch` for one unbatched sample of each, without the batch
        machinery (issue 24: the public single call at the core's speed):
        ``(actuator (6,), closure (18,) world axes, hand (6,))``, the same results (to
        rounding: 1e-12 relative, tests/robots/itd2/test_dynamics.py) and errors.

        One compiled call, no solve for the rates (``ItdForces.forces_into``,
        ``src/itd2/bindings.cpp``): the ITD's kernel gives the whole state, its passive rates
        (sliders, universal joints) in closed form (each strut's closure differentiated:
        ``src/itd2/itd_state.cpp``), and the generic core solves it in the same call (its C
        entry, ``src/core_entry.hpp``: what
        :meth:`~itd_pin.compiled.closed_loop.CompiledClosedLoop.inverse_dynamics` runs: RNEA,
        closure Jacobian, one solve). A strut near its universal joint's gimbal lock is left
        to the completion of :meth:`forces_batch` (:meth:`_forces_one_completed`). The
        results are views of one new array."""
        _fast._KERNELS or _fast._require()  # a missing or mismatched build: refused each call
        try:
            solver = self._itd_forces
        except AttributeError:
            solver = self._single_solver()
        # the geometry and stroke of the pack (gravity is the Pinocchio model's own here)
        pack = self._packs[1 if check_limits else 0]
        out, info = np.empty(self._n_out), self._info
        failed = solver.forces_into(
            pack, tool.pose, tool.twist, tool.acceleration, base.pose, base.twist,
            base.acceleration, 1e-8, out, info,
        )  # fmt: skip
        if failed:
            if failed == 2:  # not solved to the tolerance: the core's messages
                check_residual(out[-1:], out[None, self._tau], 1e-8)
            if info[0] == _fast._RATES:
                return self._forces_one_completed(tool, base, check_limits)
            _fast._raise(pack, info[None], 1)
        nc = self._nc
        return out[:6], out[6 : 6 + nc], out[6 + nc : 12 + nc]

    def _single_solver(self):
        """The ITD's one-call solver of :meth:`forces_one` (``_kernels.ItdForces``, made on
        first use) on this model's compiled core."""
        self.__dict__.get("_one") or self._one_sample()
        kernels = _fast._KERNELS or _fast._require()
        self._info = np.empty(3)
        self._packs = (self.robot._kernel_constants(False), self.robot._kernel_constants(True))
        self._itd_forces = kernels.ItdForces(
            self._raw, self._layout_rates, self._universal,
            closed_form.SINGULAR_STRUT_Z_RATIO, self.sliders, np.asarray(self.base, np.int64),
        )  # fmt: skip
        return self._itd_forces

    def _forces_one_completed(self, tool: BodyState, base: BodyState, check_limits: bool):
        """:meth:`forces_one` through the generic completion (the known state, then the
        core's completion of the passive rates and the solve), as :meth:`forces_batch`."""
        qs, vs, as_, info, tau, residual = self.__dict__.get("_one") or self._one_sample()
        pack = self.robot._kernel_constants(check_limits)
        failed = (_fast._KERNELS or _fast._require()).itd_known_states(
            pack,
            tool.pose[None],
            tool.twist[None],
            tool.acceleration[None],
            base.pose[None],
            base.twist[None],
            base.acceleration[None],
            self._layout,
            self._universal,
            closed_form.SINGULAR_STRUT_Z_RATIO,
            qs,
            vs,
            as_,
            info,
        )
        if failed >= 0:
            _fast._raise(pack, info, 1)
        actuator, closure, hand = np.empty((1, 6)), np.empty((1, self._nc)), np.empty((1, 6))
        singular, unsolved = self._raw.complete_and_solve_batch_into(
            qs, vs, as_, self.free, self.sliders, self.base, actuator, closure, hand, tau,
            residual, 1e-8,
        )  # fmt: skip
        if singular >= 0:
            raise self._core.singularity_error(qs[0], self.free)
        if unsolved >= 0:
            check_residual(residual, tau, 1e-8)
        return actuator[0], closure[0], hand[0]

    def _one_sample(self) -> tuple:
        """The work arrays of :meth:`forces_one` (q, v, a, the kernel's info, tau, residual
        of one row; made on first use) and the compiled core's raw object."""
        core = self.__dict__.get("_core") or self._compiled()
        self._raw, self._nc = core._core, core.n_constraints
        nq, nv = self.model.nq, self.model.nv
        self._n_out = 12 + self._nc + nv + 1  # inverse_dynamics_into's buffer
        self._tau = slice(12 + self._nc, 12 + self._nc + nv)
        self._one = (
            np.empty((1, nq)),
            np.empty((1, nv)),
            np.empty((1, nv)),
            np.empty((1, 3)),
            np.empty((1, nv)),
            np.empty(1),
        )
        return self._one

    def _solve(self, states: tuple, check_limits: bool):
        """The two compiled calls on batched (tool pose, twist, acceleration, base pose,
        twist, acceleration) arrays: ``(actuator, closure, hand, q)``, as :meth:`forces_batch`."""
        core = self.__dict__.get("_core") or self._compiled()
        qs, vs, as_ = self._known_states(states, check_limits)
        n = qs.shape[0]
        actuator, closure = np.empty((n, self.sliders.size)), np.empty((n, core.n_constraints))
        hand, tau, residual = np.empty((n, 6)), np.empty_like(vs), np.empty(n)
        singular, unsolved = core.complete_and_solve_batch_into(
            qs,
            vs,
            as_,
            self.free,
            self.sliders,
            self.base,
            actuator,
            closure,
            hand,
            tau,
            residual,
            1e-8,
        )
        if singular >= 0:
            raise core.singularity_error(qs[singular], self.free)
        if unsolved >= 0:
            check_residual(residual[unsolved : unsolved + 1], tau[unsolved : unsolved + 1], 1e-8)
        return actuator, closure, hand, qs

    def _compiled(self):
        """The generic compiled core of this model, with the ITD kernel's layout (its q and
        v offsets) and universal-joint rotations packed for it (built on first use)."""
        core = self.__dict__.get("_core")
        if core is None:
            core = self._core = CompiledClosedLoop.from_closed_loop_model(self.clm)
            idx = self.idx
            self._layout = np.r_[
                self.model.nq,
                self.model.nv,
                idx.base_q.start,
                idx.tool_q.start,
                idx.base_v.start,
                idx.tool_v.start,
                idx.slider_q,
                np.asarray(idx.strut_q).ravel(),
            ].astype(np.int64)
            # and the v indices of the sliders and universal joints: the kernel gives their
            # rates in closed form (forces_one)
            self._layout_rates = np.r_[
                self._layout, idx.slider_v, np.asarray(idx.strut_v).ravel()
            ].astype(np.int64)
            self._universal = np.ascontiguousarray(idx.universal_rotations, dtype=float).ravel()
        return core

    def _known_states_batch(self, tool: BodyState, base: BodyState, check_limits: bool):
        """:meth:`known_state` over a batch in one call of the ITD's kernel
        (``src/itd2/itd_state.cpp``): ``(q (N, nq), v (N, nv), a (N, nv))``."""
        return self._known_states(
            (tool.pose, tool.twist, tool.acceleration, base.pose, base.twist, base.acceleration),
            check_limits,
        )

    def _known_states(self, states: tuple, check_limits: bool):
        """:meth:`_known_states_batch` on the six batched arrays of :meth:`_solve`."""
        if "_core" not in self.__dict__:
            self._compiled()  # the layout
        n, nq, nv = states[0].shape[0], self.model.nq, self.model.nv
        qs, vs, as_, info = (
            np.empty((n, nq)),
            np.empty((n, nv)),
            np.empty((n, nv)),
            np.empty((n, 3)),
        )
        pack = self.robot._kernel_constants(check_limits)
        kernels = _fast._KERNELS or _fast._require()
        failed = kernels.itd_known_states(  # other layouts are copied at the boundary
            pack,
            *states,
            self._layout,
            self._universal,
            closed_form.SINGULAR_STRUT_Z_RATIO,
            qs,
            vs,
            as_,
            info,
        )
        if failed >= 0:
            _fast._raise(pack, info, n)
        return qs, vs, as_
