"""From a recording to identified base parameters: the whole pipeline, and its result.

:func:`identify`: process the recording (:mod:`~itd_pin.identification.data`),
rebuild the tree states from the actuated coordinates
(:mod:`~itd_pin.identification.states`), stack the regressor, reduce it to
the base parameters (found once from random states of the same experiment
class, :func:`structural_base_parameters`), refuse a poorly exciting recording
(:class:`~itd_pin.exceptions.PoorExcitationError`), then estimate the
*essential* base parameters (:data:`ESSENTIAL`) by weighted least squares and by
the physically consistent fit (:mod:`~itd_pin.identification.estimation`).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError, PoorExcitationError
from itd_pin.identification.base import (
    BaseParameters,
    condition_number,
    default_priority,
    find_base_parameters,
    weakest_parameters,
)
from itd_pin.identification.data import Filtering, Processed, Recording, process
from itd_pin.identification.estimation import (
    Estimate,
    physically_consistent,
    residual_rms,
    weighted_least_squares,
)
from itd_pin.identification.friction import FrictionModel
from itd_pin.identification.regressor import (
    ClosedChainRegressor,
    IdentifiableRobot,
    _merged_options,
    robot_states,
)
from itd_pin.identification.states import complete_states, random_states
from itd_pin.state import BodyState

if TYPE_CHECKING:
    from itd_pin.simulation.friction import Friction

CONDITION_THRESHOLD = 1e3
"""Largest accepted condition number of the column-normalised regressor of the estimated
base parameters."""
ESSENTIAL = 1e-4
"""A base parameter whose prior value contributes less than this fraction of the recorded
forces' norm (``|π_prior,j| ‖W_j‖ < ESSENTIAL ‖F‖``) is held at its prior value, not
estimated (Pham & Gautier's essential parameters); masses and friction are always estimated."""


def structural_base_parameters(
    regressor: ClosedChainRegressor,
    q_reference: np.ndarray,
    n: int = 40,
    seed: int = 0,
    root_motion: bool = False,
    amplitude: float = 0.01,
) -> BaseParameters:
    """The base parameters of an experiment class, from seeded random states about
    ``q_reference`` (root at rest unless ``root_motion``)."""
    rng = np.random.default_rng(seed)
    states = random_states(regressor, q_reference, n, rng, amplitude, root_motion=root_motion)
    w = regressor.stack(*states)
    return find_base_parameters(
        w, regressor.names, priority=default_priority(regressor.names, regressor.body_masses())
    )


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """Identified base parameters of a closed chain (both estimates) and how they were found.

    Attributes:
        base: the :class:`~itd_pin.identification.base.BaseParameters` (names, mapping).
        wls: the weighted least-squares :class:`~itd_pin.identification.estimation.Estimate`.
        consistent: the physically consistent estimate (``None`` if not computed).
        estimated: (r,) mask of the base parameters estimated (the others held at the prior).
        column_norms: (r,) norms of the base regressor's columns over the recording
            (``|π_j| column_norms_j / force_norm`` is parameter j's share of the forces).
        force_norm: [N] norm of the stacked recorded forces.
        condition_number: of the recording's column-normalised base regressor.
        n_samples: samples used (after trimming and decimation).
        duration: [s] of the recording.
        cutoff: [Hz] of the zero-phase filter (``None``: exact data, unfiltered).
        friction: the friction columns' :class:`FrictionModel` (or ``None``).
        n_rigid: number of rigid-body standard parameters (the rest are friction).
    """

    base: BaseParameters
    wls: Estimate
    consistent: Estimate | None
    estimated: np.ndarray
    column_norms: np.ndarray
    force_norm: float
    condition_number: float
    n_samples: int
    duration: float
    cutoff: float | None
    friction: object
    n_rigid: int

    def estimate(self, method: str = "wls") -> Estimate:
        """``"wls"`` or ``"consistent"``."""
        if method == "wls":
            return self.wls
        if method == "consistent" and self.consistent is not None:
            return self.consistent
        raise InvalidInputError(
            "method", f"expected 'wls' or 'consistent' (if computed), got {method!r}"
        )

    def feedforward_model(self, method: str = "wls") -> IdentifiedModel:
        """The identified model as a feed-forward (the ITD II's
        ``feedforward=Identified(robot, model)``)."""
        return IdentifiedModel.from_result(self, method)

    def forces(self, regressor_rows: np.ndarray, method: str = "wls") -> np.ndarray:
        """Predicted actuator forces (..., n_a) [N] for standard regressors (..., n_a, n)."""
        return self.base.reduce(regressor_rows) @ self.estimate(method).values

    def friction_coefficients(self, method: str = "wls") -> dict[str, float]:
        """Identified friction coefficients by name (each is its own base parameter)."""
        est = self.estimate(method)
        out = {}
        for k, j in enumerate(self.base.independent):
            if j >= self.n_rigid:
                out[self.base.names[j]] = float(est.values[k])
        return out

    def to_dict(self) -> dict:
        """JSON-ready summary: names, expressions, values and standard deviations of both fits."""
        names = self.base.base_names()
        out = {
            "base_parameters": names,
            "expressions": self.base.expressions(),
            "condition_number": self.condition_number,
            "n_samples": self.n_samples,
            "duration_s": self.duration,
            "cutoff_hz": self.cutoff,
        }
        out["estimated"] = [n for n, e in zip(names, self.estimated, strict=True) if e]
        for est in (self.wls, self.consistent):
            if est is None:
                continue
            out[est.method] = {
                "values": dict(zip(names, est.values.tolist(), strict=True)),
                "std": dict(zip(names, est.std.tolist(), strict=True)),
                "residual_rms_N": est.residual_rms.tolist(),
            }
        return out


def base_regressor(
    recording: Recording,
    regressor: ClosedChainRegressor,
    q_guess: np.ndarray,
    base: BaseParameters,
    filtering: Filtering | None = None,
) -> tuple[np.ndarray, np.ndarray, Processed]:
    """The recording's stacked base regressor and forces: ``(w (m, r), f (m,), Processed)``.

    Rows are sample-major (``k n_a + i``); the states come from the actuated coordinates
    (root at rest at its ``q_guess`` pose).
    """
    proc = process(recording, filtering)
    qs, vs, accs = complete_states(
        regressor, np.asarray(q_guess, dtype=float), proc.positions, proc.velocities,
        proc.accelerations, times=proc.time,
    )  # fmt: skip
    rigid = np.array([regressor.rigid(q, v, a)[0] for q, v, a in zip(qs, vs, accs, strict=True)])
    parts = [rigid]
    fric = proc.friction_columns(regressor.friction)
    if fric is not None:
        parts.append(fric)
    w_std = np.concatenate(parts, axis=2).reshape(-1, regressor.n_parameters)
    return base.reduce(w_std), proc.forces.reshape(-1), proc


def _check_recording(recording: Recording, regressor: ClosedChainRegressor) -> None:
    """Refuse what is no :class:`Recording`, or one of another axis count than the chain's.

    Raises:
        InvalidInputError: Either (named ``recording``).
    """
    if not isinstance(recording, Recording):
        raise InvalidInputError(
            "recording", f"expected a Recording, got {type(recording).__name__}"
        )
    if recording.n_axes != regressor.n_actuated:
        raise InvalidInputError(
            "recording",
            f"{recording.n_axes} axes recorded, the chain has {regressor.n_actuated} actuators",
        )


def _estimated(base, regressor, w, f, prior_b, essential: float) -> np.ndarray:
    """(n_base,) bool: the base parameters estimated, the others held at the prior's
    ``prior_b``: every mass and friction parameter, and each whose prior contribution
    ``|prior_b| ‖w_col‖`` reaches ``essential`` times the force norm ``‖f‖``."""
    contribution = np.abs(prior_b) * np.linalg.norm(w, axis=0)
    always = base.leads(".m") | (base.independent >= regressor.n_rigid)
    return always | (contribution >= essential * np.linalg.norm(f))


def identify(
    recording: Recording,
    regressor: ClosedChainRegressor,
    q_guess: np.ndarray,
    base: BaseParameters | None = None,
    filtering: Filtering | None = None,
    prior: np.ndarray | None = None,
    essential: float = ESSENTIAL,
    condition_threshold: float = CONDITION_THRESHOLD,
    consistent: bool = True,
) -> IdentificationResult:
    """Identify the base parameters (and friction) from a recording.

    The root (if any) is taken at rest at its ``q_guess`` pose: identification on a
    stand (``docs/IDENTIFICATION.md``).

    Args:
        recording: the :class:`~itd_pin.identification.data.Recording`.
        regressor: the chain's :class:`~itd_pin.identification.regressor.ClosedChainRegressor`.
        q_guess: (nq,) configuration near the first sample (assembly branch).
        base: the base parameters of this experiment class (default:
            :func:`structural_base_parameters` about ``q_guess``).
        filtering: the processing settings.
        prior: (n,) standard parameters of the prior model (default: the regressor's
            model, friction zero): the held parameters' values and the consistent
            fit's start.
        essential: :data:`ESSENTIAL` (0: estimate every base parameter).
        condition_threshold: refuse recordings whose estimated base regressor is worse
            conditioned.
        consistent: also compute the physically consistent estimate.

    Raises:
        RecordingError: the recording is unusable (see :mod:`~itd_pin.identification.data`).
        PoorExcitationError: condition number above ``condition_threshold``.
        InvalidInputError: its axis count differs from the regressor's.
    """
    _check_recording(recording, regressor)
    q_guess = np.asarray(q_guess, dtype=float)
    if base is None:
        base = structural_base_parameters(regressor, q_guess)
    w, f, proc = base_regressor(recording, regressor, q_guess, base, filtering)
    n_a = regressor.n_actuated
    prior = regressor.standard_parameters() if prior is None else np.asarray(prior, float)
    prior_b = base.project(prior)
    names = base.base_names()
    est_mask = _estimated(base, regressor, w, f, prior_b, essential)
    cols = np.flatnonzero(est_mask)
    cond = condition_number(w[:, cols])
    if not cond <= condition_threshold:
        raise PoorExcitationError(
            cond,
            condition_threshold,
            weakest_parameters(w[:, cols], [names[i] for i in cols], condition_threshold),
        )
    sub, weights = weighted_least_squares(w[:, cols], f - w[:, ~est_mask] @ prior_b[~est_mask], n_a)
    values, std = prior_b.copy(), np.zeros(base.n_base)
    values[cols], std[cols] = sub.values, sub.std
    wls = Estimate("wls", values, std, residual_rms(w, f, values, n_a))
    cons = None
    if consistent:
        cons = physically_consistent(
            w, f, weights, base.matrix, est_mask, prior, regressor.model.njoints - 1, wls, n_a
        )
    return IdentificationResult(
        base=base,
        wls=wls,
        consistent=cons,
        estimated=est_mask,
        column_norms=np.linalg.norm(w, axis=0),
        force_norm=float(np.linalg.norm(f)),
        condition_number=cond,
        n_samples=int(proc.time.size),
        duration=recording.duration,
        cutoff=proc.filtering.cutoff if proc.filtered else None,
        friction=regressor.friction,
        n_rigid=regressor.n_rigid,
    )


@dataclass(frozen=True, eq=False, init=False)
class IdentifiedModel:
    r"""Actuator forces from an identified (or otherwise known) parameter set, for the
    feed-forward: :math:`F = Y(q, v, a)[:, \mathrm{columns}]\; \mathrm{values}` with the
    closed-chain regressor of the controller's robot (its geometry; the parameters replace
    its masses, inertias and friction).

    Attributes:
        columns: (k,) indices into the standard regressor (the base parameters' leads, or
            every standard parameter).
        values: (k,) the parameters.
        friction: the friction columns' :class:`FrictionModel` (or ``None``).
        chain_options: the robot's options whose tree the standard parameters belong to
            (passed to its identification hooks; the ITD II's ``{"strut_model": ...}``;
            empty: the robot's default).
    """

    columns: np.ndarray
    values: np.ndarray
    friction: FrictionModel | None
    chain_options: Mapping[str, object]

    def __init__(
        self,
        columns: np.ndarray,
        values: np.ndarray,
        friction: FrictionModel | None = None,
        chain_options: Mapping[str, object] | str | None = None,
        *,
        strut_model: str | None = None,
    ) -> None:
        """Check and hold the parameters.

        Args:
            columns: (k,) indices into the standard regressor.
            values: (k,) the parameters.
            friction: the friction columns' model (or ``None``).
            chain_options: the robot's options (a string in this place is the deprecated
                positional ``strut_model``).
            strut_model: deprecated: ``chain_options={"strut_model": ...}``.

        Raises:
            InvalidInputError: Values and columns of different shapes, or not finite.
        """
        if isinstance(chain_options, str):  # the old fourth field, strut_model
            chain_options, strut_model = None, chain_options
        options = _merged_options(chain_options, strut_model)
        cols = np.asarray(columns, dtype=int)
        vals = np.asarray(values, dtype=float)
        if cols.shape != vals.shape or cols.ndim != 1:
            raise InvalidInputError("values", f"{vals.shape} values for {cols.shape} columns")
        if not np.all(np.isfinite(vals)):
            raise InvalidInputError("values", "contain NaN or inf")
        object.__setattr__(self, "columns", cols)
        object.__setattr__(self, "values", vals)
        object.__setattr__(self, "friction", friction)
        object.__setattr__(self, "chain_options", MappingProxyType(options))
        object.__setattr__(self, "_regressors", {})

    @property
    def strut_model(self) -> str:
        """Deprecated: ``chain_options["strut_model"]`` (``"distributed"`` when unset)."""
        warnings.warn(
            "IdentifiedModel.strut_model is deprecated; read chain_options",
            DeprecationWarning,
            stacklevel=2,
        )
        return str(self.chain_options.get("strut_model", "distributed"))

    def __reduce__(self):
        return (_rebuild, (self.columns, self.values, self.friction, dict(self.chain_options)))

    def __setstate__(self, state: dict) -> None:
        """Unpickle, a model pickled before ``chain_options`` included (its ``strut_model``)."""
        state = dict(state)
        options = state.pop("chain_options", None)
        if options is None:
            options = {"strut_model": state.pop("strut_model", "distributed")}
        state.pop("_regressors", None)
        for name, value in state.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "chain_options", MappingProxyType(dict(options)))
        object.__setattr__(self, "_regressors", {})

    @classmethod
    def from_result(cls, result: IdentificationResult, method: str = "wls") -> IdentifiedModel:
        """The model of an :class:`IdentificationResult` (``"wls"`` or ``"consistent"``)."""
        return cls(result.base.independent, result.estimate(method).values, result.friction)

    @classmethod
    def from_robot(
        cls,
        robot: IdentifiableRobot,
        friction: Friction | None = None,
        strut_model: str | None = None,
        *,
        chain_options: Mapping[str, object] | None = None,
    ) -> IdentifiedModel:
        """The model that knows ``robot``'s true parameters (its model's inertias; a chain
        or a robot with identification hooks,
        :func:`~itd_pin.identification.regressor.identification_hooks`) and its plant
        ``Friction`` (same geometry as the controller's robot is assumed).

        Args:
            robot: the chain or robot.
            friction: the plant's friction (or ``None``).
            strut_model: deprecated: ``chain_options={"strut_model": ...}``.
            chain_options: the robot's options, passed to its hooks.
        """
        options = _merged_options(chain_options, strut_model)
        fm = None if friction is None else FrictionModel(friction.smoothing_velocity)
        reg = ClosedChainRegressor.for_robot(robot, friction=fm, chain_options=options)
        pi = reg.standard_parameters(friction=friction)
        return cls(np.arange(pi.size), pi, fm, chain_options=options)

    def _regressor(self, robot) -> ClosedChainRegressor:
        key = id(robot)
        if key not in self._regressors:
            self._regressors[key] = (
                robot,
                ClosedChainRegressor.for_robot(
                    robot, friction=self.friction, chain_options=self.chain_options
                ),
            )
        return self._regressors[key][1]

    def forces(
        self, robot: IdentifiableRobot, tool: BodyState, base: BodyState | None
    ) -> np.ndarray:
        """(n, n_a) [N] actuator forces for batched tool and base motions (world)."""
        reg = self._regressor(robot)
        base = None if base is None else base.as_batch()  # None: a fixed root
        qs, vs, accs, jacs = robot_states(
            robot, tool.as_batch(), base, chain_options=self.chain_options
        )
        out = np.empty((qs.shape[0], reg.n_actuated))
        for k in range(qs.shape[0]):
            out[k] = reg(qs[k], vs[k], accs[k], jacs[k])[:, self.columns] @ self.values
        return out

    def gravity(
        self, robot: IdentifiableRobot, tool: BodyState, base: BodyState | None
    ) -> np.ndarray:
        """(n, n_a) [N] the forces at rest in the same poses (friction is zero at rest)."""
        rest = None if base is None else BodyState.at_rest(base.pose)
        return self.forces(robot, BodyState.at_rest(tool.pose), rest)


def _rebuild(columns, values, friction, chain_options) -> IdentifiedModel:
    return IdentifiedModel(columns, values, friction, chain_options=chain_options)
