r"""The plant: constrained forward dynamics of any closed chain, root fixed or moved by the hand.

A hand-held root (the ITD II's housing, a hand-held Gough–Stewart's base) is
moved by the hand and does not react to the actuators. Pinocchio's
``constraintDynamics`` (C++) solves the forward dynamics with

* the loop closures (3-D point or 6-D constraints, from the description's loops), and
* for a hand-held root, a 6-D constraint between the root joint and the world
  whose *desired acceleration* is the root's prescribed spatial acceleration —
  an exact formulation of a kinematically driven base (no huge-mass trick). In
  pin 4.1 it is honoured when set on the constraint **data**
  (``contact_acceleration_desired``); ``tests/simulation/test_plant.py`` checks it.

**Integration.** Runge–Kutta 4 in its Lie-group form (Munthe-Kaas): RK4 on
the increment ``θ`` of ``q = q₀ ⊕ θ`` (``pin.integrate``), whose rate is
``J(θ)⁻¹ v`` with ``J`` from ``pin.dIntegrate`` (on every joint whose
configuration is not Euclidean: free-flyers, spherical joints), and on ``v``;
fixed step (default 1 ms, ``plant_config.DEFAULT_STEP``). The naive version
(summing body velocities of different stages) is only second order because of
such joints. The forces are
held over a step (the controller's zero-order hold); within a step the dynamics
is smooth, so the fourth order applies (measured by ``benchmarks/bench_plant.py``);
an explicit, fixed step also keeps runs reproducible bit for bit.
``PlantConfig(method="rk3")`` takes Kutta's third-order tableau instead (the same
Munthe-Kaas form and half-step grid, three dynamics evaluations per step instead
of four; ``tests/simulation/test_plant_method.py`` measures both orders). At every stage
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
builds its chain from ``config.chain_options``: ``"strut_model"`` and ``"params"``).

Over 500 lines because the plant's public stepping surface is one class: its construction,
the steps on either backend and what the engine and the loop ask of it (the base grid,
the compiled block call, a compiled step's error) share its state; the Python steps
(:mod:`~itd_pin.simulation.python_steps`) and the readout
(:mod:`~itd_pin.simulation.readout`) are its own modules.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array
from itd_pin.compiled import CompiledPlantCore
from itd_pin.exceptions import (
    ConvergenceError,
    InvalidInputError,
    ItdError,
    SingularityError,
    StrokeLimitError,
)
from itd_pin.model import closures
from itd_pin.model.chain import FD_MAX_ITER, FD_MU, ClosedChain
from itd_pin.motion import Motion
from itd_pin.numerics.formulations import DEFAULT_FORMULATION
from itd_pin.simulation import engine
from itd_pin.simulation.adaptive import adaptive_scheme
from itd_pin.simulation.engine import Stepper, check_block
from itd_pin.simulation.friction import Friction
from itd_pin.simulation.hand import SampledMotion
from itd_pin.simulation.plant_config import (
    MAX_STEP,
    METHODS,
    MIN_STEPS_PER_PERIOD,
    IntegrationError,
    PlantConfig,
    PlantResult,
    TrajectoryError,
    actuator_kinds,
    plant_chain,
)
from itd_pin.simulation.python_steps import PythonSteps
from itd_pin.simulation.readout import PlantReadout
from itd_pin.simulation.stiffness import check_step
from itd_pin.state import BodyState, root_coordinates

if TYPE_CHECKING:
    from itd_pin.control.controller import Plan


class Plant(PythonSteps, PlantReadout):
    """Forward dynamics of a closed chain, its root fixed or moved along a prescribed motion.

    Args:
        robot: The plant's mechanism: a :class:`ClosedChain`, or a robot object that
            provides one through ``closed_chain(config)`` (the ITD II's ``Robot``; the
            plant may then differ from the controller's model through ``config``:
            strut model, true parameters).
        config: :class:`PlantConfig`.
        stepping: ``False`` for a plant built only to be linearised (the frequency
            analysis): its step is never taken, so the friction's stability guard waits
            until a step is (a plant that never steps is not refused for its step), and
            the compiled plant is built at its first use.

    Raises:
        InvalidInputError: (``step``) friction whose fastest rate makes the fixed step
            unstable (:func:`~itd_pin.simulation.stiffness.check_step`): at construction,
            or with ``stepping=False`` at the first step.

    Attributes:
        chain: the plant's :class:`ClosedChain`.
        robot: the object the chain belongs to (``chain.owner``: the ITD II's ``Robot``
            built with the plant's parameters), else the chain.
        model, data, clm: its Pinocchio model, the plant's own data, the closures.
        constraint_models, constraint_datas: the closures (and the root's 6-D constraint
            for a hand-held root) as given to ``constraintDynamics``.
        proximal: its ``pin.ProximalSettings`` (one exact iteration for full-rank closures,
            regularised iterations for redundant rows).
        formulation: the forward dynamics its steps run: ``config.formulation``, or where
            that is ``None`` (the default) the member of
            :data:`~itd_pin.numerics.formulations.DEFAULT_FORMULATION` for its backend
            (:meth:`acceleration`, Python's, runs ``constraintDynamics`` unless
            ``config.formulation`` says ``"reduced"``: the linearisation reads it beside
            Pinocchio's constraint-dynamics derivatives).
    """

    def __init__(
        self,
        robot: ClosedChain | object,
        config: PlantConfig | None = None,
        *,
        stepping: bool = True,
    ) -> None:
        self.config = config or PlantConfig()
        chain = plant_chain(robot, self.config)
        self.chain = chain
        self.robot = chain if chain.owner is None else chain.owner
        self.clm = chain.clm
        self.model = self.clm.model
        self.data = self.model.createData()
        self.hand_held = chain.root == "free"
        if self.hand_held and adaptive_scheme(self.config.method) is not None:
            raise InvalidInputError(
                "method",
                f"{self.config.method!r} (adaptive) takes a fixed root only: a hand-held "
                "root's motion is sampled on the fixed steps' grid",
            )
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
        self.proximal = pin.ProximalSettings(*prox)
        self._theta_blocks = [
            slice(j.idx_v, j.idx_v + j.nv)
            for jid, j in enumerate(self.model.joints)
            if jid > 0 and j.nq != j.nv and not (self.hand_held and jid == chain.root_joint_id)
        ]
        self.constraint_models, self.constraint_datas = chain.constraint_set(self.hand_held)
        pin.initConstraintDynamics(
            self.model, self.data, self.constraint_models, self.constraint_datas
        )
        fr = self.config.friction
        self.friction = None if fr is None else fr.sized(self.n_actuated)
        # a fixed step the friction makes unstable chatters silently: refused (before any
        # work, or for a plant built only to be linearised at its first step)
        self._step_unchecked = not stepping
        if stepping:
            check_step(chain, self.friction, self.config.step, self.config.method)
        self._built_core: CompiledPlantCore | None = None
        self._core_args: dict | None = None  # the compiled plant not built yet
        compiled = self.config.backend == "compiled" and self.hand_held and not self._redundant
        self.formulation = (
            self.config.formulation or DEFAULT_FORMULATION["compiled" if compiled else "python"]
        )
        if compiled:
            if fr is not None and fr.stribeck.any():
                raise InvalidInputError(
                    "friction",
                    "the compiled plant has no Stribeck term: use PlantConfig(backend='python')",
                )
            fr = self.friction
            self._core_args = {
                "root_joint": chain.root_joint_id,
                "actuated_v": self._act_v,
                "step": self.config.step,
                "friction": None if fr is None else (fr.viscous, fr.coulomb, fr.smoothing_velocity),
                "projection_tol": self.config.projection_tol,
                "max_drift": self.config.max_drift,
                "proximal": prox,
                "method": self.config.method,
                "formulation": self.formulation,
            }
            if stepping:  # built now; a plant built only to be linearised: at its first use
                self._build_core()

    def _build_core(self) -> None:
        # the core first, then the arguments dropped: a build that raises leaves the plant
        # as it was (compiled, its next use building again and raising again, never the
        # Python steps in its place); the arguments read once, so a thread that finds them
        # dropped meanwhile (another thread's build done) keeps that build
        args = self._core_args
        if args is None:
            return
        self._built_core = CompiledPlantCore(self.model, self.clm.constraint_models, **args)
        self._core_args = None

    @property
    def _core(self) -> CompiledPlantCore | None:
        """The compiled plant, or ``None`` where the steps run in Python; a plant built with
        ``stepping=False`` builds it at its first use (a linearisation never steps: a design
        evaluation's frequency response saves the core's ~0.6 ms)."""
        if self._core_args is not None:
            self._build_core()
        return self._built_core

    @property
    def idx(self) -> object | None:
        """The owning robot's own map of the plant's coordinates (its ``indices``: which
        entries of ``q`` and ``v`` belong to which of its bodies and joints), for analyses
        written for that robot; ``None`` for a chain without an owner, or an owner without
        one."""
        return getattr(self.robot, "indices", None)

    @property
    def compiled(self) -> CompiledPlantCore | None:
        """The compiled plant (:class:`~itd_pin.compiled.plant.CompiledPlantCore`: the steps in
        :mod:`itd_pin._core`), or ``None`` where the steps run in Python."""
        return self._core

    @property
    def backend(self) -> str:
        """``"compiled"`` or ``"python"``: where the steps run (a fixed root, or redundant
        closure rows, always run in Python)."""
        return "python" if self._built_core is None and self._core_args is None else "compiled"

    # --------------------------------------------------------------- state
    def _check_step_once(self) -> None:
        """The friction's stability guard of a plant built with ``stepping=False``, at its
        first step (:func:`~itd_pin.simulation.stiffness.check_step`)."""
        if self._step_unchecked:
            check_step(self.chain, self.friction, self.config.step, self.config.method)
            self._step_unchecked = False

    def initial_state(
        self, tool: BodyState, base: BodyState | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` on the closures for a tool and base motion (their accelerations unused);
        ``base`` only for a hand-held root."""
        return self.chain.initial_state(tool, base if self.hand_held else None)

    # ------------------------------------------------------------ dynamics
    def step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t: float,
        forces: np.ndarray,
        base_motion: Motion | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """One Runge–Kutta step (``config.method``) of length ``config.step`` with the forces
        held, then the projection onto the closures: :meth:`advance` with ``n = 1``.

        Args:
            q, v: the state (on the closures).
            t: [s] its time.
            forces: (n_a,) actuator forces, held over the step.
            base_motion: the hand-held root's motion (``state(t) -> BodyState``); ``None``
                for a fixed root.

        Returns:
            ``(q, v, closure_residual)`` at ``t + step``.

        Raises:
            See :meth:`advance`.
        """
        return self.advance(q, v, t, forces, base_motion, 1)

    def advance(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t: float,
        forces: np.ndarray,
        base_motion: Motion | None,
        n: int,
        grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """``n`` steps from ``t`` [s] with the forces held (one compiled call), on the
        stepping engine (:class:`~itd_pin.simulation.engine.Stepper`: one sample of ``n``
        steps, its states checked by the chain's ``check_states`` at every step). The
        stroke is left to the runs (:meth:`simulate`, :func:`~itd_pin.simulation.loop.simulate`)
        as before: a caller may step a chain through its stroke ends (a dynamics comparison).

        The base motion is evaluated once on the half-step grid of the ``n`` steps
        (vectorised where the motion has ``states(times)``), or taken from ``grid``:
        :meth:`base_grid` at ``t + step / 2 * arange(2 n + 1)``, precomputed by the caller.

        Returns:
            ``(q, v, closure_residual)`` at ``t + n step``.

        Raises:
            IntegrationError: non-finite state, or a step drifted off the closures by more
                than ``config.max_drift`` (step too large).
            TrajectoryError: the base motion is invalid at a stage time.
            StrokeLimitError, SingularityError: the chain's ``check_states`` refused a state.
        """
        self._check_step_once()
        h = self.config.step
        forces = np.asarray(forces, dtype=float)
        run = Stepper(
            self, 1, n, n * h, 1, _limit_hint(self.chain), base_motion=base_motion, grid=grid,
            start=t, stroke=False,
        )  # fmt: skip
        failure = run.drive(lambda k, q, v: forces, q, v)
        if failure is not None:
            raise failure.error
        return run.Q[0, -1], run.V[0, -1], float(run.R[0, -1])

    def steps_into(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t: float,
        forces: np.ndarray,
        out_q: np.ndarray,
        out_v: np.ndarray,
        out_r: np.ndarray,
        base_motion: Motion | None = None,
        grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> tuple[int, ItdError] | None:
        """``n = len(out_q)`` steps from ``(q, v)`` at ``t`` [s] with ``forces`` (n_a,) held,
        the states written into ``out_q`` (n, nq), ``out_v`` (n, nv) and their closure
        residuals into ``out_r`` (n,); the states are the caller's to check (the chain's
        ``check_states``, the stroke: :class:`~itd_pin.simulation.engine.Stepper`).

        Args:
            grid: the base motion on the steps' half-step grid (:meth:`base_grid` at
                ``t + step / 2 * arange(2 n + 1)``), which both backends' steps read;
                ``None``: evaluated here from ``base_motion``, once for the ``n`` steps.

        Returns:
            ``None`` when all ``n`` steps were done, else ``(steps done, the failing
            step's error)`` (the errors of :meth:`step`).
        """
        self._check_step_once()
        n, h = out_q.shape[0], self.config.step
        if grid is None and self.hand_held:
            try:
                grid = self.base_grid(base_motion, t + 0.5 * h * np.arange(2 * n + 1))
            except TrajectoryError as exc:
                return 0, exc
        if self._core is None:
            for j in range(n):
                rows = None if grid is None else tuple(g[2 * j : 2 * j + 3] for g in grid)
                try:
                    q, v, residual = self._python_step(q, v, t + j * h, forces, rows)
                except _STEP_ERRORS as exc:
                    return j, exc
                out_q[j], out_v[j], out_r[j] = q, v, residual
            return None
        status, done, value = self._core.steps_into(q, v, forces, *grid, n, out_q, out_v, out_r)
        if not status:
            return None
        last = q if done == 0 else out_q[done - 1]
        return done, self.step_error(status, t + done * h, value, last)

    def base_grid(
        self, motion: Motion, times: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The base's XYZQUAT (k, 7), body twist and spatial acceleration (k, 6) at ``times``.

        Pinocchio's free-flyer conventions (twist in the body frame, spatial acceleration);
        a :class:`~itd_pin.simulation.hand.SampledMotion` gives its kept states' (the hand's
        motion evaluated once per run).
        """
        if isinstance(motion, SampledMotion):
            try:
                return motion.root_coordinates(times)
            except InvalidInputError as exc:
                raise TrajectoryError(str(exc), float(times[0])) from None
        states = getattr(motion, "states", None)
        if states is not None:
            try:
                batch = states(times)
            except InvalidInputError as exc:
                raise TrajectoryError(str(exc), float(times[0])) from None
            return root_coordinates(batch)
        rows = []
        for tk in times:
            try:
                state = motion.state(float(tk))
                if not isinstance(state, BodyState) or state.batched:
                    raise InvalidInputError("state", "motion.state(t) must return one BodyState")
            except InvalidInputError as exc:
                raise TrajectoryError(str(exc), float(tk)) from None
            rows.append(state)
        return root_coordinates(BodyState.stack(rows))

    def grid_times(self, steps: int) -> np.ndarray | None:
        """[s] The half-step grid ``step / 2 * arange(2 steps + 1)`` of a run of ``steps``
        plant steps from t = 0, where the steps of either backend read the hand's motion
        (:meth:`base_grid` at these times, evaluated once per run); ``None`` for a fixed
        root (no base motion)."""
        if not self.hand_held:
            return None
        return 0.5 * self.config.step * np.arange(2 * steps + 1)

    def closed_loop_block(
        self,
        run: Stepper,
        plan: Plan,
        gains: tuple[np.ndarray, np.ndarray],
        clip: np.ndarray | None,
        fpd: np.ndarray,
    ) -> Callable[[np.ndarray, np.ndarray, int, int], tuple[int, int, int, float]] | None:
        """The closed loop with ideal encoders (PD + feed-forward, the clip, the steps) over
        a block of samples in one compiled call, for :meth:`Stepper.drive_native
        <itd_pin.simulation.engine.Stepper.drive_native>`: ``block(q, v, k0, k1) ->
        (status, sample, steps done in it, value)`` writes samples ``k0 .. k1 - 1`` into
        ``run``'s arrays and the PD part of each force into ``fpd`` (n + 1, n_a); ``None``
        where this plant cannot (the Python plant, no base grid in ``run``, actuators
        without joint coordinates): the caller steps sample by sample.

        Args:
            run: the run's :class:`~itd_pin.simulation.engine.Stepper` (its grid: the base
                on :meth:`grid_times`).
            plan: the controller's plan (per sample: ``q_d``, ``qd_d``, ``feedforward``,
                ``mass_matrix``).
            gains: ``(kp, kd)`` the PD's gains (``Controller.pd_gains``).
            clip: (n_a,) [N or N m] the force limit, or ``None``: no clip.
            fpd: (n + 1, n_a) the PD forces' record, written by the call.
        """
        self._check_step_once()
        chain = self.chain
        if self._core is None or run.grid is None or chain.actuated_q is None:
            return None
        n, s, na = run.n, run.substeps, self.n_actuated

        def rows(x):
            return np.ascontiguousarray(x, dtype=float)

        mass = rows(plan.mass_matrix).reshape(-1, na)
        q_d, qd_d, ff = rows(plan.q_d), rows(plan.qd_d), rows(plan.feedforward)
        kp, kd = gains
        bound = np.full(na, np.inf)
        if clip is not None:
            bound[:] = clip
        act_q, act_v = (
            np.ascontiguousarray(i, dtype=np.int64) for i in (chain.actuated_q, chain.actuated_v)
        )
        flat = (run.Q.reshape(n * s, -1), run.V.reshape(n * s, -1), run.R.reshape(n * s))
        call, grid, forces = self._core.closed_loop_into, run.grid, run.F

        def block(q, v, k0: int, k1: int):
            return call(
                q, v, k0, k1, n, s, mass, q_d, qd_d, ff, kp, kd, bound, act_q, act_v,
                *grid, *flat, forces, fpd,
            )  # fmt: skip

        return block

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
        if status == 4:
            chain = self._core.chain
            return chain.singularity_error(q_last, chain.free_coordinates(self._known))
        raise AssertionError(f"unknown compiled step status {status}")  # pragma: no cover

    # ------------------------------------------------------------- running
    def simulate(
        self,
        base_motion: Motion | None,
        forces: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | np.ndarray,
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
        n_steps = self._run_length(duration, record_every, on_error)
        self.check_motion(base_motion)
        h, n_a = self.config.step, self.n_actuated
        force_fn = forces if callable(forces) else _constant_forces(forces, n_a)
        q = as_float_array(q0, "q0", (self.model.nq,)).copy()
        v = as_float_array(v0, "v0", (self.model.nv,)).copy()
        gap = closures.closure_residual(self.clm, self.data, q)
        residual = float(np.abs(gap).max()) if gap.size else 0.0
        # the base motion on the half-step grid, once for the run (either backend's steps
        # read its rows); an invalid sample is reported by the step that reaches it
        grid = None
        times = self.grid_times(n_steps)
        if times is not None:
            try:
                grid = self.base_grid(base_motion, times)
            except TrajectoryError:
                grid = None
        run = Stepper(
            self,
            n_steps,
            1,
            h,
            check_block(self),
            _limit_hint(self.chain),
            base_motion=base_motion,
            grid=grid,
        )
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
        return self._records(run, fail, q, v, residual, record_every, status, message)

    def run(
        self,
        base_motion: Motion | None,
        forces: Callable[[float], np.ndarray] | np.ndarray,
        duration: float,
        q0: np.ndarray,
        v0: np.ndarray,
        record_every: int = 1,
    ) -> PlantResult:
        """The open-loop run of :class:`~itd_pin.simulation.protocol.RunnablePlant`:
        :meth:`simulate` with ``forces`` a function of time ``f(t) -> (n_a,)`` [N or N m]
        (or a constant), held over each step."""
        force_fn = (lambda t, q, v: forces(t)) if callable(forces) else forces
        return self.simulate(base_motion, force_fn, duration, q0, v0, record_every)

    def _run_length(self, duration: float, record_every: int, on_error: str) -> int:
        """:meth:`simulate`'s settings checked: the number of steps of ``duration`` [s]."""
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
        return n_steps

    def _records(
        self, run: Stepper, fail, q, v, residual: float, every: int, status: str, message: str
    ) -> PlantResult:
        """The records of a run: every ``every``-th state up to the failing step's start, or
        to the end (then the final state, the last recorded force held)."""
        h, n_steps = self.config.step, run.n
        last = fail.sample if fail is not None else n_steps - 1
        idx = np.arange(0, last + 1, every)
        states_q, states_v, res = run.states(q, v, residual, last)
        rec_t, rec_q, rec_v = list(idx * h), list(states_q[idx]), list(states_v[idx])
        rec_r, rec_f = list(res[idx]), list(run.F[idx])
        if fail is None:
            rec_t.append(n_steps * h)
            rec_q.append(run.Q[-1, 0])
            rec_v.append(run.V[-1, 0])
            rec_r.append(float(run.R[-1, 0]))
            rec_f.append(rec_f[-1])
        return self._result(rec_t, rec_q, rec_v, rec_r, rec_f, status, message)

    def check_motion(self, base_motion: Motion | None) -> None:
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


_STEP_ERRORS = (
    IntegrationError,
    TrajectoryError,
    StrokeLimitError,
    SingularityError,
    ConvergenceError,
)
"""The errors of a failed step (:meth:`Plant.step`): a run stops on them."""


def _limit_hint(chain: ClosedChain) -> Callable[[float], str]:
    """:meth:`Plant.simulate`'s hint on an actuator at the end of its range at ``t`` [s], in
    the chain's terms: a stroke end (prismatic actuators) or a position limit."""
    words = "a stroke end" if set(actuator_kinds(chain)) == {"prismatic"} else "a position limit"

    def hint(t: float) -> str:
        return f"the plant reached {words} at t = {t:.6f} s (check the forces)"

    return hint


def _constant_forces(forces, n: int):
    f = as_float_array(forces, "forces", (n,))
    return lambda t, q, v: f


def __getattr__(name: str):
    if name == "CHECK_BLOCK":  # the block policy is the engine's, one constant
        warnings.warn(
            "itd_pin.simulation.plant.CHECK_BLOCK is deprecated; use "
            "itd_pin.simulation.engine.CHECK_EVERY",
            DeprecationWarning,
            stacklevel=2,
        )
        return engine.CHECK_EVERY
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "MAX_STEP",
    "METHODS",
    "MIN_STEPS_PER_PERIOD",
    "Friction",
    "IntegrationError",
    "Plant",
    "PlantConfig",
    "PlantResult",
    "TrajectoryError",
    "actuator_kinds",
    "plant_chain",
]
