"""What a plant is configured with and what it returns: :class:`PlantConfig`,
:class:`PlantResult`, the plant's errors, and the chain a plant runs on
(:func:`plant_chain`, :func:`actuator_kinds`).

:class:`~itd_pin.simulation.plant.Plant` steps; this module holds the parts a user
builds or reads (all importable from :mod:`itd_pin.simulation.plant` too).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from itd_pin._validation import finite_real
from itd_pin.compiled import check_backend
from itd_pin.exceptions import InvalidInputError, ItdError
from itd_pin.model.chain import ClosedChain
from itd_pin.numerics.formulations import FORMULATIONS
from itd_pin.simulation.adaptive import adaptive_scheme
from itd_pin.simulation.friction import Friction
from itd_pin.simulation.integrators import METHODS as _METHODS
from itd_pin.simulation.integrators import integrator

MAX_STEP = 1e-3
"""[s] largest plant step accepted: the 1 kHz control loop must be resolved."""

MIN_STEPS_PER_PERIOD = 20
"""A plant step must resolve the fastest base motion with at least this many steps per period."""

DEFAULT_STEP = 1e-3
"""[s] the library's default plant step (:attr:`PlantConfig.step`), the CLI's and the
1 kHz control loop's: one step per controller sample. Chosen by accuracy per cost (issue
24): with RK4 it errs 2.9e-11 m on the tool position (1.2e-11 m on the sliders) over the
CLI's default 2 s run against the same run at 0.1 ms, which costs ten times as many steps
(``benchmarks/results/bench_core.json``, ``integrator_error``), and 1.4e-12 m on
``benchmarks/bench_plant.py``'s shaken second (docs/PLANT.md); Kutta's RK3 at 1 ms errs
6.2e-10 m there for 25 % less. It was 0.1 ms until issue 24 (every committed document
names its step)."""

METHODS = _METHODS
"""``PlantConfig.method`` values (:data:`~itd_pin.numerics.runge_kutta.INTEGRATORS`'s
names; a live view of its registry, so a tableau registered later is among them): classical
Runge–Kutta 4 (four ``constraintDynamics`` calls per step) or Kutta's third-order
Runge–Kutta (three calls; docs/PLANT.md has the error of each), both in their Lie-group
(Munthe-Kaas) form on the same half-step grid."""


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
class PlantConfig:
    """How faithful the plant is, and how it integrates.

    Attributes:
        strut_model: deprecated: ``chain_options={"strut_model": ...}`` (a
            DeprecationWarning says so; ``"distributed"``, the old default, forwards
            nothing: the ITD II's plant is distributed by default).
        friction: actuator friction, or ``None`` for none.
        params: deprecated: ``chain_options={"params": ...}`` (a DeprecationWarning says
            so; the value is forwarded there).
        step: [s] integration step (0 < step <= :data:`MAX_STEP`); default
            :data:`DEFAULT_STEP`, 1 ms.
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
        formulation: the forward dynamics of each stage
            (:data:`~itd_pin.numerics.formulations.FORMULATIONS`): ``"constraint_dynamics"``
            (Pinocchio's, the oracle) or ``"reduced"`` (Maggi's form, the same accelerations
            to 1e-10 relative, cheaper compiled: docs/PLANT.md); both backends run both.
            ``None`` (the default): by where the steps run
            (:data:`~itd_pin.numerics.formulations.DEFAULT_FORMULATION`): ``"reduced"`` on
            the compiled plant (the same error, 2.9e-11 m at RK4 1 ms, for about half
            of the cost), ``"constraint_dynamics"`` in Python (``Plant.formulation`` says
            which ran).
        chain_options: options of a robot that builds its plant chain from the config
            (its ``closed_chain(config)`` reads them, :meth:`chain_option`; the ITD II:
            ``{"strut_model": "lumped"}``, the struts' inertia lumped, or
            ``"distributed"``, the default; ``{"params": true_params}``, the plant's *true*
            ``RobotParams``, a perturbed copy of the controller's); a :class:`ClosedChain`
            takes none (pass the true chain to :class:`Plant` instead).
    """

    strut_model: str | None = None
    friction: Friction | None = None
    params: object = None
    step: float = DEFAULT_STEP
    projection_tol: float = 1e-12
    max_drift: float = 1e-6
    backend: str = "compiled"
    method: str = "rk4"
    chain_options: Mapping[str, object] = field(default_factory=dict)
    formulation: str | None = None

    def __post_init__(self) -> None:
        check_backend(self.backend)
        if self.formulation is not None and self.formulation not in FORMULATIONS:
            raise InvalidInputError(
                "formulation",
                f"expected one of {', '.join(FORMULATIONS)}, got {self.formulation!r}",
            )
        if adaptive_scheme(self.method) is None:  # an adaptive member, or a tableau's name
            integrator(self.method)
        self._forward_chain_options()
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

    def _forward_chain_options(self) -> None:
        """``chain_options`` checked and copied, the deprecated ``strut_model`` and
        ``params`` forwarded into them."""
        options = self.chain_options
        if not isinstance(options, Mapping) or not all(isinstance(k, str) for k in options):
            raise InvalidInputError(
                "chain_options", f"expected a mapping of option names, got {options!r}"
            )
        options = dict(options)
        if self.strut_model is not None:
            warnings.warn(
                "PlantConfig(strut_model=...) is deprecated; use "
                f"PlantConfig(chain_options={{'strut_model': {self.strut_model!r}}})",
                DeprecationWarning,
                stacklevel=4,
            )
            if self.strut_model != "distributed":  # the old default: the robot's own
                if options.get("strut_model", self.strut_model) != self.strut_model:
                    raise InvalidInputError(
                        "strut_model", "given twice, differently (use chain_options only)"
                    )
                options["strut_model"] = self.strut_model
        if self.params is not None:
            warnings.warn(
                "PlantConfig(params=...) is deprecated; use "
                "PlantConfig(chain_options={'params': ...})",
                DeprecationWarning,
                stacklevel=4,
            )
            if options.get("params", self.params) is not self.params:
                raise InvalidInputError("params", "given twice (use chain_options only)")
            options["params"] = self.params
        object.__setattr__(self, "chain_options", options)

    def chain_option(self, name: str, default: object = None) -> object:
        """The chain option ``name`` (:attr:`chain_options`), else ``default``."""
        return self.chain_options.get(name, default)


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
        """``actuator_q`` (deprecated name: a DeprecationWarning says so)."""
        warnings.warn("PlantResult.slider_q is deprecated; use actuator_q", DeprecationWarning, 2)
        return self.actuator_q

    @property
    def slider_v(self) -> np.ndarray:
        """``actuator_v`` (deprecated name: a DeprecationWarning says so)."""
        warnings.warn("PlantResult.slider_v is deprecated; use actuator_v", DeprecationWarning, 2)
        return self.actuator_v

    @property
    def ok(self) -> bool:
        """Whether the run reached its end."""
        return self.status == "ok"

    def max_closure_residual(self) -> float:
        """[m] largest closure gap over the run."""
        return float(self.closure_residual.max())


def actuator_kinds(chain: ClosedChain) -> tuple[str, ...]:
    """``"prismatic"`` or ``"revolute"`` for each of the chain's actuated joints (one-DOF
    joints: :meth:`ClosedChain.joint_kind <itd_pin.model.chain.ClosedChain.joint_kind>`)."""
    return tuple(chain.joint_kind(a) for a in chain.actuated)


def plant_chain(robot: ClosedChain | object, config: PlantConfig) -> ClosedChain:
    """The plant's :class:`ClosedChain` for ``robot``: the chain itself, or what a robot
    object returns from ``closed_chain(config)`` (the protocol :class:`Plant` accepts).

    Raises:
        InvalidInputError: neither; or robot-specific settings given for a bare chain.
    """
    if isinstance(robot, ClosedChain):
        if "params" in config.chain_options:
            raise InvalidInputError(
                "params",
                "a ClosedChain plant takes no params: build the true chain and pass it "
                "as Plant(true_chain, config)",
            )
        if config.chain_options:
            raise InvalidInputError(
                "chain_options",
                f"{dict(config.chain_options)} are options of a robot that builds its plant "
                "chain (its closed_chain(config) reads them); a ClosedChain is the chain: "
                "build the one you mean",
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
