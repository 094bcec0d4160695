"""Dynamics of a :class:`~itd_pin.model.chain.ClosedChain` on Pinocchio.

* ``inverse_dynamics``: RNEA on the tree, then actuator, closure and root forces together,
  in one call into the compiled core (:meth:`CompiledClosedLoop.inverse_dynamics
  <itd_pin.compiled.closed_loop.CompiledClosedLoop.inverse_dynamics>`, what
  :func:`~itd_pin.dynamics.closed_loop.closed_loop_inverse_dynamics` runs by default; its
  Python reference is held to it in tests/test_compiled.py); an under-actuated chain's
  least-squares forces from the same force system (:mod:`itd_pin.numerics.force_system`);
* ``forward_dynamics``: Pinocchio's ``constraintDynamics`` with the closures (and a 6-D
  root constraint when the root's acceleration is prescribed), on the constraint set
  ``constraint_set`` builds (the plant's too);
* ``actuator_mass_matrix``: the mass matrix in actuator space.

:class:`DynamicsMixin` holds them as methods of the chain. The layers run numerics ->
compiled core -> model -> dynamics: this module imports the compiled core and the force
system, not :mod:`itd_pin.dynamics` (which reads the model's loader and closures:
tests/test_layering.py, no folder circle).
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array
from itd_pin.compiled import CompiledClosedLoop
from itd_pin.exceptions import ActuationError, InvalidInputError
from itd_pin.model import closures
from itd_pin.numerics.force_system import ClosedLoopForces, force_system

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
FD_MU = 1e-10
"""Proximal regularisation of constraintDynamics: lets redundant closure rows through."""
FD_MAX_ITER = 50
MASS_BATCH = 64
"""Configurations per batched solve of ``DynamicsMixin._actuator_mass_matrices``: its
arrays (each configuration's closure Jacobian blocks and mass matrix) bounded whatever the
number of configurations, a simulation's references being one per sample."""


def world_aligned(model: pin.Model, cm: pin.RigidConstraintModel) -> pin.RigidConstraintModel:
    """The same closure with its rows in world-aligned axes (``LOCAL_WORLD_ALIGNED``).

    constraintDynamics returns the same acceleration (to 1e-12 relative, tested in
    tests/model/test_constraint_frames.py) in less time than with the loader's ``LOCAL`` rows (the
    ITD II: ~8 % of a compiled plant step); the dynamics' constraint sets use it, the
    kinematics keep ``LOCAL``.
    """
    out = pin.RigidConstraintModel(
        cm.type, model, cm.joint1_id, cm.joint1_placement, cm.joint2_id, cm.joint2_placement, LWA
    )
    out.name = cm.name
    return out


def perturbed_inertias(
    model: pin.Model, mass_rel: float, inertia_rel: float, com_abs: float, seed: int
) -> pin.Model:
    """A copy of ``model`` with every body's inertial parameters perturbed, the errors
    checked first (:meth:`~itd_pin.model.chain.ClosedChain.perturbed` says how).

    Raises:
        InvalidInputError: an error out of range.
    """
    for name, value, top in (("mass_rel", mass_rel, 1.0), ("inertia_rel", inertia_rel, 1.0),
                             ("com_abs", com_abs, np.inf)):  # fmt: skip
        if not (np.isfinite(value) and 0.0 <= value < top):
            raise InvalidInputError(name, f"must lie in [0, {top:g}), got {value!r}")
    rng = np.random.default_rng(seed)
    model = pin.Model(model)
    for i in range(1, model.njoints):
        body = model.inertias[i]
        u = rng.uniform(-1.0, 1.0, 5)
        if body.mass <= 0.0:
            continue
        model.inertias[i] = pin.Inertia(
            body.mass * (1.0 + mass_rel * u[0]),
            body.lever + com_abs * u[2:],
            body.inertia * (1.0 + inertia_rel * u[1]),
        )
    return model


@functools.lru_cache(maxsize=16)
def _lower_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The strictly lower triangle's indices of an (n, n) matrix (kept per size)."""
    return np.tril_indices(n, -1)


class DynamicsMixin:
    """Inverse and constrained forward dynamics, a base of
    :class:`~itd_pin.model.chain.ClosedChain`."""

    def inverse_dynamics(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        tol: float = 1e-8,
        least_squares: bool = False,
    ) -> ClosedLoopForces:
        """Actuator, closure and root forces producing ``(q, v, a)`` (closures satisfied).

        Args:
            q, v, a: the state and acceleration (nq,), (nv,), (nv,).
            tol: relative residual above which the motion is declared not realisable.
            least_squares: for an under-actuated chain, the minimum-norm actuator,
                closure (and root) forces that reproduce the motion as far as possible
                (a least-squares solve of the same system; its largest residual [N or N m]
                in ``.residual``) instead of the :class:`ActuationError`. A fully actuated
                chain ignores it (its solve is exact).

        Returns:
            :class:`~itd_pin.numerics.force_system.ClosedLoopForces`: ``.actuator`` (n_a,)
            [N] or [N m] in actuator order, ``.closure``, ``.root_wrench`` (6,) the wrench
            the hand applies to the root (root frame; zeros for a fixed root).

        Raises:
            ActuationError: an under-actuated chain without ``least_squares``: the
                actuators cannot produce every motion.
        """
        if self.fully_actuated:
            # q, v, a are checked in C++ (shapes, finiteness), and on a failure again with
            # as_float_array's messages (CompiledClosedLoop.inverse_dynamics): the same errors
            # as checking them here first, without its ~1.5 us per array (issue 24)
            return CompiledClosedLoop.from_closed_loop_model(self.clm).inverse_dynamics(
                q, v, a, self.actuated_v, self.root_v if self.root_v.size else None, tol
            )
        q = as_float_array(q, "q", (self.nq,))
        v = as_float_array(v, "v", (self.nv,))
        a = as_float_array(a, "a", (self.nv,))
        if not least_squares:
            raise ActuationError(
                f"{self.source}: under-actuated (mobility {self.mobility}, "
                f"{self.n_actuated} actuators): no exact inverse dynamics; pass "
                "least_squares=True for the minimum-norm forces and their residual",
                self.mobility,
                self.n_actuated,
            )
        return self._least_squares_forces(q, v, a)

    def _least_squares_forces(self, q: np.ndarray, v: np.ndarray, a: np.ndarray):
        """The minimum-norm least-squares solution of :math:`S_a^T F + J^T \\lambda +
        S_r^T w = \\tau_{RNEA}` (the system of
        :func:`~itd_pin.numerics.force_system.force_system`)."""
        tau = pin.rnea(self.model, self.data, q, v, a)
        jac = closures.closure_jacobian(self.clm, self.data, q)
        system = force_system(self.nv, jac, self.actuated_v, self.root_v)
        x = np.linalg.lstsq(system, tau, rcond=1e-10)[0]  # min-norm, redundant rows dropped
        n_a, n_c = self.n_actuated, jac.shape[0]
        return ClosedLoopForces(
            actuator=x[:n_a],
            closure=x[n_a : n_a + n_c],
            root_wrench=x[n_a + n_c :] if self.root_v.size else np.zeros(6),
            tau_tree=tau,
            residual=float(np.abs(system @ x - tau).max()),
        )

    def generalized_force(
        self, actuator: np.ndarray, root_wrench: np.ndarray | None = None
    ) -> np.ndarray:
        """(nv,) ``S_aᵀ F + S_rᵀ w``: the actuator forces and a root wrench as a joint torque."""
        tau = np.zeros(self.nv)
        tau[self.actuated_v] = as_float_array(actuator, "actuator", (self.n_actuated,))
        if root_wrench is not None:
            if not self.root_v.size:
                raise InvalidInputError("root_wrench", "a fixed-root chain takes no root wrench")
            tau[self.root_v] = as_float_array(root_wrench, "root_wrench", (6,))
        return tau

    def forward_dynamics(
        self,
        q: np.ndarray,
        v: np.ndarray,
        actuator: np.ndarray,
        root_wrench: np.ndarray | None = None,
        root_acceleration: np.ndarray | None = None,
        accuracy: float = 1e-12,
    ) -> np.ndarray:
        """Constrained forward dynamics (Pinocchio ``constraintDynamics``) with the closures.

        Args:
            q, v: State (closures satisfied).
            actuator: (n_a,) actuator forces.
            root_wrench: (6,) wrench on a free root (root frame), e.g. the hand's; or
            root_acceleration: (6,) the free root's prescribed spatial acceleration (root
                frame), imposed by a 6-D root constraint (hand-held base).
            accuracy: Proximal solver accuracy (redundant closure rows need its iterations).

        Returns:
            (nv,) ``a``.
        """
        q = as_float_array(q, "q", (self.nq,))
        v = as_float_array(v, "v", (self.nv,))
        tau = self.generalized_force(actuator, root_wrench)
        prescribed = root_acceleration is not None
        if prescribed and not self.root_v.size:
            raise InvalidInputError("root_acceleration", "a fixed-root chain has no root")
        data, cms, cds = self._fd_setup(prescribed)
        if prescribed:
            # honoured on the constraint data, not on the model (pin 4.1)
            cds[len(cms) - 1].contact_acceleration_desired = pin.Motion(
                as_float_array(root_acceleration, "root_acceleration", (6,))
            )
        settings = pin.ProximalSettings(accuracy, FD_MU, FD_MAX_ITER)
        return pin.constraintDynamics(self.model, data, q, v, tau, cms, cds, settings).copy()

    def constraint_set(
        self, prescribed_root: bool = False
    ) -> tuple[pin.StdVec_RigidConstraintModel, pin.StdVec_RigidConstraintData]:
        """Fresh ``(constraint models, constraint datas)`` for ``constraintDynamics``: the
        closures and, with ``prescribed_root``, a 6-D root-world constraint
        (``"root_motion"``, last) whose desired acceleration the caller sets on its *data*
        (pin 4.1 ignores it on the model)."""
        cms = pin.StdVec_RigidConstraintModel()
        for cm in self.constraint_models:
            cms.append(world_aligned(self.model, cm))
        if prescribed_root:
            root = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D,
                self.model,
                self._root_joint_id,
                pin.SE3.Identity(),
                0,
                pin.SE3.Identity(),
                pin.ReferenceFrame.LOCAL,
            )
            root.name = "root_motion"
            cms.append(root)
        cds = pin.StdVec_RigidConstraintData()
        for cm in cms:
            cds.append(cm.createData())
        return cms, cds

    def _fd_setup(self, prescribed_root: bool):
        """``(data, constraint models, constraint datas)`` for constraintDynamics (cached)."""
        cache = self.__dict__.setdefault("_fd_cache", {})
        if prescribed_root not in cache:
            cms, cds = self.constraint_set(prescribed_root)
            data = self.model.createData()
            pin.initConstraintDynamics(self.model, data, cms, cds)
            cache[prescribed_root] = (data, cms, cds)
        return cache[prescribed_root]

    def actuator_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """(n_a, n_a) mass matrix in actuator space, root held: ``Gᵀ M G``, ``v = G q̇_a``."""
        q = as_float_array(q, "q", (self.nq,))
        jac = self._closure_jacobian(q)  # closures.closure_jacobian's, bit for bit
        basis, free = self._actuator_basis()
        # closures.complete_velocity of every column at once (jac @ e_k is jac's column k):
        # one LU for the n_a columns, equal to the column solves to rounding (~1e-16)
        basis[free] -= closures._solve_columns(jac[:, free], jac[:, self.actuated_v])
        mass = self._tree_mass(q)
        return basis.T @ mass @ basis

    def _actuator_basis(self) -> tuple[np.ndarray, np.ndarray]:
        """(nv, n_a) the unit actuator rates' columns of ``v`` (ones on ``actuated_v``; the
        completion fills the free rows) and the (nv,) mask of the free velocities."""
        basis = np.zeros((self.nv, self.n_actuated))
        basis[self.actuated_v, np.arange(self.n_actuated)] = 1.0
        free = np.ones(self.nv, dtype=bool)
        free[self.known_v] = False
        return basis, free

    def _tree_mass(self, q: np.ndarray) -> np.ndarray:
        """(nv, nv) the tree's whole mass matrix at ``q``: ``pin.crba``'s upper triangle
        mirrored (np.triu(mass) + np.triu(mass, 1).T's entries, copied)."""
        mass = pin.crba(self.model, self.data, q)
        lower = _lower_indices(self.nv)
        mass[lower] = mass.T[lower]
        return mass

    def _actuator_mass_matrices(self, qs: np.ndarray) -> np.ndarray:
        """(k, n_a, n_a) :meth:`actuator_mass_matrix` of each row of ``qs`` (k, nq), bit for
        bit: the closures' completions of the configurations in batched LUs of at most
        :data:`MASS_BATCH` (LAPACK's gesv on each system, as the single solve runs it; the
        batch's arrays bounded whatever k, a simulation's references being one per sample)
        under :func:`~itd_pin.model.closures._solve_columns`' guard; where a batch refuses any
        of its configurations, :meth:`actuator_mass_matrix` of each of them in turn (its
        errors)."""
        qs = as_float_array(qs, "qs", (None, self.nq))
        if len(qs) > MASS_BATCH:  # memory bounded: a run's references are one per sample
            return np.concatenate(
                [
                    self._actuator_mass_matrices(qs[i : i + MASS_BATCH])
                    for i in range(0, len(qs), MASS_BATCH)
                ]
            )
        basis, free = self._actuator_basis()
        lhs, rhs, masses = [], [], []
        for q in qs:
            jac = self._closure_jacobian(q)  # closures.closure_jacobian's, bit for bit
            lhs.append(jac[:, free])
            rhs.append(jac[:, self.actuated_v])
            masses.append(self._tree_mass(q))
        lhs, rhs = np.array(lhs), np.array(rhs)
        if lhs.ndim != 3 or lhs.shape[1] != lhs.shape[2] or lhs.shape[1] == 0:
            return np.array([self.actuator_mass_matrix(q) for q in qs])
        try:
            x = np.linalg.solve(lhs, rhs)
        except np.linalg.LinAlgError:
            return np.array([self.actuator_mass_matrix(q) for q in qs])
        if not np.all(closures.solved_columns(lhs, x, rhs)):  # _solve_columns' guard
            return np.array([self.actuator_mass_matrix(q) for q in qs])
        out = np.empty((len(qs), self.n_actuated, self.n_actuated))
        for i, mass in enumerate(masses):
            b = basis.copy()
            b[free] -= x[i]
            out[i] = b.T @ mass @ b
        return out
