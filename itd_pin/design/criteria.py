"""The criteria of a design against a :class:`~itd_pin.design.target.Target`, each computed
by the toolkit's own machinery.

:func:`evaluate` builds a family member's robot (:meth:`~itd_pin.design.space.Family.member`)
and computes, against the target:

* ``attenuation_db``, ``worst_axis_attenuation_db`` — the tremor-band (6–12 Hz) attenuation
  at the working tip, from the linearised sampled-data loop
  (:func:`~itd_pin.analysis.frequency_response`: Pinocchio's constraint-dynamics derivatives,
  ZOH and the base measurement's delay exact; the controller's model the chain's closed-loop
  ID, the ITD II's its closed forms, its shipped default and the fast path) about the tool
  held at home, weighted by the
  tremor's spectral shape (:mod:`itd_pin.design._response`); isotropic in the handle's
  translations, and its worst axis. Micron reaches >= 15 dB (Yang, MacLachlan and Riviere,
  IEEE/ASME TMech 2015).
* ``broadband_rms_m`` — the tip's steady-state RMS error under the whole design load
  (:mod:`itd_pin.design.load`: Riviere 1997's tremor, Wells 2013's total), ideal sensing,
  from the same linear loop tone by tone. With ``Target.sensing`` both the attenuation and
  this come from the estimator's run on the load through the loop
  (:mod:`itd_pin.design._sensed`, design-search's :mod:`itd_pin.design.sensing`).
* ``peak_force_N``, ``peak_speed_m_s`` — the largest actuator force [N, or N m for a revolute
  actuator] and rate [m/s or rad/s] holding the tool still over the design load, from the
  compiled batched closed-loop inverse dynamics (:mod:`itd_pin.design._load_forces`).
* ``side_load_N`` — the largest force perpendicular to the tool axis at the tip that the
  actuators hold in every side direction at home, against gravity: the force polytope of
  their limits through the closure Jacobians (:mod:`itd_pin.design._side_load`).
* ``min_clearance_m`` — the smallest strut–strut (coal capsules through Pinocchio's
  collision geometry) and strut–housing distance over the workspace samples
  (:mod:`itd_pin.design._clearance`).
* ``moving_mass_kg`` — every body that moves with respect to the handle (the tree's bodies
  below the root joint: tool platform, sliders or legs, struts), from the Pinocchio model.
* ``envelope_m`` — the handle's envelope: the diameter of the smallest cylinder about the
  root's z-axis holding every frame of the mechanism over the workspace samples
  (:data:`DETAIL_KEYS`' ``envelope_length_m`` its length along z).
* ``workspace_ok`` — the target volume (Micron's 4 mm x 4 mm cylinder of tip positions,
  Yang, MacLachlan and Riviere, IEEE/ASME TMech 2015; or a box, with a tilt) reached at
  every sample by the chain's closed-loop inverse kinematics with every actuator inside its
  stroke less a margin (``Target.stroke_margin``, a fraction of the stroke at each end).
* ``min_conditioning`` — the smallest inverse condition number ``σ_min / σ_max`` over the
  samples of the closure-reduced Jacobian (actuator velocities -> the tool's task twist,
  the passive joints eliminated through the closure Jacobian; rotation rows times the
  family's length scale so that every row is in metres): 1 isotropic, 0 singular.

:func:`evaluate_many` is the batch unit a search maps over. Each criterion is checked
against an independent computation in ``tests/design/test_criteria.py``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from itd_pin.analysis.frequency import UnstableLoopError
from itd_pin.design import _response
from itd_pin.design._load_forces import load_forces
from itd_pin.design._sensed import sensed_criteria
from itd_pin.design._side_load import side_load
from itd_pin.design._workspace import moving_mass, sample_workspace
from itd_pin.design.space import Family, Member
from itd_pin.design.target import Target
from itd_pin.exceptions import (
    ConvergenceError,
    InvalidInputError,
    InvalidParameterError,
    SingularityError,
)

CRITERIA: tuple[str, ...] = (
    "attenuation_db",
    "worst_axis_attenuation_db",
    "broadband_rms_m",
    "peak_force_N",
    "peak_speed_m_s",
    "side_load_N",
    "min_clearance_m",
    "workspace_ok",
    "min_conditioning",
    "moving_mass_kg",
    "envelope_m",
)
"""The criteria :func:`evaluate` computes (``designs.json``'s names), in this order."""

OBJECTIVES: tuple[tuple[str, float], ...] = (
    ("attenuation_db", -1.0),
    ("broadband_rms_m", 1.0),
    ("peak_force_N", 1.0),
    ("moving_mass_kg", 1.0),
    ("envelope_m", 1.0),
)
"""``(criterion, sign)`` of :meth:`Evaluation.objectives`: each entry is ``sign * criterion``,
to be minimised."""

DETAIL_KEYS: tuple[str, ...] = (
    "attenuation_per_axis_db",
    "peak_force_per_actuator",
    "peak_speed_per_actuator",
    "side_load_direction",
    "min_strut_clearance_m",
    "min_housing_clearance_m",
    "n_samples",
    "n_reached",
    "envelope_length_m",
    "stroke_use",
)
"""What :attr:`Evaluation.details` holds beyond the criteria."""

UNBUILDABLE_VIOLATION = 1e3
"""The ``"buildable"`` constraint's violation of a design whose robot cannot be built: above
any buildable design's total violation, so a search ranks every buildable design first."""

UNSTABLE_VIOLATION = 1e2
"""The ``"stable_loop"`` constraint's violation of a design whose sampled loop is unstable
(no steady-state response: its attenuation and residual are NaN)."""

LOAD_FAILED_VIOLATION = 1e2
"""The ``"peak_force_N"`` constraint's violation of a design that cannot hold the tool over
the design load (a sample out of reach or singular: its peaks are NaN)."""

UNBUILDABLE_OBJECTIVE = 1e9
"""What :meth:`Evaluation.objectives` gives for a criterion that is NaN (unbuildable)."""


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One design's criteria and constraint violations against a :class:`Target`.

    Attributes:
        family: the family's name.
        x: (n,) the design vector.
        criteria: ``{name: value}`` for each of :data:`CRITERIA` (``designs.json``'s names
            and units; NaN where the robot could not be built).
        constraints: ``{name: violation}``, each ``>= 0`` in its criterion's unit, 0 when
            met (``"buildable"``: :data:`UNBUILDABLE_VIOLATION` for a robot that cannot be
            built).
        details: what else was measured (:data:`DETAIL_KEYS`).
        error: why the robot could not be built (the family's own message), or ``None``.
    """

    family: str
    x: np.ndarray
    criteria: dict[str, float | bool]
    constraints: dict[str, float]
    details: dict = field(default_factory=dict)
    error: str | None = None

    @property
    def constraints_met(self) -> bool:
        """Every constraint's violation is zero."""
        return all(v == 0.0 for v in self.constraints.values())

    def objectives(self) -> np.ndarray:
        """(len(:data:`OBJECTIVES`),) the vector to MINIMISE: ``sign * criterion`` in
        :data:`OBJECTIVES`' order (NaN -> :data:`UNBUILDABLE_OBJECTIVE`)."""
        out = np.array([sign * float(self.criteria[k]) for k, sign in OBJECTIVES])
        return np.where(np.isnan(out), UNBUILDABLE_OBJECTIVE, out)

    def violations(self) -> np.ndarray:
        """The constraint violations as a vector, in :attr:`constraints`' order."""
        return np.array(list(self.constraints.values()), dtype=float)


# ------------------------------------------------------------------ evaluate
CONSTRAINTS: tuple[str, ...] = (
    "buildable",
    "stable_loop",
    "attenuation_db",
    "peak_force_N",
    "peak_speed_m_s",
    "side_load_N",
    "min_clearance_m",
    "workspace",
    "min_conditioning",
    "envelope_m",
)
"""The constraints of :attr:`Evaluation.constraints`, in this order: the robot can be built,
its sampled loop is stable, the attenuation reaches ``Target.attenuation_db`` [dB], the
peak force [N or N m] and speed [m/s or rad/s] of every actuator over the design load are
within ``Target.max_force_N`` / ``max_speed_m_s`` (default: the actuator's own limits), the
side load held reaches ``Target.side_load_N`` [N], the struts clear each other and the housing
by ``Target.min_clearance_m`` [m], the workspace is reached (unreached
samples plus the largest stroke excess, a fraction of the stroke), the conditioning and the
envelope [m] are within the target's bounds."""


def _unbuildable(fam: Family, x: np.ndarray, reason: str) -> Evaluation:
    constraints = dict.fromkeys(CONSTRAINTS, 0.0)
    constraints["buildable"] = UNBUILDABLE_VIOLATION
    return Evaluation(
        fam.name,
        x,
        {k: (False if k == "workspace_ok" else float("nan")) for k in CRITERIA},
        constraints,
        {},
        reason,
    )


def _loop_criteria(member: Member, target: Target) -> tuple[dict, dict]:
    """``(criteria, details)``: the attenuation and the broadband residual (ideal sensing);
    NaN with ``details["unstable"]`` when the sampled loop is unstable."""
    load = target.load()
    freqs = _response.load_frequencies(target.band_hz, load)
    home = member.chain.workspace.home
    tip_world = home[:3, :3] @ member.tip_in_tool
    try:
        if target.sensing is not None:
            return sensed_criteria(member, target)
        fr = _response.response(member, target.controller(), freqs, target.delay_s)
    except UnstableLoopError as exc:
        nan = float("nan")
        return (
            {"attenuation_db": nan, "worst_axis_attenuation_db": nan, "broadband_rms_m": nan},
            {"unstable": str(exc)},
        )
    transfer = _response.tip_transfer(fr, tip_world)
    f_band, weights = _response.band_frequencies(target.band_hz)
    att, worst, per_axis = _response.attenuation(transfer[np.searchsorted(freqs, f_band)], weights)
    criteria = {
        "attenuation_db": att,
        "worst_axis_attenuation_db": worst,
        "broadband_rms_m": _response.broadband_rms(transfer, freqs, load),
    }
    return criteria, {"attenuation_per_axis_db": per_axis.tolist()}


def _load_criteria(member: Member, target: Target) -> tuple[dict, dict, dict]:
    """``(criteria, constraints, details)`` of the peaks over the design load."""
    chain = member.chain
    try:
        peaks = load_forces(chain, target.load())
    except (ConvergenceError, SingularityError) as exc:
        nan = float("nan")
        return (
            {"peak_force_N": nan, "peak_speed_m_s": nan},
            {"peak_force_N": LOAD_FAILED_VIOLATION, "peak_speed_m_s": 0.0},
            {"load_failed": str(exc)},
        )
    force, speed = peaks.peak_force, peaks.peak_speed
    f_lim = chain.limits.force if target.max_force_N is None else target.max_force_N
    v_lim = chain.limits.velocity if target.max_speed_m_s is None else target.max_speed_m_s
    over_f = np.where(np.isfinite(f_lim), force - f_lim, 0.0)
    over_v = np.where(np.isfinite(v_lim), speed - v_lim, 0.0)
    return (
        {"peak_force_N": float(force.max()), "peak_speed_m_s": float(speed.max())},
        {"peak_force_N": max(0.0, float(over_f.max())),
         "peak_speed_m_s": max(0.0, float(over_v.max()))},
        {"peak_force_per_actuator": force.tolist(), "peak_speed_per_actuator": speed.tolist()},
    )  # fmt: skip


def evaluate(
    family: Family, x: Sequence[float] | np.ndarray, target: Target | None = None
) -> Evaluation:
    """The criteria of design ``x`` of ``family`` against ``target`` (default :class:`Target`).

    Args:
        family: a :class:`~itd_pin.design.space.Family` (``design.family(name)``).
        x: (n,) design vector inside the family's box.
        target: what is asked (default ``Target()``: Micron's workspace and side load).

    Returns:
        :class:`Evaluation`. A design whose robot cannot be built is returned with NaN
        criteria and the ``"buildable"`` constraint violated, one whose sampled loop is
        unstable with NaN loop criteria and ``"stable_loop"`` violated (never raised).

    Raises:
        InvalidInputError: ``family`` is no :class:`Family`, ``x`` is not in its box
            (:meth:`Family.check`), ``target`` is no :class:`Target`, or the target volume
            is one the family can never reach (a tilt for a chain that controls no rotation).
    """
    if not isinstance(family, Family):
        raise InvalidInputError(
            "family", f"expected a design Family (design.family(name)), got {family!r}"
        )
    target = Target() if target is None else target
    if not isinstance(target, Target):
        raise InvalidInputError("target", f"expected a design Target, got {type(target).__name__}")
    x = family.check(x)
    try:
        member = family.member(x)
    except (InvalidParameterError, ConvergenceError) as exc:  # cannot assemble / build
        return _unbuildable(family, x, str(exc))
    loop, loop_details = _loop_criteria(member, target)
    peaks, peak_constraints, peak_details = _load_criteria(member, target)
    try:
        side = side_load(member)
        side_n, side_dir = side.side_load_N, side.direction.tolist()
    except (ConvergenceError, SingularityError):  # home cannot be held: nothing is
        side_n, side_dir = 0.0, None
    space, space_constraints, space_details = _workspace_criteria(member, target)
    criteria = {**loop, **peaks, "side_load_N": side_n, **space}
    stable = "unstable" not in loop_details
    constraints = {
        "buildable": 0.0,
        "stable_loop": 0.0 if stable else UNSTABLE_VIOLATION,
        "attenuation_db": max(0.0, target.attenuation_db - loop["attenuation_db"])
        if stable
        else 0.0,
        **peak_constraints,
        "side_load_N": max(0.0, target.side_load_N - side_n),
        **space_constraints,
    }
    details = {**loop_details, **peak_details, "side_load_direction": side_dir, **space_details}
    return Evaluation(family.name, x, {k: criteria[k] for k in CRITERIA}, constraints, details)


def _workspace_criteria(member: Member, target: Target) -> tuple[dict, dict, dict]:
    """``(criteria, constraints, details)`` of the workspace samples: reach, conditioning,
    clearances, envelope, and the moving mass."""
    samples = sample_workspace(member, target)
    reached = len(samples.qs)
    missed = samples.n_samples - reached
    nan = float("nan")
    conditioning = samples.conditioning if reached else 0.0
    envelope = 2.0 * samples.radial_m if reached else nan
    clearance = min(samples.strut_clearance_m, samples.housing_clearance_m) if reached else nan
    envelope_excess = 0.0
    if target.max_envelope_m is not None and reached:
        envelope_excess = max(0.0, envelope - target.max_envelope_m)
    criteria = {
        "min_clearance_m": clearance,
        "workspace_ok": bool(missed == 0 and samples.stroke_excess == 0.0),
        "min_conditioning": float(conditioning),
        "moving_mass_kg": moving_mass(member.chain),
        "envelope_m": envelope,
    }
    constraints = {
        "min_clearance_m": max(0.0, target.min_clearance_m - clearance) if reached else 0.0,
        "workspace": float(missed + samples.stroke_excess),
        "min_conditioning": max(0.0, target.min_conditioning - conditioning),
        "envelope_m": envelope_excess,
    }
    details = {
        "min_strut_clearance_m": samples.strut_clearance_m,
        "min_housing_clearance_m": samples.housing_clearance_m,
        "n_samples": samples.n_samples,
        "n_reached": reached,
        "envelope_length_m": float(samples.z_range[1] - samples.z_range[0]) if reached else nan,
        "stroke_use": samples.stroke_use,
    }
    return criteria, constraints, details


def evaluate_many(
    family: Family, X: Sequence[Sequence[float]] | np.ndarray, target: Target | None = None
) -> list[Evaluation]:
    """:func:`evaluate` for each row of ``X`` ((m, n) design vectors), in order: the batch
    unit a search maps over (one Dask task per batch).

    Raises:
        InvalidInputError: ``X`` is not (m, n) for the family's n parameters, or a row is
            outside the box (the message names the row).
    """
    arr = np.asarray(X, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != len(family.parameters):
        raise InvalidInputError(
            "X",
            f"expected an (m, {len(family.parameters)}) array of designs of family "
            f"{family.name!r}, got shape {arr.shape}",
        )
    out = []
    for k, row in enumerate(arr):
        family.check(row, argument=f"X[{k}]")
        out.append(evaluate(family, row, target))
    return out


__all__ = [
    "CONSTRAINTS",
    "CRITERIA",
    "DETAIL_KEYS",
    "LOAD_FAILED_VIOLATION",
    "OBJECTIVES",
    "UNBUILDABLE_OBJECTIVE",
    "UNBUILDABLE_VIOLATION",
    "UNSTABLE_VIOLATION",
    "Evaluation",
    "Target",
    "evaluate",
    "evaluate_many",
]
