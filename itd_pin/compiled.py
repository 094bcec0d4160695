"""The compiled closed-chain core: :mod:`itd_pin._core` (C++ on Pinocchio's API) from Python.

Generic over any tree model with loop closures: any number of 3-D (``spherical``)
and 6-D (``fixed``) loops, a free-flying or fixed root, any actuated set. The
mathematics is that of the Python reference, which stays the oracle
(``backend="python"``): :mod:`itd_pin.model.closures` (residuals, Jacobians,
drifts, completion) and :mod:`itd_pin.dynamics.closed_loop` (inverse dynamics).
``tests/test_compiled.py`` holds the two to 1e-12 relative.

The model crosses the boundary as the user's own ``pin.Model`` (its Boost
serialization string: no second model description), each loop as its two
anchors (parent joint id, placement in that joint's frame), read from the
``pin.RigidConstraintModel`` list that the loader built. Shapes and values are
checked here, once per call (or once per batch), with the Python path's errors; the core
checks again what it reads and writes through (``src/checks.hpp``: sizes, shapes, index
ranges, the call order; its private entry points included), raising
:class:`~itd_pin.exceptions.InvalidInputError` naming the argument, or
:class:`CompiledCoreError`. Arrays it reads that are not C-contiguous float64 (zero-stride
broadcasts included) are copied at the boundary; arrays it writes into must be.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError, ItdError, SingularityError
from itd_pin.numerics.force_system import ClosedLoopForces
from itd_pin.numerics.runge_kutta import Tableau, integrator

try:
    from itd_pin import _core
except ImportError as exc:  # pragma: no cover - a build without the extension
    _core = None
    _IMPORT_ERROR = str(exc)
else:
    _IMPORT_ERROR = ""

BACKENDS = ("compiled", "python")
"""``backend=`` values: the compiled core, or the Python reference (the oracle)."""

_KINDS = {pin.ContactType.CONTACT_3D: 3, pin.ContactType.CONTACT_6D: 6}


class CompiledCoreError(ItdError, RuntimeError):
    """The compiled core is missing or was built against another Pinocchio than the one loaded,
    or one of its entry points was called out of order (``acceleration`` or ``steps_into``
    before ``init_plant``), or while another thread's call on the same core runs."""


def check_backend(backend: str) -> str:
    """Validate a ``backend=`` argument.

    Raises:
        InvalidInputError: Not one of :data:`BACKENDS`.
    """
    if backend not in BACKENDS:
        raise InvalidInputError("backend", f"expected one of {BACKENDS}, got {backend!r}")
    return backend


def check_extension(module: object | None, name: str, import_error: str) -> object:
    """``module``, one of the package's compiled extensions, once it is known to be usable.

    Args:
        module: The imported extension, or ``None`` where its import failed.
        name: Its dotted name, for the message (e.g. ``"itd_pin._core"``).
        import_error: Why the import failed (the ``ImportError``'s message).

    Raises:
        CompiledCoreError: The extension is missing, or was built against another Pinocchio
            than the one loaded (the wheel's library has no versioned soname).
    """
    if module is None:
        raise CompiledCoreError(
            f"{name} is not built ({import_error}); reinstall with `pip install -e .` "
            "(needs a C++17 compiler), or pass backend='python'"
        )
    if module.pinocchio_version != pin.__version__:
        raise CompiledCoreError(
            f"{name} was built against Pinocchio {module.pinocchio_version} but "
            f"Pinocchio {pin.__version__} is loaded: rebuild with `pip install -e .`"
        )
    return module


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


def _require_core():
    return check_extension(_core, "itd_pin._core", _IMPORT_ERROR)


def _indices(value, name: str, nv: int) -> np.ndarray:
    idx = np.asarray([] if value is None else value)
    if idx.size and not np.issubdtype(idx.dtype, np.integer):
        raise InvalidInputError(name, f"expected integer v indices, got dtype {idx.dtype}")
    idx = idx.astype(np.int64).ravel()
    if idx.size and (idx.min() < 0 or idx.max() >= nv):
        raise InvalidInputError(name, f"indices must lie in [0, {nv}), got {idx}")
    return idx


def log3_batch(rotations: ArrayLike) -> np.ndarray:
    """(n, 3) ``pin.log3`` [rad] of (n, 3, 3) rotations, bit for bit, in one compiled call
    (a Python call per matrix costs about 0.7 µs)."""
    rot = np.ascontiguousarray(as_float_array(rotations, "rotations", (None, 3, 3)))
    out = np.empty((rot.shape[0], 3))
    _require_core().log3_into(rot, out)
    return out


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
        frames = np.asarray(frames, dtype=np.int64).ravel()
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
            _check_residual(out[-1:], tau[None], tol)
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
        _check_residual(residual, tau, tol)
        return actuator, closure, wrench, tau


_NO_INDICES = np.zeros(0, dtype=np.int64)


def _fast_indices(value, name: str, nv: int):
    """Integer index arrays pass straight to the core (it checks the range); others convert."""
    if value is None:
        return _NO_INDICES
    if type(value) is np.ndarray and value.dtype.kind in "iu":
        return value
    return _indices(value, name, nv)


def _forces(actuator, closure, wrench, tau, residual):
    return ClosedLoopForces(
        actuator=actuator, closure=closure, root_wrench=wrench, tau_tree=tau, residual=residual
    )


def _check_residual(residual: np.ndarray, tau: np.ndarray, tol: float) -> None:
    """The Python path's checks on the linear solve (same messages)."""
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


def _butcher(tableau: Tableau) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A tableau as the core takes it: ``c`` (s,), ``a`` (s, s) strictly lower triangular,
    ``b`` (s,), ``b_denominator``."""
    s = tableau.stages
    a = np.zeros((s, s))
    for i, row in enumerate(tableau.a, start=1):
        a[i, :i] = row
    c = np.array(tableau.c, dtype=float)
    return c, a, np.array(tableau.b, dtype=float), float(tableau.b_denominator)


class CompiledPlantCore:
    """The plant's Runge–Kutta + projection loop in the compiled core (see ``Plant``).

    Forward dynamics (``constraintDynamics``) of a closed chain whose free-flying
    root is driven along a prescribed motion: a 6-D root-world constraint whose
    desired acceleration is the root's spatial acceleration; a Lie-group (Munthe-Kaas)
    explicit Runge–Kutta of the integrator's tableau, whose coefficients the core takes, with
    the forces held; after every step the projection of ``q`` onto the closures and of ``v``
    onto their tangent space, root held.

    Args:
        model, constraint_models: as :class:`CompiledClosedLoop`.
        root_joint: id of the prescribed free-flyer root joint.
        actuated_v: v indices the forces act on.
        step: [s] Runge–Kutta step.
        friction: ``(viscous (n_a,), coulomb (n_a,), smoothing_velocity)`` or ``None``.
        projection_tol, max_drift: [m] as in ``PlantConfig``.
        proximal: ``(accuracy, mu, max_iter)`` of Pinocchio's proximal settings.
        method: a plant integrator's name (:data:`~itd_pin.numerics.runge_kutta.INTEGRATORS`,
            as ``PlantConfig.method``), or a
            :class:`~itd_pin.numerics.runge_kutta.Tableau`.

    Raises:
        InvalidInputError: an unknown ``method`` or a tableau the core refuses (more than 16
            stages), bad indices or friction arrays, a root that is not a free flyer.
    """

    def __init__(
        self,
        model: pin.Model,
        constraint_models: Iterable[pin.RigidConstraintModel],
        root_joint: int,
        actuated_v: ArrayLike,
        step: float,
        friction: tuple[ArrayLike, ArrayLike, float] | None = None,
        projection_tol: float = 1e-12,
        max_drift: float = 1e-6,
        proximal: tuple[float, float, int] = (1e-14, 1e-12, 1),
        method: str | Tableau = "rk4",
    ) -> None:
        tableau = method if isinstance(method, Tableau) else integrator(method)
        self.chain = CompiledClosedLoop(model, constraint_models)
        self.nq, self.nv = model.nq, model.nv
        act = _indices(actuated_v, "actuated_v", model.nv)
        if friction is None:
            visc, coul, smooth, on = np.zeros(act.size), np.zeros(act.size), 1.0, False
        else:
            visc, coul, smooth = friction
            visc = as_float_array(visc, "viscous", (act.size,))
            coul = as_float_array(coul, "coulomb", (act.size,))
            on = True
        self.n_actuated = act.size
        try:
            self.chain._core.init_plant(
                int(root_joint),
                act,
                visc,
                coul,
                float(smooth),
                on,
                float(step),
                float(projection_tol),
                float(max_drift),
                *map(float, proximal[:2]),
                int(proximal[2]),
                *_butcher(tableau),
            )
        except InvalidInputError as exc:  # the core's checks (src/checks.hpp), by argument
            if exc.argument == "tableau":
                raise InvalidInputError("method", f"{tableau.name!r}: {exc.message}") from None
            raise
        self.step = float(step)
        # the raw call, for a caller that allocates and validates once per run (the
        # closed loop): (q, v, forces, root_q, root_v, root_acc, n, Q, V, res) ->
        # (status, steps done, value), as steps() below
        self.steps_into = self.chain._core.steps_into

    def closed_loop_into(self, *args: object) -> tuple[int, int, int, float]:
        """The closed loop of ``simulate()`` (PD + feed-forward + clip, then the steps) over a
        block of samples on this plant, into the caller's arrays (``ClosedLoopCore::closed_loop``
        in ``src/plant.cpp`` says the arguments; the stepping engine,
        :mod:`itd_pin.simulation.engine`, calls it)."""
        return self.chain._core.closed_loop_into(*args)

    def steps(
        self,
        q: np.ndarray,
        v: np.ndarray,
        forces: np.ndarray,
        root_q: np.ndarray,
        root_v: np.ndarray,
        root_acc: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int, float]:
        """``n = len(root_q) // 2`` steps from ``(q, v)`` with ``forces`` held.

        Args:
            q, v: the start state (on the closures). Not re-validated: the caller
                (``Plant``) checks its inputs once per run.
            forces: (n_a,) [N].
            root_q: (2n+1, 7) the root's XYZQUAT on the half-step grid;
            root_v, root_acc: (2n+1, 6) its body twist and spatial acceleration (local).

        Returns:
            ``(Q (k, nq), V (k, nv), residual (k,), status, failed, value)`` with ``k``
            the steps completed; ``status`` 0 when all ``n`` were.
        """
        n = (root_q.shape[0] - 1) // 2
        if n < 1:
            raise InvalidInputError(
                "root_q", f"the half-step grid needs 2 n + 1 >= 3 rows, got {root_q.shape[0]}"
            )
        qs, vs, res = np.empty((n, self.nq)), np.empty((n, self.nv)), np.empty(n)
        status, done, value = self.chain._core.steps_into(
            q, v, forces, root_q, root_v, root_acc, n, qs, vs, res
        )
        if done < n:
            qs, vs, res = qs[:done], vs[:done], res[:done]
        return qs, vs, res, status, done, value
