r"""The plant: constrained forward dynamics of any closed chain, root fixed or moved by the hand.

A hand-held root (the ITD II's housing, a hand-held Gough–Stewart's base) is
moved by the hand and does not react to the actuators. Pinocchio's
``constraintDynamics`` (C++) solves the forward dynamics with

* the loop closures (3-D point or 6-D constraints, from the description's loops), and
* for a hand-held root, a 6-D constraint between the root joint and the world
  whose *desired acceleration* is the root's prescribed spatial acceleration —
  an exact formulation of a kinematically driven base (no huge-mass trick). In
  pin 4.1 it is honoured when set on the constraint **data**
  (``contact_acceleration_desired``); ``tests/test_plant.py`` checks it.

**Integration.** Runge–Kutta 4 in its Lie-group form (Munthe-Kaas): RK4 on
the increment ``θ`` of ``q = q₀ ⊕ θ`` (``pin.integrate``), whose rate is
``J(θ)⁻¹ v`` with ``J`` from ``pin.dIntegrate`` (on every joint whose
configuration is not Euclidean: free-flyers, spherical joints), and on ``v``;
fixed step (default 0.1 ms). The naive version (summing body velocities of
different stages) is only second order because of such joints. The forces are
held over a step (the controller's zero-order hold); within a step the dynamics
is smooth, so the fourth order applies (measured by ``benchmarks/bench_plant.py``);
an explicit, fixed step also keeps runs reproducible bit for bit.
``PlantConfig(method="rk3")`` takes Kutta's third-order tableau instead (the same
Munthe-Kaas form and half-step grid, three dynamics evaluations per step instead
of four; ``tests/test_plant_method.py`` measures both orders). At every stage
and at the step's end the root's coordinates are set to the prescribed
trajectory (exact, not integrated).

**Projection.** After every step ``q`` is projected onto the closures by
Gauss–Newton (root held) to ≤1e-12 m and ``v`` onto their tangent space (root
held; minimum norm, redundant closure rows allowed): Baumgarte stabilisation
alone drifts far beyond 1e-9 m. A step whose closure gap *before* projection
exceeds ``PlantConfig.max_drift`` means the step is too large for the motion:
the run stops with :class:`IntegrationError`.

**What comes from the robot.** The plant runs on a
:class:`~itd_pin.model.chain.ClosedChain`: its model, closures, actuated joints,
:class:`~itd_pin.model.chain.ActuatorLimits` (the stroke is checked every step)
and two hooks, ``chain.initial_state`` and ``chain.check_states`` (a robot with
a closed form overrides them). ``Plant(robot, config)`` accepts a chain or any
object with ``closed_chain(config) -> ClosedChain`` (the ITD II's ``Robot``
builds its chain from ``config.strut_model`` and ``config.params``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, finite_real
from itd_pin.compiled import CompiledPlantCore, check_backend
from itd_pin.exceptions import (
    ConvergenceError,
    InvalidInputError,
    ItdError,
    SingularityError,
    StrokeLimitError,
)
from itd_pin.model import closures
from itd_pin.model.chain import FD_MAX_ITER, FD_MU, ClosedChain
from itd_pin.simulation.engine import Stepper
from itd_pin.simulation.integrators import INTEGRATORS, combine, integrator
from itd_pin.state import BodyState, root_coordinates, root_coordinates_of

MAX_STEP = 1e-3
"""[s] largest plant step accepted: the 1 kHz control loop must be resolved."""

CHECK_BLOCK = 100
"""Steps between two checks of the states by :meth:`Plant.simulate` on the compiled plant
(``chain.check_states`` and the stroke, vectorised over the block; the Python plant checks
every step)."""

_BLOCK_CHECKS = True  # False: Plant.simulate checks every step on the compiled plant too (tests)

MIN_STEPS_PER_PERIOD = 20
"""A plant step must resolve the fastest base motion with at least this many steps per period."""

METHODS = tuple(INTEGRATORS)
"""``PlantConfig.method`` values (:data:`~itd_pin.simulation.integrators.INTEGRATORS`'s
names): classical Runge–Kutta 4 (four ``constraintDynamics`` calls per step) or Kutta's
third-order Runge–Kutta (three calls; docs/PLANT.md has the error of each), both in their
Lie-group (Munthe-Kaas) form on the same half-step grid."""


class IntegrationError(ItdError, RuntimeError):
    """The integration failed: non-finite state or a step too large for the motion.

    Attributes:
        time: [s] simulation time at which it happened.
    """

    def __init__(self, message: str, time: float) -> None:
        self.time = time
        super().__init__(f"t = {time:.6f} s: {message}")


class TrajectoryError(ItdError, ValueError):
    """The prescribed base motion returned an invalid state (NaN, wrong shape, ...).

    Attributes:
        time: [s] when.
    """

    def __init__(self, message: str, time: float) -> None:
        self.time = time
        super().__init__(f"base trajectory at t = {time:.6f} s: {message}")


@dataclass(frozen=True, eq=False)
class Friction:
    """Actuator friction: viscous plus smoothed Coulomb, optionally Stribeck.

    ``F_friction = -(viscous v + (coulomb + stribeck exp(-(v / stribeck_velocity)²))
    tanh(v / smoothing_velocity))`` on each actuator, ``v`` its joint velocity (a
    slider's relative to the base; :mod:`itd_pin.identification.friction` has the same
    model as regressor columns).

    Each coefficient is one number for every actuator or one per actuator (``(n_a,)``);
    the plant checks the size against its chain (:meth:`sized`).

    Attributes:
        viscous: [N s/m] (revolute: [N m s/rad]), scalar or (n_a,).
        coulomb: [N] ([N m]), scalar or (n_a,).
        smoothing_velocity: [m/s] ([rad/s]) velocity scale of the tanh (> 0).
        stribeck: [N] ([N m]) static friction in excess of Coulomb (default 0: none).
        stribeck_velocity: [m/s] ([rad/s]) velocity scale of the Stribeck decay (> 0).
    """

    viscous: np.ndarray = 2.0
    coulomb: np.ndarray = 0.2
    smoothing_velocity: float = 1e-3
    stribeck: np.ndarray = 0.0
    stribeck_velocity: float = 1e-2

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb", "stribeck"):
            value = getattr(self, name)
            try:
                arr = np.array(value, dtype=float)
            except (TypeError, ValueError):
                raise InvalidInputError(name, f"expected numbers, got {value!r}") from None
            if arr.ndim > 1 or not np.all(np.isfinite(arr)):
                raise InvalidInputError(
                    name, f"expected a finite number or one per actuator, got {value!r}"
                )
            if np.any(arr < 0):
                raise InvalidInputError(name, f"friction coefficients must be >= 0, got {arr}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not self.smoothing_velocity > 0:
            raise InvalidInputError(
                "smoothing_velocity", f"must be > 0 m/s, got {self.smoothing_velocity}"
            )
        if not self.stribeck_velocity > 0:
            raise InvalidInputError(
                "stribeck_velocity", f"must be > 0 m/s, got {self.stribeck_velocity}"
            )

    def sized(self, n: int) -> Friction:
        """The same friction with every coefficient as an (n,) array (one per actuator).

        Raises:
            InvalidInputError: a coefficient has another number of entries.
        """
        out = {}
        for name in ("viscous", "coulomb", "stribeck"):
            arr = getattr(self, name)
            if arr.ndim == 1 and arr.size != n:
                raise InvalidInputError(
                    name, f"{arr.size} coefficients for a chain with {n} actuators"
                )
            out[name] = np.broadcast_to(arr, (n,)).copy()
        return Friction(
            smoothing_velocity=self.smoothing_velocity,
            stribeck_velocity=self.stribeck_velocity,
            **out,
        )

    def force(self, actuator_velocity: np.ndarray) -> np.ndarray:
        """Friction force on each actuator [N or N m] for its velocity [m/s or rad/s]."""
        static = self.coulomb
        if self.stribeck.any():
            static = static + self.stribeck * np.exp(
                -((actuator_velocity / self.stribeck_velocity) ** 2)
            )
        return -(
            self.viscous * actuator_velocity
            + static * np.tanh(actuator_velocity / self.smoothing_velocity)
        )


@dataclass(frozen=True, eq=False)
class PlantConfig:
    """How faithful the plant is, and how it integrates.

    Attributes:
        strut_model: which of the robot's models is the plant, read by a robot that
            builds its chain from the config (the ITD II: ``"distributed"``, real strut
            inertia, or ``"lumped"``); a :class:`ClosedChain` has one model (the default;
            another name is refused).
        friction: actuator friction, or ``None`` for none.
        params: the plant's *true* parameters for such a robot (the ITD II: a perturbed
            copy of the controller's ``RobotParams``); ``None`` uses the robot's. For a
            :class:`ClosedChain`, pass the true chain to :class:`Plant` instead.
        step: [s] integration step (0 < step <= :data:`MAX_STEP`).
        projection_tol: [m] closure residual after projection.
        max_drift: [m] closure gap before projection above which a step is
            declared too large.
        backend: ``"compiled"`` (the RK4 + projection loop in :mod:`itd_pin._core`, for
            a hand-held root) or ``"python"`` (the reference it is tested against, to
            1e-12; a fixed root always runs here).
        method: the Runge–Kutta scheme (:data:`METHODS`): ``"rk4"`` (classical, fourth
            order, 4 dynamics evaluations per step) or ``"rk3"`` (Kutta's third order,
            3 evaluations: 25 % cheaper, error ≈ 8e-10 m at a 1 ms step on
            ``benchmarks/bench_plant.py``'s run against ≈ 1e-12 m for ``"rk4"``).
    """

    strut_model: str = "distributed"
    friction: Friction | None = None
    params: object = None
    step: float = 1e-4
    projection_tol: float = 1e-12
    max_drift: float = 1e-6
    backend: str = "compiled"
    method: str = "rk4"

    def __post_init__(self) -> None:
        check_backend(self.backend)
        integrator(self.method)
        if self.strut_model not in ("distributed", "lumped"):
            raise InvalidInputError(
                "strut_model", f"expected 'distributed' or 'lumped', got {self.strut_model!r}"
            )
        if finite_real(self.step) is None or not (0 < self.step <= MAX_STEP):
            raise InvalidInputError(
                "step",
                f"plant step must lie in (0, {MAX_STEP}] s, got {self.step} s "
                "(larger steps do not resolve the 1 kHz control loop)",
            )
        if self.friction is not None and not isinstance(self.friction, Friction):
            raise InvalidInputError("friction", "expected a Friction or None")
        for name in ("projection_tol", "max_drift"):
            value = getattr(self, name)
            if finite_real(value) is None or not value > 0:
                raise InvalidInputError(name, f"must be a finite number > 0 m, got {value!r}")


@dataclass(frozen=True, eq=False)
class PlantResult:
    """Time series of a plant run (rows = recorded instants).

    Attributes:
        time: (n,) [s].
        q: (n, nq), v: (n, nv) Pinocchio states.
        actuator_q: (n, n_a) [m or rad], actuator_v: (n, n_a) [m/s or rad/s] the actuated
            joints' positions and velocities (``slider_q``, ``slider_v``: their old names).
        tool_in_world: (n, 4, 4) tool poses.
        closure_residual: (n,) [m] largest closure gap after projection.
        forces: (n, n_a) [N or N m] actuator forces applied over the following step.
        status: ``"ok"`` or why the run stopped early.
        message: details for a non-ok status.
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    actuator_q: np.ndarray
    actuator_v: np.ndarray
    tool_in_world: np.ndarray
    closure_residual: np.ndarray
    forces: np.ndarray
    status: str = "ok"
    message: str = ""

    @property
    def slider_q(self) -> np.ndarray:
        """``actuator_q`` (deprecated name)."""
        return self.actuator_q

    @property
    def slider_v(self) -> np.ndarray:
        """``actuator_v`` (deprecated name)."""
        return self.actuator_v

    @property
    def ok(self) -> bool:
        """Whether the run reached its end."""
        return self.status == "ok"

    def max_closure_residual(self) -> float:
        """[m] largest closure gap over the run."""
        return float(self.closure_residual.max())


def actuator_kinds(chain: ClosedChain) -> tuple[str, ...]:
    """``"prismatic"`` or ``"revolute"`` for each of the chain's actuated joints."""
    model = chain.model
    names = [model.joints[model.getJointId(a)].shortname() for a in chain.actuated]
    # Pinocchio's one-DOF joints: JointModelRX/RY/RZ, RevoluteUnaligned, RUBX...; PX/PY/PZ,
    # PrismaticUnaligned
    return tuple("prismatic" if n.startswith("JointModelP") else "revolute" for n in names)


def plant_chain(robot, config: PlantConfig) -> ClosedChain:
    """The plant's :class:`ClosedChain` for ``robot``: the chain itself, or what a robot
    object returns from ``closed_chain(config)`` (the protocol :class:`Plant` accepts).

    Raises:
        InvalidInputError: neither; or robot-specific settings given for a bare chain.
    """
    if isinstance(robot, ClosedChain):
        if config.params is not None:
            raise InvalidInputError(
                "params",
                "a ClosedChain plant takes no params: build the true chain and pass it "
                "as Plant(true_chain, config)",
            )
        if config.strut_model != "distributed":
            raise InvalidInputError(
                "strut_model",
                f"{config.strut_model!r} names one of the ITD II's two models; a ClosedChain "
                "has one (build the chain of the model you mean)",
            )
        return robot
    provider = getattr(robot, "closed_chain", None)
    chain = provider(config) if callable(provider) else None
    if not isinstance(chain, ClosedChain):
        raise InvalidInputError(
            "robot",
            "expected a ClosedChain or an object whose closed_chain(config) returns one "
            f"(the ITD II's Robot), got {type(robot).__name__}",
        )
    return chain


class Plant:
    """Forward dynamics of a closed chain, its root fixed or moved along a prescribed motion.

    Args:
        robot: The plant's mechanism: a :class:`ClosedChain`, or a robot object that
            provides one through ``closed_chain(config)`` (the ITD II's ``Robot``; the
            plant may then differ from the controller's model through ``config``:
            strut model, true parameters).
        config: :class:`PlantConfig`.

    Attributes:
        chain: the plant's :class:`ClosedChain`.
        robot: the object the chain belongs to (``chain.owner``: the ITD II's ``Robot``
            built with the plant's parameters), else the chain.
        model, data, clm: its Pinocchio model, the plant's own data, the closures.
        constraint_models, constraint_datas: the closures (and the root's 6-D constraint
            for a hand-held root) as given to ``constraintDynamics``.
    """

    def __init__(self, robot, config: PlantConfig | None = None) -> None:
        self.config = config or PlantConfig()
        chain = plant_chain(robot, self.config)
        self.chain = chain
        self.robot = chain if chain.owner is None else chain.owner
        self.clm = chain.clm
        self.model = self.clm.model
        self.data = self.model.createData()
        self.hand_held = chain.root == "free"
        self.n_actuated = chain.n_actuated
        self._act_v = chain.actuated_v
        self._act_q = chain.actuated_q
        act = self._act_q
        self._act_q_view = act  # q[this]: the actuators' positions (a view where contiguous)
        if act is not None and act.size and np.array_equal(act, np.arange(act[0], act[-1] + 1)):
            self._act_q_view = slice(int(act[0]), int(act[-1]) + 1)
        self._known = chain.root_v  # v indices of the root, held by the projection
        self._stroke = chain.limits.position
        self._check_stroke = bool(np.isfinite(self._stroke).any())
        # the per-step fast test: inside the tightest range is inside every actuator's
        self._stroke_lo_max = float(np.max(self._stroke[:, 0], initial=-np.inf))
        self._stroke_hi_min = float(np.min(self._stroke[:, 1], initial=np.inf))
        # full-rank closures: one proximal iteration is exact; redundant rows (a planar
        # loop closed by a 3-D constraint) need the regularised iterations
        self._redundant = chain.closure_rank < self.clm.n_constraints
        prox = (1e-12, FD_MU, FD_MAX_ITER) if self._redundant else (1e-14, 1e-12, 1)
        self._prox = pin.ProximalSettings(*prox)
        self._theta_blocks = [
            slice(j.idx_v, j.idx_v + j.nv)
            for jid, j in enumerate(self.model.joints)
            if jid > 0 and j.nq != j.nv and not (self.hand_held and jid == chain._root_joint_id)
        ]
        self.constraint_models, self.constraint_datas = chain.constraint_set(self.hand_held)
        pin.initConstraintDynamics(
            self.model, self.data, self.constraint_models, self.constraint_datas
        )
        fr = self.config.friction
        self.friction = None if fr is None else fr.sized(self.n_actuated)
        self._core = None
        if self.config.backend == "compiled" and self.hand_held and not self._redundant:
            if fr is not None and fr.stribeck.any():
                raise InvalidInputError(
                    "friction",
                    "the compiled plant has no Stribeck term: use PlantConfig(backend='python')",
                )
            fr = self.friction
            self._core = CompiledPlantCore(
                self.model,
                self.clm.constraint_models,
                root_joint=chain._root_joint_id,
                actuated_v=self._act_v,
                step=self.config.step,
                friction=None if fr is None else (fr.viscous, fr.coulomb, fr.smoothing_velocity),
                projection_tol=self.config.projection_tol,
                max_drift=self.config.max_drift,
                proximal=prox,
                method=self.config.method,
            )

    @property
    def idx(self):
        """The owning robot's index maps (the ITD II's ``RobotIndices``), for analyses of it."""
        return getattr(self.robot, "indices", None)

    @property
    def compiled(self) -> CompiledPlantCore | None:
        """The compiled plant (:class:`~itd_pin.compiled.CompiledPlantCore`: the steps in
        :mod:`itd_pin._core`), or ``None`` where the steps run in Python."""
        return self._core

    @property
    def backend(self) -> str:
        """``"compiled"`` or ``"python"``: where the steps run (a fixed root, or redundant
        closure rows, always run in Python)."""
        return "python" if self._core is None else "compiled"

    # --------------------------------------------------------------- state
    def initial_state(
        self, tool: BodyState, base: BodyState | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` on the closures for a tool and base motion (their accelerations unused);
        ``base`` only for a hand-held root."""
        return self.chain.initial_state(tool, base if self.hand_held else None)

    def actuators(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Actuator positions [m or rad] and velocities of a state, in actuator order (the
        positions may be a view of ``q``)."""
        act = self._act_q_view
        qa = q[act] if act is not None else self.chain.actuator_positions(q)
        return qa, v[self._act_v]

    def _base(self, motion, t: float) -> tuple[np.ndarray, np.ndarray, pin.Motion]:
        try:
            state = motion.state(t)
            if not isinstance(state, BodyState) or state.batched:
                raise InvalidInputError("state", "motion.state(t) must return one BodyState")
        except InvalidInputError as exc:
            raise TrajectoryError(str(exc), t) from None
        return root_coordinates_of(state)

    def _set_base(self, q, v, base) -> None:
        if base is not None:
            q[self.chain.root_q] = base[0]
            v[self._known] = base[1]

    # ------------------------------------------------------------ dynamics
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
            self._prox,
        ).copy()

    def advance(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t: float,
        forces: np.ndarray,
        base_motion,
        n: int,
        grid=None,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """``n`` steps of :meth:`step` from ``t`` with the forces held (one compiled call).

        The base motion is evaluated once on the half-step grid of the ``n`` steps
        (vectorised where the motion has ``states(times)``), or taken from ``grid``:
        :meth:`base_grid` at ``t + step / 2 * arange(2 n + 1)``, precomputed by the caller.

        Returns:
            ``(q, v, closure_residual)`` at ``t + n step``.

        Raises:
            See :meth:`step`.
        """
        h = self.config.step
        qs, vs, res = np.empty((n, self.model.nq)), np.empty((n, self.model.nv)), np.empty(n)
        forces = np.asarray(forces, dtype=float)
        stopped = self.steps_into(q, v, t, forces, qs, vs, res, base_motion, grid)
        done = n if stopped is None else stopped[0]
        if done:
            self.chain.check_states(qs[:done], t + h * np.arange(1, done + 1))
        if stopped is not None:
            raise stopped[1]
        return qs[-1], vs[-1], float(res[-1])

    def steps_into(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t: float,
        forces: np.ndarray,
        out_q: np.ndarray,
        out_v: np.ndarray,
        out_r: np.ndarray,
        base_motion=None,
        grid=None,
    ) -> tuple[int, ItdError] | None:
        """``n = len(out_q)`` steps from ``(q, v)`` at ``t`` [s] with ``forces`` (n_a,) held,
        the states written into ``out_q`` (n, nq), ``out_v`` (n, nv) and their closure
        residuals into ``out_r`` (n,); the states are the caller's to check (the chain's
        ``check_states``, the stroke: :class:`~itd_pin.simulation.engine.Stepper`).

        Args:
            grid: the base motion on the steps' half-step grid (:meth:`base_grid` at
                ``t + step / 2 * arange(2 n + 1)``); ``None``: evaluated here from
                ``base_motion``.

        Returns:
            ``None`` when all ``n`` steps were done, else ``(steps done, the failing
            step's error)`` (the errors of :meth:`step`).
        """
        n, h = out_q.shape[0], self.config.step
        if self._core is None:
            for j in range(n):
                try:
                    q, v, residual = self.step(q, v, t + j * h, forces, base_motion)
                except _STEP_ERRORS as exc:
                    return j, exc
                out_q[j], out_v[j], out_r[j] = q, v, residual
            return None
        if grid is None:
            try:
                grid = self.base_grid(base_motion, t + 0.5 * h * np.arange(2 * n + 1))
            except TrajectoryError as exc:
                return 0, exc
        status, done, value = self._core.steps_into(q, v, forces, *grid, n, out_q, out_v, out_r)
        if not status:
            return None
        last = q if done == 0 else out_q[done - 1]
        return done, self.step_error(status, t + done * h, value, last)

    def base_grid(self, motion, times: np.ndarray):
        """The base's XYZQUAT (k, 7), body twist and spatial acceleration (k, 6) at ``times``.

        Pinocchio's free-flyer conventions (twist in the body frame, spatial acceleration).
        """
        states = getattr(motion, "states", None)
        if states is not None:
            try:
                batch = states(times)
            except InvalidInputError as exc:
                raise TrajectoryError(str(exc), float(times[0])) from None
            return root_coordinates(batch)
        rows = [self._base(motion, float(tk)) for tk in times]
        return (
            np.array([r[0] for r in rows]),
            np.array([r[1] for r in rows]),
            np.array([r[2].vector for r in rows]),
        )

    def step_error(self, status: int, t: float, value: float, q_last: np.ndarray) -> ItdError:
        """The Python plant's error for a compiled step that failed with ``status`` (1:
        non-finite state, 2: drift ``value`` [m], 3: projection residual ``value``, 4:
        singular closures at ``q_last``) at ``t`` [s]."""
        h = self.config.step
        if status == 1:
            return IntegrationError("non-finite state (the step is too large or the forces are)", t)
        if status == 2:
            return IntegrationError(
                f"the step drifted {value:.3e} m off the loop closures (limit "
                f"{self.config.max_drift:g} m): reduce PlantConfig.step (now {h:g} s)",
                t,
            )
        if status == 3:
            return ConvergenceError("projection onto the loop closures did not converge", value, 50)
        free = self._core.chain._free(self._known)
        try:
            self._core.chain._raise_singular(q_last, free)
        except SingularityError as exc:
            return exc
        raise AssertionError(f"unknown compiled step status {status}")  # pragma: no cover

    def step(
        self, q: np.ndarray, v: np.ndarray, t: float, forces: np.ndarray, base_motion=None
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """One Runge–Kutta step (``config.method``) of length ``config.step`` with the forces
        held; then projection.

        Args:
            q, v: the state (on the closures).
            t: [s] its time.
            forces: (n_a,) actuator forces, held over the step.
            base_motion: the hand-held root's motion (``state(t) -> BodyState``); ``None``
                for a fixed root.

        Returns:
            ``(q, v, closure_residual)`` at ``t + step``.

        Raises:
            IntegrationError: non-finite state, or the step drifted off the closures
                by more than ``config.max_drift`` (step too large).
            TrajectoryError: the base motion is invalid at a stage time.
        """
        if self._core is not None:
            return self.advance(q, v, t, forces, base_motion, 1)
        h = self.config.step
        q, v = q.copy(), v.copy()
        if self.hand_held:
            b_start = self._base_cached(base_motion, t)
            b_mid = self._base(base_motion, t + 0.5 * h)
            b_end = self._base(base_motion, t + h)
            self._last_base = (base_motion, t + h, b_end)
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
        (:mod:`~itd_pin.simulation.integrators`): stage ``i`` at ``q (+) h sum_j a_ij r_j``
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
        """``q`` onto the closures, ``v`` onto their tangent space (root held), checked."""
        gap = closures.closure_residual(self.clm, self.data, q_new)
        drift = float(np.abs(gap).max()) if gap.size else 0.0
        if drift > self.config.max_drift:
            raise IntegrationError(
                f"the step drifted {drift:.3e} m off the loop closures (limit "
                f"{self.config.max_drift:g} m): reduce PlantConfig.step (now "
                f"{self.config.step:g} s)",
                t,
            )
        q_new, gap = closures._project(
            self.clm, self.data, q_new, self._known, self.config.projection_tol, 50, res=gap
        )
        self.chain.check_states(q_new[None], np.array([t + self.config.step]))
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

    def _base_cached(self, motion, t: float):
        last = getattr(self, "_last_base", None)
        if last is not None and last[0] is motion and last[1] == t:
            return last[2]
        return self._base(motion, t)

    def check_stroke(self, q: np.ndarray, t: float, hint: str) -> None:
        """Raise :class:`StrokeLimitError` when an actuator left its position limits."""
        if not self._check_stroke:
            return
        stroke = self._stroke
        sq = q[self._act_q] if self._act_q is not None else self.chain.actuator_positions(q)
        if not (sq.min() >= self._stroke_lo_max and sq.max() <= self._stroke_hi_min):
            outside = (sq < stroke[:, 0]) | (sq > stroke[:, 1])
            if not outside.any():  # inside every actuator's own range after all
                return
            i = int(np.argmax(outside))
            raise StrokeLimitError(
                i, float(sq[i]), tuple(stroke[i]), hint=hint, actuator=self.chain.actuated[i],
                unit="m" if actuator_kinds(self.chain)[i] == "prismatic" else "rad",
            )  # fmt: skip

    def stroke_violation(self, qs: np.ndarray) -> int:
        """Row of the first configuration of ``qs`` (k, nq) with an actuator outside its
        position limits (:meth:`check_stroke` raises there), or -1: one vectorised pass."""
        if not self._check_stroke or not qs.shape[0]:
            return -1
        stroke = self._stroke
        if self._act_q is not None:
            sq = qs[:, self._act_q]
        else:
            sq = np.array([self.chain.actuator_positions(q) for q in qs])
        bad = np.flatnonzero(((sq < stroke[:, 0]) | (sq > stroke[:, 1])).any(axis=1))
        return int(bad[0]) if bad.size else -1

    # ------------------------------------------------------------- running
    def simulate(
        self,
        base_motion,
        forces,
        duration: float,
        q0: np.ndarray,
        v0: np.ndarray,
        record_every: int = 1,
        on_error: str = "raise",
    ) -> PlantResult:
        """Integrate from ``(q0, v0)`` at t = 0 for ``duration`` [s].

        Args:
            base_motion: the hand's motion of the root (``state(t) -> BodyState``);
                ``None`` for a fixed root.
            forces: actuator forces: a callable ``f(t, q, v) -> (n_a,)`` evaluated
                at the start of every step (held over it), or an (n_a,) constant.
            duration: [s] simulated time (a whole number of steps is run).
            q0, v0: initial state on the closures (see :meth:`initial_state`).
            record_every: keep every k-th step.
            on_error: ``"raise"`` (typed error) or ``"stop"`` (return what was
                computed, with ``status`` saying why it stopped).

        Raises:
            StrokeLimitError: an actuator left its position limits.
            IntegrationError, TrajectoryError: see :meth:`step`.
        """
        if on_error not in ("raise", "stop"):
            raise InvalidInputError("on_error", f"expected 'raise' or 'stop', got {on_error!r}")
        h = self.config.step
        if not (isinstance(duration, (int, float)) and np.isfinite(duration)):
            raise InvalidInputError(
                "duration", f"must be a finite number of seconds, got {duration!r}"
            )
        n_steps = round(duration / h)
        if n_steps < 1:
            raise InvalidInputError(
                "duration", f"must cover at least one step of {h:g} s, got {duration} s"
            )
        if not (isinstance(record_every, int) and record_every >= 1):
            raise InvalidInputError(
                "record_every", f"must be an integer >= 1, got {record_every!r}"
            )
        self.check_motion(base_motion)
        n_a = self.n_actuated
        force_fn = forces if callable(forces) else _constant_forces(forces, n_a)
        q = as_float_array(q0, "q0", (self.model.nq,)).copy()
        v = as_float_array(v0, "v0", (self.model.nv,)).copy()
        gap = closures.closure_residual(self.clm, self.data, q)
        residual = float(np.abs(gap).max()) if gap.size else 0.0
        # the base motion on the half-step grid, once for the run (compiled backend); an
        # invalid sample is reported by the step that reaches it
        grid = None
        if self._core is not None:
            try:
                grid = self.base_grid(base_motion, 0.5 * h * np.arange(2 * n_steps + 1))
            except TrajectoryError:
                grid = None
        block = CHECK_BLOCK if self._core is not None and _BLOCK_CHECKS else 1
        run = Stepper(self, n_steps, 1, h, block, _stroke_hint, base_motion=base_motion, grid=grid)
        shape = (n_a,)
        fast = self._core is not None  # the compiled plant reports a non-finite force below

        def force_of(k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
            f = force_fn(k * h, q, v)
            if not (fast and type(f) is np.ndarray and f.dtype == np.float64 and f.shape == shape):
                f = as_float_array(f, "forces", shape)
            return f

        fail = run.drive(force_of, q, v)
        status, message = "ok", ""
        if fail is not None:
            if not np.all(np.isfinite(run.F[fail.sample])):  # the force made the step fail
                as_float_array(run.F[fail.sample], "forces", shape)
            if on_error == "raise":
                raise fail.error
            status, message = type(fail.error).__name__, str(fail.error)
        # the records: every `every`-th state up to the failing step's start, or to the end
        last = fail.sample if fail is not None else n_steps - 1
        idx = np.arange(0, last + 1, record_every)
        states_q, states_v, res = run.states(q, v, residual, last)
        rec_t, rec_q, rec_v = list(idx * h), list(states_q[idx]), list(states_v[idx])
        rec_r, rec_f = list(res[idx]), list(run.F[idx])
        if fail is None:  # the final state, the last recorded force held
            rec_t.append(n_steps * h)
            rec_q.append(run.Q[-1, 0])
            rec_v.append(run.V[-1, 0])
            rec_r.append(float(run.R[-1, 0]))
            rec_f.append(rec_f[-1])
        return self._result(rec_t, rec_q, rec_v, rec_r, rec_f, status, message)

    def check_motion(self, base_motion) -> None:
        """Refuse a base motion that the plant step does not resolve (< 20 steps per period).

        Raises:
            InvalidInputError: the step is too large for the motion's highest frequency.
        """
        h = self.config.step
        fmax = float(getattr(base_motion, "max_frequency", 0.0))
        if fmax * h * MIN_STEPS_PER_PERIOD > 1.0:
            raise InvalidInputError(
                "step",
                f"step {h:g} s does not resolve the base motion's {fmax:g} Hz "
                f"(need step <= {1.0 / (MIN_STEPS_PER_PERIOD * fmax):.3g} s)",
            )

    def _result(self, rec_t, rec_q, rec_v, rec_r, rec_f, status, message) -> PlantResult:
        qs = np.array(rec_q)
        tool = np.empty((len(qs), 4, 4))
        fid = self.chain.tool_frame
        for k, qk in enumerate(qs):
            if fid is None:
                tool[k] = np.eye(4)
                continue
            pin.framesForwardKinematics(self.model, self.data, qk)
            tool[k] = self.data.oMf[fid].homogeneous
        vs = np.array(rec_v)
        act = np.array([self.actuators(qk, vk)[0] for qk, vk in zip(qs, vs, strict=True)])
        return PlantResult(
            time=np.array(rec_t),
            q=qs,
            v=vs,
            actuator_q=act.reshape(len(qs), self.n_actuated),
            actuator_v=vs[:, self._act_v],
            tool_in_world=tool,
            closure_residual=np.array(rec_r),
            forces=np.array(rec_f),
            status=status,
            message=message,
        )

    def pose_series(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, 4, 4) tool and root poses in the world of configurations ``qs`` (k, nq)
        (:meth:`poses` of each; on the compiled plant in one call, bit for bit)."""
        chain = self.chain
        if self._core is not None and qs.shape[0]:
            frames = [f for f in (chain.tool_frame, chain.root_frame) if f is not None]
            poses = self._core.chain.frame_poses(qs, frames)
            eye = np.broadcast_to(np.eye(4), (qs.shape[0], 4, 4))
            tool = poses[:, 0] if chain.tool_frame is not None else eye
            base = poses[:, -1] if chain.root_frame is not None else eye
            return np.ascontiguousarray(tool), np.ascontiguousarray(base)
        tool, base = np.empty((qs.shape[0], 4, 4)), np.empty((qs.shape[0], 4, 4))
        for k, q in enumerate(qs):
            tool[k], base[k] = self.poses(q)
        return tool, base

    def actuator_series(self, qs: np.ndarray, vs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, n_a) actuator positions and velocities of states ``qs``, ``vs`` (rows:
        :meth:`actuators`)."""
        if self._act_q is not None:
            qa = qs[:, self._act_q]
        else:
            qa = np.array([self.chain.actuator_positions(q) for q in qs]).reshape(
                qs.shape[0], self.n_actuated
            )
        return qa, vs[:, self._act_v]

    def poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(4, 4) tool and root poses in the world for configuration ``q`` (a fixed root:
        the identity; a chain without a tool frame: the identity for the tool)."""
        pin.forwardKinematics(self.model, self.data, q)
        chain = self.chain
        tool = (
            np.eye(4)
            if chain.tool_frame is None
            else pin.updateFramePlacement(self.model, self.data, chain.tool_frame).homogeneous
        )
        if chain.root_frame is None:
            return tool, np.eye(4)
        base = pin.updateFramePlacement(self.model, self.data, chain.root_frame).homogeneous
        return tool, base

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """[J] kinetic plus potential energy of the whole model (root included)."""
        return float(
            pin.computeKineticEnergy(self.model, self.data, q, v)
            + pin.computePotentialEnergy(self.model, self.data, q)
        )


_STEP_ERRORS = (
    IntegrationError,
    TrajectoryError,
    StrokeLimitError,
    SingularityError,
    ConvergenceError,
)
"""The errors of a failed step (:meth:`Plant.step`): a run stops on them."""


def _stroke_hint(t: float) -> str:
    """:meth:`Plant.simulate`'s hint on a stroke end at ``t`` [s]."""
    return f"the plant reached a stroke end at t = {t:.6f} s (check the forces)"


def _constant_forces(forces, n: int):
    f = as_float_array(forces, "forces", (n,))
    return lambda t, q, v: f
