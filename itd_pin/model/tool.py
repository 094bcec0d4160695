"""The tool of a :class:`~itd_pin.model.chain.ClosedChain`: its pose, task error and inverse
kinematics.

``inverse_kinematics`` / ``tool_state``: the tool pose (and motion) → full ``(q, v, a)``,
numerically with Pinocchio's frame Jacobians and the closures, the task components only
(the chain's ``task_axes``). :class:`ToolKinematicsMixin` holds them as methods of the
chain.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, check_homogeneous
from itd_pin.compiled import CompiledClosedLoop
from itd_pin.exceptions import AssemblyError, InvalidInputError
from itd_pin.model import closures
from itd_pin.state import BodyState, root_coordinates

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
IK_MEMO_SIZE = 8
"""The inverse kinematics solutions a chain keeps (by start, target and settings)."""


class ToolKinematicsMixin:
    """Tool pose, task error and inverse kinematics, a base of
    :class:`~itd_pin.model.chain.ClosedChain`."""

    def _require_tool(self) -> int:
        if self.tool_frame is None or not self.task_axes:
            raise InvalidInputError(
                "tool",
                f"{self.source}: this chain has no tool frame and task axes; pass tool= "
                "and task_axes= when building it",
            )
        return self.tool_frame

    def _spherical_core(self) -> CompiledClosedLoop | None:
        """The compiled core where its closure residual, Jacobian and drift are
        :mod:`~itd_pin.model.closures`' bit for bit (every loop spherical, no mimic joint: the
        same Pinocchio operations, ``src/closed_loop.cpp``), else ``None`` (the Python path)."""
        cache = self.__dict__.get("_spherical_core_cache")
        if cache is None or cache[0] is not self.clm:
            core = None
            if self.clm.loops and all(loop.kind == "spherical" for loop in self.clm.loops):
                if self.model.nvExtended == self.model.nv:
                    core = CompiledClosedLoop.from_closed_loop_model(self.clm)
            cache = (self.clm, core)
            self.__dict__["_spherical_core_cache"] = cache
        return cache[1]

    def _free_v(self) -> np.ndarray:
        """The velocity indices all but the root's (cached)."""
        cache = self.__dict__.get("_free_v_cache")
        if cache is None:
            cache = np.setdiff1d(np.arange(self.nv), self.root_v)
            cache.setflags(write=False)
            self.__dict__["_free_v_cache"] = cache
        return cache

    def _closure_residual(self, q: np.ndarray) -> np.ndarray:
        """:func:`closures.closure_residual` (bit for bit), the kinematics run on ``data``."""
        core = self._spherical_core()
        if core is None:
            return closures.closure_residual(self.clm, self.data, q)
        pin.forwardKinematics(self.model, self.data, q)
        return core.closure_residual(q)

    def _closure_jacobian(self, q: np.ndarray) -> np.ndarray:
        """:func:`closures.closure_jacobian` (bit for bit), the joint Jacobians and the tool
        frame's placement (where there is one) computed on ``data``."""
        core = self._spherical_core()
        if core is None:
            return closures.closure_jacobian(self.clm, self.data, q)
        pin.computeJointJacobians(self.model, self.data, q)
        if self.tool_frame is not None:
            pin.updateFramePlacement(self.model, self.data, self.tool_frame)
        return core.closure_jacobian(q)

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """(4, 4) ``tool_in_world`` of a configuration."""
        fid = self._require_tool()
        q = as_float_array(q, "q", (self.nq,))
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).homogeneous

    def task_error(self, q: np.ndarray, tool_in_root: np.ndarray) -> np.ndarray:
        """Task components of (tool pose at ``q``) minus ``tool_in_root``: position [m] and
        rotation vector [rad], world axes (root axes for a hand-held root at identity)."""
        self._require_tool()
        q = as_float_array(q, "q", (self.nq,))
        target = as_float_array(tool_in_root, "tool_in_root", (4, 4))
        root = pin.XYZQUATToSE3(q[self.root_q]) if self.root == "free" else pin.SE3.Identity()
        pin.forwardKinematics(self.model, self.data, q)
        return self._task_residual(q, root * pin.SE3(target))

    def _task_residual(self, q, target: pin.SE3) -> np.ndarray:
        pose = pin.updateFramePlacement(self.model, self.data, self.tool_frame)
        err = np.concatenate(
            (pose.translation - target.translation, pin.log3(pose.rotation @ target.rotation.T))
        )
        return err[list(self.task_axes)]

    def _task_jacobian(self, target: pin.SE3) -> np.ndarray:
        pose = self.data.oMf[self.tool_frame]
        jac = pin.getFrameJacobian(self.model, self.data, self.tool_frame, LWA)
        rel = pose.rotation @ target.rotation.T  # rotation error, world axes (left perturbation)
        rows = np.vstack([jac[:3], pin.Jlog3(rel) @ rel.T @ jac[3:]])
        return rows[list(self.task_axes)]

    def inverse_kinematics(
        self,
        tool_in_root: np.ndarray,
        q_guess: np.ndarray | None = None,
        root_in_world: np.ndarray | None = None,
        tol: float = 1e-12,
        max_iter: int = 100,
    ) -> np.ndarray:
        """Configuration putting the tool at ``tool_in_root`` with the loops closed.

        Gauss–Newton on the closure residuals stacked with the tool error (the task
        components only), Pinocchio frame Jacobians, minimum-norm steps with backtracking;
        the root held.

        Args:
            tool_in_root: (4, 4) target tool pose in the root frame (the world for a fixed root).
            q_guess: (nq,) start; default the reference assembly.
            root_in_world: (4, 4) root pose (hand-held root).
            tol: Largest residual accepted ([m], [rad]).

        Raises:
            AssemblyError: Not reached (outside the workspace or singular), with the residual.
        """
        self._require_tool()
        target_root = as_float_array(tool_in_root, "tool_in_root", (4, 4))
        check_homogeneous(target_root, "tool_in_root")
        q = (
            self.q_reference.copy()
            if q_guess is None
            else as_float_array(q_guess, "q_guess", (self.nq,)).copy()
        )
        root = pin.SE3.Identity()
        if self.root == "free":
            if root_in_world is not None:
                q[self.root_q] = self.root_configuration(root_in_world)
            root = pin.XYZQUATToSE3(q[self.root_q])
        target = root * pin.SE3(target_root)

        def residual(q):
            r = self._closure_residual(q)  # runs the kinematics
            return np.concatenate((r, self._task_residual(q, target)))

        # the same start, target and settings solve to the same q: a design evaluation asks
        # for the tool's home three times (the controller's linearisation, the plant's
        # equilibrium, the side load)
        key = (q.tobytes(), target.homogeneous.tobytes(), float(tol), int(max_iter))
        memo = self.__dict__.setdefault("_ik_memo", {})
        if key in memo:
            q = memo[key].copy()
            residual(q)  # the kinematics left on data as the solve leaves them
            return q
        q = self._solve_ik(q, target, residual, tol, max_iter)
        if len(memo) >= IK_MEMO_SIZE:
            memo.pop(next(iter(memo)))
        memo[key] = q.copy()
        return q

    def _solve_ik(self, q, target: pin.SE3, residual, tol, max_iter) -> np.ndarray:
        """:meth:`inverse_kinematics`' Gauss–Newton from ``q`` to ``target`` (the tool's
        pose in the world), ``residual(q)`` the stacked closure and task residuals."""
        free = self._free_v()
        model = self.model
        res = residual(q)
        for _ in range(max_iter):
            if np.abs(res).max() <= tol:
                return q
            jc = self._closure_jacobian(q)
            jac = np.vstack([jc, self._task_jacobian(target)])
            dv = np.zeros(self.nv)
            dv[free] = -np.linalg.lstsq(jac[:, free], res, rcond=None)[0]
            norm = np.linalg.norm(res)
            for _ in range(30):
                q_new = pin.integrate(model, q, dv)
                res_new = residual(q_new)
                if np.linalg.norm(res_new) < norm:
                    break
                dv *= 0.5
            else:
                break
            q, res = q_new, res_new
        if np.abs(res).max() <= tol:
            return q
        raise AssemblyError(
            f"{self.source}: inverse kinematics did not reach the tool pose with the loops "
            "closed (outside the workspace or singular)",
            float(np.abs(res).max()),
            max_iter,
        )

    def tool_state(
        self, tool: BodyState, base: BodyState | None = None, q_guess: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, v, a)`` for a tool motion (and the hand-held root's motion), world convention.

        Only the task components of the tool motion are imposed (a Delta's tool
        orientation, for instance, follows from the mechanism).

        Raises:
            AssemblyError: Pose out of reach. SingularityError: singular configuration.
        """
        self._require_tool()
        if not isinstance(tool, BodyState) or tool.batched:
            raise InvalidInputError("tool", "expected one unbatched BodyState")
        root_pose = np.eye(4)
        if self.root == "free":
            if base is None:
                raise InvalidInputError("base", "a hand-held chain needs the base motion")
            root_pose = base.pose
        elif base is not None:
            raise InvalidInputError("base", "a fixed-root chain takes no base motion")
        tool_in_root = np.linalg.inv(root_pose) @ tool.pose
        q = self.inverse_kinematics(tool_in_root, q_guess, root_pose if base else None)
        rv, ra = self._known_motion(base)
        system, free = self._tool_system(q)
        v, a = self._tool_motion(q, system, free, tool.twist, tool.acceleration, rv, ra)
        return q, v, a

    def tool_states(
        self, tool: BodyState, base: BodyState | None = None, q_guess: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q (n, nq), v (n, nv), a (n, nv))`` of :meth:`tool_state` row by row over a
        batched ``tool`` (and ``base``), each row started from the previous row's ``q``, bit
        for bit.

        A row whose tool and base poses are those of the row before keeps that row's ``q``
        and closure system (its inverse kinematics would return its start unchanged: the
        start meets the same target); the root's motion is converted for the whole batch at
        once (:func:`~itd_pin.state.root_coordinates`, the per-row conversion's own).

        Raises:
            AssemblyError: Pose out of reach. SingularityError: singular configuration.
        """
        self._require_tool()
        if not isinstance(tool, BodyState):
            raise InvalidInputError("tool", "expected a BodyState")
        tool = tool.as_batch()
        n = len(tool)
        if self.root == "free":
            if base is None:
                raise InvalidInputError("base", "a hand-held chain needs the base motion")
            base = base.as_batch()
            if len(base) != n:
                raise InvalidInputError(
                    "base", f"expected {n} base states (one per tool state), got {len(base)}"
                )
            _, root_v, root_a = root_coordinates(base)
        elif base is not None:
            raise InvalidInputError("base", "a fixed-root chain takes no base motion")
        else:
            root_v = root_a = np.zeros((n, self.root_v.size))
        qs, vs, accs = np.empty((n, self.nq)), np.empty((n, self.nv)), np.empty((n, self.nv))
        q, system, free = q_guess, None, None
        for k in range(n):
            root_pose = np.eye(4) if base is None else base.pose[k]
            repeat = system is not None and np.array_equal(tool.pose[k], tool.pose[k - 1])
            if not (repeat and (base is None or np.array_equal(root_pose, base.pose[k - 1]))):
                tool_in_root = np.linalg.inv(root_pose) @ tool.pose[k]
                q = self.inverse_kinematics(tool_in_root, q, None if base is None else root_pose)
                system, free = self._tool_system(q)
            qs[k] = q
            vs[k], accs[k] = self._tool_motion(
                q, system, free, tool.twist[k], tool.acceleration[k], root_v[k], root_a[k]
            )
        return qs, vs, accs

    def _tool_motions_at(
        self,
        q: np.ndarray,
        system: np.ndarray,
        free: np.ndarray,
        tool: BodyState,
        base: BodyState | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(v (n, nv), a (n, nv))`` of :meth:`tool_states`' rows for a batch whose every
        row holds the tool (and the base) at the poses ``q`` (nq,) assembles, ``(system,
        free)`` its :meth:`_tool_system`: the rows' solves in one LU each for the velocities
        and the accelerations (equal to the row-by-row solves to rounding, ~1e-16 relative),
        the drift per moving row. For the controller's linearisation, whose rate rows share
        one pose."""
        tool = tool.as_batch()
        n = len(tool)
        if self.root == "free":
            _, rv, ra = root_coordinates(base.as_batch())
        else:
            rv = ra = np.zeros((n, self.root_v.size))
        axes = list(self.task_axes)
        n_c = system.shape[0] - len(axes)
        sys_free = system[:, free]
        vs = np.zeros((n, self.nv))
        vs[:, self.root_v] = rv
        rhs = np.zeros((n, system.shape[0]))
        rhs[:, n_c:] = tool.twist[:, axes]
        rhs -= vs @ system.T
        moving = rhs.any(axis=1)  # a zero right-hand side solves to v = 0 (no drift)
        if moving.any():
            vs[np.ix_(moving, free)] = closures._solve_columns(sys_free, rhs[moving].T).T
        accs = np.zeros((n, self.nv))
        accs[:, self.root_v] = ra
        rhs = np.zeros((n, system.shape[0]))
        rhs[:, n_c:] = tool.acceleration[:, axes]
        core = self._spherical_core()
        for k in np.flatnonzero(moving | vs.any(axis=1)):
            v = vs[k]
            if core is None:
                drift_c = closures.closure_drift(self.clm, self.data, q, v)
            else:
                pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.nv))
                drift_c = core.closure_drift(q, v)
            acc0 = pin.getFrameClassicalAcceleration(self.model, self.data, self.tool_frame, LWA)
            rhs[k, :n_c] = -drift_c
            rhs[k, n_c:] -= acc0.vector[axes]
        rhs -= accs @ system.T
        solved = rhs.any(axis=1)
        if solved.any():
            accs[np.ix_(solved, free)] = closures._solve_columns(sys_free, rhs[solved].T).T
        return vs, accs

    def _tool_system(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(system, free)``: the closure Jacobian stacked on the tool's task Jacobian at
        ``q`` and the velocity indices the tool's motion solves for (all but the root's)."""
        jc = self._closure_jacobian(q)  # also the frame Jacobians
        jt = pin.getFrameJacobian(self.model, self.data, self.tool_frame, LWA)[list(self.task_axes)]
        return np.vstack([jc, jt]), self._free_v()

    def _tool_motion(self, q, system, free, twist, acceleration, rv, ra):
        """``(v, a)`` at ``q`` for the tool's task twist and classical acceleration and the
        root's ``rv`` / ``ra`` (Pinocchio's convention), the closures kept."""
        axes = list(self.task_axes)
        n_c = system.shape[0] - len(axes)
        v = np.zeros(self.nv)
        v[self.root_v] = rv
        rhs = np.concatenate((np.zeros(n_c), twist[axes])) - system @ v
        moving = rhs.any()
        if moving:  # a zero right-hand side solves to v = 0 (and no drift): skipped
            v[free] = closures._solve(system[:, free], rhs)
        a = np.zeros(self.nv)
        a[self.root_v] = ra
        if moving or v.any():
            core = self._spherical_core()
            if core is None:
                drift_c = closures.closure_drift(self.clm, self.data, q, v)  # kinematics, a = 0
            else:  # the same drift, bit for bit; the tool's acceleration below reads data's
                pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.nv))
                drift_c = core.closure_drift(q, v)
            acc0 = pin.getFrameClassicalAcceleration(self.model, self.data, self.tool_frame, LWA)
            rhs = np.concatenate((-drift_c, acceleration[axes] - acc0.vector[axes])) - system @ a
        else:  # at rest: the drift and the tool's velocity-dependent acceleration vanish
            rhs = np.concatenate((np.zeros(n_c), acceleration[axes])) - system @ a
        if rhs.any():
            a[free] = closures._solve(system[:, free], rhs)
        return v, a
