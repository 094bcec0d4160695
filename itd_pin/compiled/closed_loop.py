"""The closed-chain core in C++: closure kinematics, completion, projection and closed-loop
inverse dynamics of any tree model with loop closures (:class:`CompiledClosedLoop`).

The Python reference it equals to 1e-12 relative (tests/test_compiled.py):
:mod:`itd_pin.model.closures` and :mod:`itd_pin.dynamics.closed_loop`; its inverse
dynamics return the reference's :class:`~itd_pin.numerics.force_system.ClosedLoopForces`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from itd_pin._validation import as_float_array
from itd_pin.compiled.extension import _fast_indices, _indices, _require_core
from itd_pin.exceptions import InvalidInputError, SingularityError
from itd_pin.numerics.force_system import ClosedLoopForces

_KINDS = {pin.ContactType.CONTACT_3D: 3, pin.ContactType.CONTACT_6D: 6}


class LoopClosures(Protocol):
    """What the compiled core reads of a model with loop closures: the tree and its closures
    (a :class:`~itd_pin.model.loader.ClosedLoopModel` is one). The core names no type of
    :mod:`itd_pin.model`: the chain's own dynamics run on it, so it sits below that folder
    (tests/test_layering.py)."""

    @property
    def model(self) -> pin.Model:
        """The ``pin.Model`` of the spanning tree."""

    @property
    def constraint_models(self) -> Iterable[pin.RigidConstraintModel]:
        """The loop closures (``CONTACT_3D`` or ``CONTACT_6D``)."""


class CompiledClosedLoop:
    """A Pinocchio tree model and its loop closures in the compiled core.

    Args:
        model: The ``pin.Model`` of the spanning tree.
        constraint_models: The loop closures as ``pin.RigidConstraintModel`` s
            (``CONTACT_3D``: anchor points coincide; ``CONTACT_6D``: anchor
            frames coincide), e.g. ``ClosedLoopModel.constraint_models``.

    Every joint type of Pinocchio's default collection is handled (the model crosses as
    Pinocchio serialises it; ``tests/test_compiled.py`` holds 15 types to the Python
    reference, composite and quaternion joints included).

    Raises:
        InvalidInputError: A constraint type the core does not handle (named), or a model
            Pinocchio cannot serialise into it (Pinocchio's message).
        CompiledCoreError: The extension is missing or mismatched.
    """

    def __init__(
        self, model: pin.Model, constraint_models: Iterable[pin.RigidConstraintModel]
    ) -> None:
        core = _require_core()
        if not isinstance(model, pin.Model):
            raise InvalidInputError("model", f"expected a pin.Model, got {type(model).__name__}")
        sizes, j1, m1, j2, m2 = [], [], [], [], []
        if not isinstance(constraint_models, Iterable):
            raise InvalidInputError("constraint_models", "expected pin.RigidConstraintModel s")
        for k, cm in enumerate(constraint_models):
            if not isinstance(cm, pin.RigidConstraintModel):
                raise InvalidInputError(
                    "constraint_models",
                    f"item {k} is a {type(cm).__name__}; the compiled core takes "
                    "pin.RigidConstraintModel loop closures (CONTACT_3D or CONTACT_6D)",
                )
            if cm.type not in _KINDS:
                raise InvalidInputError(
                    "constraint_models",
                    f"constraint {k} ({cm.name!r}) has type {cm.type}; the compiled core "
                    "handles CONTACT_3D (spherical) and CONTACT_6D (fixed) loops",
                )
            for jid in (cm.joint1_id, cm.joint2_id):
                if not 0 <= jid < model.njoints:
                    raise InvalidInputError(
                        "constraint_models",
                        f"constraint {k} ({cm.name!r}) names joint {jid}, the model has "
                        f"{model.njoints} joints",
                    )
            sizes.append(_KINDS[cm.type])
            j1.append(int(cm.joint1_id))
            j2.append(int(cm.joint2_id))
            m1.append(np.asarray(cm.joint1_placement.homogeneous, dtype=float))
            m2.append(np.asarray(cm.joint2_placement.homogeneous, dtype=float))
        try:
            # the binary archive: ~20x faster to write and read than saveToString's text
            buffer = pin.serialization.StreamBuffer()
            model.saveToBinary(buffer)
            self._core = core.ClosedLoopCore(bytes(buffer.tobytes()), sizes, j1, m1, j2, m2)
        except ValueError as exc:
            raise InvalidInputError("model", f"the compiled core cannot take it: {exc}") from None
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.n_constraints = self._core.n_constraints

    @classmethod
    def from_closed_loop_model(cls, clm: LoopClosures) -> CompiledClosedLoop:
        """The compiled twin of a :class:`~itd_pin.model.loader.ClosedLoopModel` (any
        :class:`LoopClosures`; cached on it)."""
        if not hasattr(clm, "__dict__") or not hasattr(clm, "constraint_models"):
            raise InvalidInputError("clm", f"expected a ClosedLoopModel, got {type(clm).__name__}")
        cached = clm.__dict__.get("_compiled")
        if cached is None or cached.model is not clm.model:
            cached = cls(clm.model, clm.constraint_models)
            clm.__dict__["_compiled"] = cached
        return cached

    # ------------------------------------------------------------ kinematics
    def closure_residual(self, q: ArrayLike) -> np.ndarray:
        """Stacked closure residuals, as :func:`itd_pin.model.closures.closure_residual`."""
        return self._core.residual(as_float_array(q, "q", (self.nq,)))

    def closure_jacobian(self, q: ArrayLike) -> np.ndarray:
        """(n_c, nv) closure Jacobian, as :func:`itd_pin.model.closures.closure_jacobian`."""
        return self._core.jacobian(as_float_array(q, "q", (self.nq,)))

    def closure_drift(self, q: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Acceleration drift, as :func:`itd_pin.model.closures.closure_drift`."""
        return self._core.drift(
            as_float_array(q, "q", (self.nq,)), as_float_array(v, "v", (self.nv,))
        )

    def frame_poses(self, qs: ArrayLike, frames: ArrayLike) -> np.ndarray:
        """(k, len(frames), 4, 4) world placements of the model's ``frames`` (ids) at each
        configuration of ``qs`` (k, nq): ``pin.forwardKinematics`` and
        ``pin.updateFramePlacement`` per row, bit for bit, in one call."""
        qs = as_float_array(qs, "qs", (None, self.nq))
        try:
            frames = np.asarray(frames, dtype=np.int64).ravel()
        except (TypeError, ValueError):
            raise InvalidInputError("frames", f"expected frame ids, got {frames!r}") from None
        if frames.size and (frames.min() < 0 or frames.max() >= self.model.nframes):
            raise InvalidInputError(
                "frames", f"frame ids must lie in [0, {self.model.nframes}), got {frames}"
            )
        out = np.empty((qs.shape[0], frames.size, 4, 4))
        self._core.frame_poses_into(qs, frames, out)
        return out

    def complete(
        self, q: ArrayLike, v: ArrayLike, a: ArrayLike, fixed_dofs: ArrayLike | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Complete ``v`` and ``a`` on the coordinates not in ``fixed_dofs``.

        As :func:`~itd_pin.model.closures.complete_velocity` followed by
        :func:`~itd_pin.model.closures.complete_acceleration`, in one call.

        Raises:
            SingularityError: The free columns of the closure Jacobian are rank deficient.
        """
        q = as_float_array(q, "q", (self.nq,))
        v = as_float_array(v, "v", (self.nv,))
        a = as_float_array(a, "a", (self.nv,))
        free = self._free(fixed_dofs)
        v, a, status = self._core.complete(q, v, a, free)
        if status:
            self._raise_singular(q, free)
        return v, a

    def project(
        self,
        q: ArrayLike,
        fixed_dofs: ArrayLike | None = None,
        tol: float = 1e-13,
        max_iter: int = 50,
    ) -> np.ndarray:
        """Projection onto the closures, as :func:`~itd_pin.model.closures.project_configuration`.

        Raises:
            ConvergenceError: The residual did not fall below ``tol``.
        """
        from itd_pin.exceptions import ConvergenceError

        q = as_float_array(q, "q", (self.nq,))
        q, res, ok = self._core.project(q, self._free(fixed_dofs), float(tol), int(max_iter))
        if not ok:
            raise ConvergenceError(
                "projection onto the loop closures did not converge",
                float(np.abs(res).max()),
                max_iter,
            )
        return q

    def project_free(
        self, q: np.ndarray, free: np.ndarray, tol: float, max_iter: int
    ) -> tuple[np.ndarray, bool]:
        """:meth:`project` on the ``free`` velocity indices (:meth:`free_coordinates`, int64)
        of a float64 ``q`` (nq,), checked in C++ only: for a caller projecting many
        configurations with the same free set (the same arithmetic, bit for bit).

        Returns:
            ``(q, converged)``: the projected configuration and whether the residual fell
            below ``tol``.
        """
        q, _, ok = self._core.project(q, free, tol, max_iter)
        return q, bool(ok)

    @property
    def has_project_sequence(self) -> bool:
        """Whether the extension has :meth:`project_sequence` (one built before it has not)."""
        return hasattr(self._core, "project_sequence")

    def project_sequence(
        self,
        q_start: np.ndarray,
        held_values: np.ndarray,
        held_q: np.ndarray,
        free: np.ndarray,
        free_q: np.ndarray,
        weights: np.ndarray,
        tol: float,
        max_iter: int,
        q_out: np.ndarray,
    ) -> int:
        """A sequence of configurations on the closures, each guessed from the last ones, in
        one call (``src/design_load.cpp``; the design load's, :mod:`itd_pin.design._load_forces`).

        Row ``k`` of ``q_out`` (n, nq): the coordinates ``held_q`` (int64 q indices) set to
        ``held_values[k]`` (n, len(held_q)), the rest closed from the polynomial through the
        last ``m = min(k, len(weights))`` rows (``weights[m - 1, :m] @ q_out[k - m : k]``;
        ``q_start`` at ``k = 0``) by up to three chord steps with the last factorised closure
        Jacobian on the ``free`` velocity indices (int64), while they contract, where they reach
        ``tol``, else by :meth:`project_free`'s Gauss-Newton (whose result's Jacobian is
        factorised next). Every ``free`` index must be a one-DOF vector-space joint's
        (revolute, prismatic), at q index ``free_q`` (the design load's ``_free_q`` reads them
        from the model). Checked in C++: shapes, ranges and finiteness, ``free_q[i]`` the q
        index of ``free[i]``'s one-DOF joint and none of them in ``held_q``, ``tol`` positive
        and finite; ``q_out`` C-contiguous float64.

        Returns:
            The first row not closed to ``tol`` (its configuration is not written), -1 when
            every row is.
        """
        return self._core.project_sequence(
            q_start, held_values, held_q, free, free_q, weights, tol, max_iter, q_out
        )

    def free_coordinates(self, fixed_dofs: ArrayLike) -> np.ndarray:
        """The velocity indices not in ``fixed_dofs`` (the passive coordinates a completion
        solves for, in order)."""
        fixed = _indices(fixed_dofs, "fixed_dofs", self.nv)
        mask = np.ones(self.nv, dtype=bool)
        mask[fixed] = False
        return np.flatnonzero(mask)

    _free = free_coordinates

    def singularity_error(self, q: ArrayLike, free: ArrayLike) -> SingularityError:
        """The error for closures whose Jacobian, restricted to the ``free`` columns, is
        rank deficient at ``q`` (the Python path's words, with the singular values)."""
        q, free = as_float_array(q, "q", (self.nq,)), _indices(free, "free", self.nv)
        if not free.size:
            raise InvalidInputError("free", "no free coordinates: nothing can be singular")
        s = np.linalg.svd(self._core.jacobian(q)[:, free], compute_uv=False)
        return SingularityError(
            "the closure Jacobian restricted to the free coordinates is rank deficient "
            f"(smallest singular value {s[-1]:.3e}, largest {s[0]:.3e}): the passive "
            "coordinates are not determined (singular configuration)",
            value=float(s[-1]),
            threshold=float(1e-10 * s[0]),
        )

    def _raise_singular(self, q: ArrayLike, free: ArrayLike) -> None:
        raise self.singularity_error(q, free)

    def complete_and_solve_batch_into(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        free: np.ndarray,
        actuated_v: np.ndarray,
        root_v: np.ndarray,
        actuator_out: np.ndarray,
        closure_out: np.ndarray,
        root_out: np.ndarray,
        tau_out: np.ndarray,
        residual_out: np.ndarray,
        tol: float,
    ) -> tuple[int, int]:
        """Complete the passive rates and solve the closed-loop inverse dynamics over N states
        (rows), into the caller's arrays: no Python per row (``src/closed_loop.cpp``).

        Row by row, as :meth:`complete` on the ``free`` coordinates followed by
        :meth:`inverse_dynamics`; it stops at the first row that fails. Shapes and index ranges
        are checked in C++; the arrays written must be C-contiguous float64 of the right shape.

        Args:
            q: (N, nq) configurations on the closures.
            v: (N, nv) velocities: the known entries in, completed out (written through).
            a: (N, nv) accelerations, as ``v``.
            free: The velocity indices completed (:meth:`free_coordinates`).
            actuated_v: The actuated velocity indices, n_a of them.
            root_v: The root's velocity indices (empty: the root is not solved for, 6 rows).
            actuator_out: (N, n_a) actuator forces, written.
            closure_out: (N, n_constraints) closure forces, written.
            root_out: (N, 6) root wrench, written.
            tau_out: (N, nv) tree torques, written.
            residual_out: (N,) residuals of the linear solve, written.
            tol: A row is solved when its residual is at most ``tol * max(1, |tau|)``.

        Returns:
            ``(singular, unsolved)``: the first row whose free closure Jacobian is rank
            deficient (raise :meth:`singularity_error` there) and the first row not solved
            to ``tol`` (raise with :func:`check_residual` on it), each -1 when none.
        """
        return self._core.complete_and_solve_batch_into(
            q,
            v,
            a,
            free,
            actuated_v,
            root_v,
            actuator_out,
            closure_out,
            root_out,
            tau_out,
            residual_out,
            tol,
        )

    # -------------------------------------------------------------- dynamics
    def inverse_dynamics(
        self,
        q: ArrayLike,
        v: ArrayLike,
        a: ArrayLike,
        actuated_v: ArrayLike,
        root_v: ArrayLike | None = None,
        tol: float = 1e-8,
    ) -> ClosedLoopForces:
        """Closed-loop inverse dynamics, as :func:`itd_pin.closed_loop_inverse_dynamics`.

        Shapes, finiteness and index ranges are checked in C++ (once, at the
        boundary); a failure is reported with the Python path's typed error.

        Returns:
            :class:`~itd_pin.numerics.force_system.ClosedLoopForces`.

        Raises:
            InvalidInputError: Bad shapes, NaN/inf, indices out of range.
            SingularityError: Singular system or a motion the actuators cannot produce.
        """
        act = _fast_indices(actuated_v, "actuated_v", self.nv)
        root = _fast_indices(root_v, "root_v", self.nv)
        # one output buffer, filled in C++: [actuator, closure, root wrench, tau, residual]
        out = np.empty(act.size + self.n_constraints + (root.size or 6) + self.nv + 1)
        try:
            ok = self._core.inverse_dynamics_into(q, v, a, act, root, tol, out)
        except (ValueError, TypeError):
            # the slow path names what was wrong, with the Python path's messages
            q = as_float_array(q, "q", (self.nq,))
            v = as_float_array(v, "v", (self.nv,))
            a = as_float_array(a, "a", (self.nv,))
            act = _indices(actuated_v, "actuated_v", self.nv)
            root = _indices(root_v, "root_v", self.nv)
            out = np.empty(act.size + self.n_constraints + (root.size or 6) + self.nv + 1)
            ok = self._core.inverse_dynamics_into(q, v, a, act, root, float(tol), out)
        j = act.size + self.n_constraints
        k = j + (root.size or 6)
        tau = out[k:-1]
        if not ok:
            check_residual(out[-1:], tau[None], tol)
        return _forces(out[: act.size], out[act.size : j], out[j:k], tau, float(out[-1]))

    def inverse_dynamics_batch(
        self,
        q: ArrayLike,
        v: ArrayLike,
        a: ArrayLike,
        actuated_v: ArrayLike,
        root_v: ArrayLike | None = None,
        tol: float = 1e-8,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Closed-loop inverse dynamics over N states (rows), one call.

        Args:
            q: (N, nq); v, a: (N, nv).

        Returns:
            ``(actuator (N, n_a), closure (N, n_c), root_wrench (N, 6), tau_tree (N, nv))``.
        """
        q = as_float_array(q, "q", (None, self.nq))
        n = q.shape[0]
        v = as_float_array(v, "v", (n, self.nv))
        a = as_float_array(a, "a", (n, self.nv))
        act = _indices(actuated_v, "actuated_v", self.nv)
        root = _indices(root_v, "root_v", self.nv)
        actuator, closure, wrench, tau, residual = self._core.inverse_dynamics_batch(
            q, v, a, act, root
        )
        check_residual(residual, tau, tol)
        return actuator, closure, wrench, tau


def _forces(actuator, closure, wrench, tau, residual):
    # the frozen dataclass without its __init__ (five object.__setattr__ calls, ~0.4 us of a
    # ~10 us single call: issue 24); the same fields (ClosedLoopForces has no __post_init__)
    out = object.__new__(ClosedLoopForces)
    out.__dict__.update(
        actuator=actuator, closure=closure, root_wrench=wrench, tau_tree=tau, residual=residual
    )
    return out


def check_residual(residual: np.ndarray, tau: np.ndarray, tol: float) -> None:
    """The Python path's checks on the closed-loop linear solve (same messages).

    Args:
        residual: (N,) residuals of the solve.
        tau: (N, nv) tree torques of the same rows.
        tol: A row is solved when its residual is at most ``tol * max(1, |tau|)``.

    Raises:
        SingularityError: At the first row not solved: singular (a residual that is not
            finite) or a motion the actuators and closures cannot produce.
    """
    bad = ~(residual <= tol * np.maximum(1.0, np.abs(tau).max(axis=1)))
    if not bad.any():
        return
    k = int(np.argmax(bad))
    if not np.isfinite(residual[k]):
        raise SingularityError(
            "closed-loop inverse dynamics: the actuator/closure system is singular"
        )
    raise SingularityError(
        f"closed-loop inverse dynamics: residual {residual[k]:.3e} — the motion cannot be "
        "produced by the given actuators and closures",
        value=float(residual[k]),
        threshold=tol,
    )
