"""The Python plant's own steps: Runge–Kutta–Munthe-Kaas on Pinocchio's
``constraintDynamics``, then the projection onto the closures (the reference the compiled
core, :mod:`itd_pin._core`, is tested against to 1e-12).

:class:`PythonSteps` is a base of :class:`~itd_pin.simulation.plant.Plant` (the
plant's construction, compiled steps, runs and records live there); its methods read the
plant's model, data, constraint set and config. docs/PLANT.md has the scheme.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.model import closures
from itd_pin.simulation.adaptive import adaptive_scheme, adaptive_step
from itd_pin.simulation.integrators import combine, integrator
from itd_pin.simulation.plant_config import IntegrationError


class PythonSteps:
    """The Python reference steps of a :class:`~itd_pin.simulation.plant.Plant`
    (:meth:`acceleration`, ``_python_step``)."""

    def _set_base(self, q, v, base) -> None:
        if base is not None:
            q[self.chain.root_q] = base[0]
            v[self._known] = base[1]

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, forces: np.ndarray, base_acc: pin.Motion | None = None
    ) -> np.ndarray:
        """Full acceleration (nv,) for actuator ``forces`` and the root's spatial acceleration.

        ``base_acc`` is the hand-held root's spatial acceleration in its own frame
        (Pinocchio's free-flyer convention; ``None`` for a fixed root). Friction, if
        configured, is added.
        """
        tau = np.zeros(self.model.nv)
        f = forces
        if self.friction is not None:
            f = f + self.friction.force(v[self._act_v])
        tau[self._act_v] = f
        if self.config.formulation == "reduced":
            return self._reduced_acceleration(q, v, tau, base_acc)
        if self.hand_held:
            self.constraint_datas[
                len(self.constraint_datas) - 1
            ].contact_acceleration_desired = base_acc
        return pin.constraintDynamics(
            self.model,
            self.data,
            q,
            v,
            tau,
            self.constraint_models,
            self.constraint_datas,
            self.proximal,
        ).copy()

    def _reduced_acceleration(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, base_acc: pin.Motion | None
    ) -> np.ndarray:
        """:meth:`acceleration` in Maggi's (Kane's) form (``PlantConfig.formulation =
        "reduced"``; ``src/plant_dynamics.cpp`` is its compiled twin): with ``a0`` the
        root's prescribed acceleration alone, ``c = J a0 + gamma`` and ``f`` the other v
        indices, ``a_f = delta + N z`` with ``J_f delta = -c`` (minimum norm) and ``N`` an
        orthonormal basis of ``J_f``'s null space (a QR of ``J_f^T``), and ``(N^T M_ff N) z =
        N^T (tau_f - b_f - M_ff delta)``, ``b = rnea(q, v, a0) = M a0 + h``: the closure
        forces drop out (``N^T J_f^T = 0``)."""
        model, data, clm = self.model, self.data, self.clm
        a0 = np.zeros(model.nv)
        free = np.ones(model.nv, dtype=bool)
        if self.hand_held:
            a0[self._known] = base_acc.vector
            free[self._known] = False
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        b = pin.rnea(model, data, q, v, a0)
        jac = closures.closure_jacobian(clm, data, q)
        c = jac @ a0 + closures.closure_drift(clm, data, q, v)
        jf = jac[:, free]
        qf, r = np.linalg.qr(jf.T, mode="complete")
        rank = int(np.linalg.matrix_rank(jf))  # redundant closures: their rank, not their rows
        if rank < jf.shape[0]:
            delta = -np.linalg.pinv(jf) @ c
        else:
            delta = qf[:, : jf.shape[0]] @ np.linalg.solve(r[: jf.shape[0]].T, -c)
        n = qf[:, rank:] if rank == jf.shape[0] else np.linalg.svd(jf)[2][rank:].T
        mff = m[np.ix_(free, free)]
        z = np.linalg.solve(n.T @ mff @ n, n.T @ (tau[free] - b[free] - mff @ delta))
        a = a0
        a[free] = delta + n @ z
        return a

    def _python_step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t: float,
        forces: np.ndarray,
        rows: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """One Runge–Kutta step (``config.method``) of length ``config.step`` from ``(q, v)``
        at ``t`` [s] with ``forces`` (n_a,) held, then the projection: ``(q, v,
        closure_residual)`` at ``t + step``, unchecked (the states are the caller's to check:
        :meth:`Plant.steps_into <itd_pin.simulation.plant.Plant.steps_into>`).

        Args:
            rows: a hand-held root's XYZQUAT (3, 7), body twist and spatial acceleration
                (3, 6) at the step's start, middle and end: the step's rows of the run's
                half-step grid (:meth:`Plant.base_grid
                <itd_pin.simulation.plant.Plant.base_grid>`, the hand's motion evaluated
                once per run); ``None`` for a fixed root.

        Raises:
            IntegrationError: non-finite state, or the step drifted off the closures
                by more than ``config.max_drift`` (step too large).
        """
        scheme = adaptive_scheme(self.config.method)
        if scheme is not None:  # an embedded pair's sub-steps over the step (fixed root)
            return adaptive_step(self, q, v, t, forces, scheme, IntegrationError)
        q, v = q.copy(), v.copy()
        if rows is not None:
            xyzquat, twist, acc = rows
            b_start, b_mid, b_end = ((xyzquat[i], twist[i], pin.Motion(acc[i])) for i in range(3))
            a_start = b_start[2]
        else:
            b_start = b_mid = b_end = a_start = None
        # Runge-Kutta-Munthe-Kaas: RK on the increment theta of q = q0 (+) theta, whose rate
        # is J(theta)^-1 v with J = d integrate / d theta (Pinocchio's dIntegrate, ARG1).
        # Without the J^-1 a free-flyer would make the scheme second order only.
        self._set_base(q, v, b_start)
        k1 = self.acceleration(q, v, forces, a_start)
        q_new, v_new = self._runge_kutta(q, v, k1, forces, {0.0: b_start, 0.5: b_mid, 1.0: b_end})
        if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(v_new))):
            raise IntegrationError("non-finite state (the step is too large or the forces are)", t)
        self._set_base(q_new, v_new, b_end)
        return self._project(q_new, v_new, t)

    def _stage(self, q, theta, v_stage, forces, base) -> tuple[np.ndarray, np.ndarray]:
        """One Runge-Kutta-Munthe-Kaas stage at ``q (+) theta`` with velocity ``v_stage``:
        its acceleration and its increment rate ``J(theta)^-1 v_stage``."""
        q_stage = pin.integrate(self.model, q, theta)
        self._set_base(q_stage, v_stage, base)
        k = self.acceleration(q_stage, v_stage, forces, None if base is None else base[2])
        return k, self._theta_rate(q, theta, v_stage)

    def _runge_kutta(self, q, v, k1, forces, bases) -> tuple[np.ndarray, np.ndarray]:
        """The stages after the first and the step of ``config.method``'s tableau
        (:mod:`~itd_pin.numerics.runge_kutta`): stage ``i`` at ``q (+) h sum_j a_ij r_j``
        with velocity ``v + h sum_j a_ij k_j``, the base at ``bases[c_i]``; then
        ``q (+) (h / d) sum_j b_j r_j`` and ``v + (h / d) sum_j b_j k_j``."""
        h, tab = self.config.step, integrator(self.config.method)
        ks, rs = [k1], [v]
        for i, row in enumerate(tab.a, start=1):
            theta, v_stage = h * combine(row, rs), v + h * combine(row, ks)
            k, r = self._stage(q, theta, v_stage, forces, bases[tab.c[i]])
            ks.append(k)
            rs.append(r)
        w = h / tab.b_denominator
        q_new = pin.integrate(self.model, q, w * combine(tab.b, rs))
        return q_new, v + w * combine(tab.b, ks)

    def _project(self, q_new, v_new, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        """``q`` onto the closures, ``v`` onto their tangent space (root held)."""
        gap = closures.closure_residual(self.clm, self.data, q_new)
        drift = float(np.abs(gap).max()) if gap.size else 0.0
        if drift > self.config.max_drift:
            raise IntegrationError(
                f"the step drifted {drift:.3e} m off the loop closures (limit "
                f"{self.config.max_drift:g} m): reduce PlantConfig.step (now "
                f"{self.config.step:g} s)",
                t,
            )
        q_new, gap = closures.project_with_residual(
            self.clm, self.data, q_new, self._known, self.config.projection_tol, 50, res=gap
        )
        if self._redundant:  # minimum-norm correction; lstsq copes with redundant rows
            jac = closures.closure_jacobian(self.clm, self.data, q_new)
            free = np.setdiff1d(np.arange(self.model.nv), self._known)
            v_new = v_new.copy()
            v_new[free] -= np.linalg.lstsq(jac[:, free], jac @ v_new, rcond=1e-10)[0]
        else:
            v_new = closures.complete_velocity(
                self.clm, self.data, q_new, v_new, fixed_dofs=self._known
            )
        return q_new, v_new, float(np.abs(gap).max()) if gap.size else 0.0

    def _theta_rate(self, q0: np.ndarray, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d theta / dt = J(theta)^-1 v on every non-Euclidean joint (identity elsewhere).

        The root's entries do not matter: a hand-held root is set to its prescribed motion.
        """
        rate = v.copy()
        if not self._theta_blocks:
            return rate
        jac = pin.dIntegrate(self.model, q0, theta, pin.ArgumentPosition.ARG1)
        for block in self._theta_blocks:
            rate[block] = np.linalg.solve(jac[block, block], v[block])
        return rate
