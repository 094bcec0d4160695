"""The criteria of a design against a :class:`Target`, each from the toolkit's own machinery.

:func:`evaluate` builds a family member's robot (:meth:`~itd_pin.design.families.Family.member`)
and computes, against the target:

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
import pinocchio as pin

from itd_pin.design.families import Family, Member
from itd_pin.exceptions import ConvergenceError, InvalidInputError, InvalidParameterError
from itd_pin.model import closures
from itd_pin.model.chain import ClosedChain
from itd_pin.model.dynamics import LWA

CRITERIA: tuple[str, ...] = (
    "workspace_ok",
    "min_conditioning",
    "moving_mass_kg",
    "envelope_m",
)
"""The criteria :func:`evaluate` computes (``designs.json``'s names), in this order."""

OBJECTIVES: tuple[tuple[str, float], ...] = (
    ("moving_mass_kg", 1.0),
    ("envelope_m", 1.0),
)
"""``(criterion, sign)`` of :meth:`Evaluation.objectives`: each entry is ``sign * criterion``,
to be minimised."""

DETAIL_KEYS: tuple[str, ...] = (
    "n_samples",
    "n_reached",
    "envelope_length_m",
    "stroke_use",
)
"""What :attr:`Evaluation.details` holds beyond the criteria."""

UNBUILDABLE_VIOLATION = 1e3
"""The ``"buildable"`` constraint's violation of a design whose robot cannot be built: above
any buildable design's total violation, so a search ranks every buildable design first."""

UNBUILDABLE_OBJECTIVE = 1e9
"""What :meth:`Evaluation.objectives` gives for a criterion that is NaN (unbuildable)."""

N_RIM = 8
"""Azimuths sampled on each rim of the target cylinder (the workspace samples)."""


def _positive(name: str, value, allow_none: bool = False, allow_zero: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidInputError(name, f"expected a number, got {value!r}")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(name, f"must be a finite number {bound}, got {value!r}")
    return v


@dataclass(frozen=True)
class Target:
    """What the designer asks of the robot (validated on construction).

    Attributes:
        attenuation_db: [dB] the tremor-band attenuation asked for (Micron's published
            >= 15 dB, TMech 2015).
        band_hz: ``(low, high)`` [Hz] the tremor band (6-12 Hz: Wells 2013's peak;
            Riviere 1997's 8-12 Hz physiological tremor inside it).
        workspace_radius_m: [m] radius of the cylinder of tip positions about the tip's
            home (Micron's 4 mm x 4 mm cylinder: 2 mm).
        workspace_height_m: [m] its height along the root's z-axis (4 mm).
        workspace_box_m: (3,) [m] half-widths of a box of tip positions instead of the
            cylinder (``None``: the cylinder).
        tilt_rad: [rad] tool tilt away from home at the volume's rim (outward, about the
            rim's tangent); must be 0 for a family that controls no tool rotation.
        stroke_margin: fraction of each actuator's stroke kept free at each end.
        min_conditioning: the smallest inverse condition number accepted (0..1).
        max_envelope_m: [m] the largest envelope diameter accepted (``None``: any).
        side_load_N: [N] the side load at the tip the actuators must hold (Micron's
            0.25 N; Kim, Choi and Yang, ICRA 2021: 5 N).
        max_force_N: [N] the largest actuator force accepted (``None``: the actuators'
            own limits).
        max_speed_m_s: [m/s] the largest actuator speed accepted (``None``: the limits).
        min_clearance_m: [m] the smallest strut-strut / strut-housing distance accepted.
        sensing: the base sensing (``None``: ideal; else an ``itd_pin.design.sensing``
            ``Sensing``).
    """

    attenuation_db: float = 15.0
    band_hz: tuple[float, float] = (6.0, 12.0)
    workspace_radius_m: float = 0.002
    workspace_height_m: float = 0.004
    workspace_box_m: tuple[float, float, float] | None = None
    tilt_rad: float = 0.0
    stroke_margin: float = 0.05
    min_conditioning: float = 0.05
    max_envelope_m: float | None = None
    side_load_N: float = 0.25
    max_force_N: float | None = None
    max_speed_m_s: float | None = None
    min_clearance_m: float = 0.0005
    sensing: object | None = None

    def __post_init__(self) -> None:
        if isinstance(self.attenuation_db, bool) or not np.isfinite(
            _number("attenuation_db", self.attenuation_db)
        ):
            raise InvalidInputError(
                "attenuation_db", f"expected a finite number [dB], got {self.attenuation_db!r}"
            )
        try:
            band = tuple(float(b) for b in self.band_hz)
        except (TypeError, ValueError):
            raise InvalidInputError(
                "band_hz", f"expected (low, high) [Hz], got {self.band_hz!r}"
            ) from None
        if len(band) != 2 or not (0 < band[0] < band[1] < np.inf):
            raise InvalidInputError(
                "band_hz", f"expected 0 < low < high [Hz], got {self.band_hz!r}"
            )
        object.__setattr__(self, "band_hz", band)
        for name in ("workspace_radius_m", "workspace_height_m", "tilt_rad", "side_load_N"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), allow_zero=True))
        for name in ("max_envelope_m", "max_force_N", "max_speed_m_s"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), allow_none=True))
        object.__setattr__(
            self, "min_clearance_m", _positive("min_clearance_m", self.min_clearance_m, False, True)
        )
        if self.workspace_box_m is not None:
            box = np.asarray(self.workspace_box_m, dtype=float)
            if box.shape != (3,) or not np.all(np.isfinite(box)) or np.any(box < 0):
                raise InvalidInputError(
                    "workspace_box_m",
                    f"expected 3 finite half-widths >= 0 [m], got {self.workspace_box_m!r}",
                )
            object.__setattr__(self, "workspace_box_m", tuple(map(float, box)))
        if self.tilt_rad > np.pi / 4:
            raise InvalidInputError("tilt_rad", f"must lie in [0, pi/4] rad, got {self.tilt_rad}")
        margin = _positive("stroke_margin", self.stroke_margin, allow_zero=True)
        if margin >= 0.5:
            raise InvalidInputError(
                "stroke_margin", f"must lie in [0, 0.5) (a fraction of the stroke), got {margin}"
            )
        object.__setattr__(self, "stroke_margin", margin)
        cond = _positive("min_conditioning", self.min_conditioning, allow_zero=True)
        if cond > 1:
            raise InvalidInputError(
                "min_conditioning", f"must lie in [0, 1] (an inverse condition number), got {cond}"
            )
        object.__setattr__(self, "min_conditioning", cond)


def _number(name: str, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(name, f"expected a number, got {value!r}") from None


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


# ------------------------------------------------------------------ samples
def tip_offsets(target: Target) -> tuple[np.ndarray, np.ndarray]:
    """The workspace samples of the target volume about the tip's home.

    Returns:
        ``(offsets, tilt_axes)``: (N, 3) [m] tip offsets in root axes (the centre, then the
        cylinder's two rims at :data:`N_RIM` azimuths each; or the box's centre and eight
        corners), and (N, 3) unit axes (root axes) about which the tool tilts by
        ``target.tilt_rad`` at each sample (zero at the centre: no tilt).
    """
    if target.workspace_box_m is not None:
        half = np.asarray(target.workspace_box_m)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        offsets = np.vstack([np.zeros(3), signs * half])
        radial = offsets.copy()
        radial[:, 2] = 0.0
    else:
        phi = 2.0 * np.pi * np.arange(N_RIM) / N_RIM
        rim = target.workspace_radius_m * np.column_stack([np.cos(phi), np.sin(phi)])
        h = 0.5 * target.workspace_height_m
        offsets = np.vstack(
            [np.zeros(3), np.column_stack([rim, np.full(N_RIM, -h)]),
             np.column_stack([rim, np.full(N_RIM, h)])]
        )  # fmt: skip
        radial = np.column_stack([offsets[:, :2], np.zeros(len(offsets))])
    axes = np.cross([0.0, 0.0, 1.0], radial)  # the tangent: tilting outward
    norm = np.linalg.norm(axes, axis=1, keepdims=True)
    axes = np.divide(axes, norm, out=np.zeros_like(axes), where=norm > 0)
    return offsets, axes


def controls_rotation(chain: ClosedChain) -> bool:
    """Whether the chain's actuators command the tool's rotation (a task axis rx, ry or rz)."""
    return any(k >= 3 for k in chain.task_axes)


def workspace_poses(member: Member, target: Target) -> np.ndarray:
    """(N, 4, 4) ``tool_in_root`` poses putting the tip at each sample of the target volume.

    The tip's home is the chain's workspace home (``Workspace.home``) times
    ``member.tip_in_tool``; at each sample the tool is tilted by ``target.tilt_rad`` about
    the sample's axis (:func:`tip_offsets`) and placed so its tip is at the sample.

    Raises:
        InvalidInputError: a tilt asked of a chain that controls no tool rotation (the
            volume is one the family can never reach).
    """
    chain = member.chain
    if target.tilt_rad > 0 and not controls_rotation(chain):
        raise InvalidInputError(
            "tilt_rad",
            f"{chain.source} controls no tool rotation (task axes "
            f"{[('x', 'y', 'z', 'rx', 'ry', 'rz')[k] for k in chain.task_axes]}): a tilt of "
            f"{target.tilt_rad:.6g} rad is out of its reach; set tilt_rad = 0",
        )
    home = chain.workspace.home
    tip_home = home[:3, 3] + home[:3, :3] @ member.tip_in_tool
    offsets, axes = tip_offsets(target)
    poses = np.tile(np.eye(4), (len(offsets), 1, 1))
    for k, (offset, axis) in enumerate(zip(offsets, axes, strict=True)):
        rot = pin.exp3(axis * target.tilt_rad) @ home[:3, :3]
        poses[k, :3, :3] = rot
        poses[k, :3, 3] = tip_home + offset - rot @ member.tip_in_tool
    return poses


# ---------------------------------------------------------------- kinematics
def reduced_jacobian(chain: ClosedChain, q: np.ndarray, length_scale_m: float) -> np.ndarray:
    """(n_task, n_a) the closure-reduced Jacobian at an assembled ``q``: actuator velocities
    [m/s or rad/s] -> the tool's task twist (world axes, translation [m/s], rotation
    [rad/s] times ``length_scale_m`` [m]), the root held.

    The passive velocities follow from the closures, ``J_c,p v_p = -J_c,a qd_a`` (least
    squares: redundant closure rows, e.g. a planar loop's, are consistent).
    """
    model, data = chain.model, chain.data
    jc = closures.closure_jacobian(chain.clm, data, q)  # runs the joint Jacobians
    v_p = -np.linalg.lstsq(jc[:, chain.passive_v], jc[:, chain.actuated_v], rcond=None)[0]
    jt = pin.getFrameJacobian(model, data, chain.tool_frame, LWA)
    jac = jt[:, chain.actuated_v] + jt[:, chain.passive_v] @ v_p
    jac[3:] *= length_scale_m
    return jac[list(chain.task_axes)]


def inverse_condition(jac: np.ndarray) -> float:
    """``σ_min / σ_max`` of a matrix (0 when it is rank-deficient or zero)."""
    s = np.linalg.svd(jac, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def moving_mass(chain: ClosedChain) -> float:
    """[kg] the mass of every body below the root (the handle's body excluded for a
    hand-held root; everything but the world's for a fixed one)."""
    first = 2 if chain.root == "free" else 1
    return float(sum(chain.model.inertias[j].mass for j in range(first, chain.model.njoints)))


def _frame_positions(chain: ClosedChain, q: np.ndarray) -> np.ndarray:
    """(n_frames, 3) [m] every frame's origin in the root frame (the root at identity)."""
    pin.framesForwardKinematics(chain.model, chain.data, q)
    return np.array([m.translation for m in chain.data.oMf])


@dataclass
class _Samples:
    """The workspace samples: assembled configurations and what they measured."""

    qs: list
    n_samples: int
    stroke_excess: float = 0.0
    stroke_use: float = 0.0
    conditioning: float = np.inf
    radial_m: float = 0.0
    z_range: tuple = (np.inf, -np.inf)


def _stroke_excess(chain: ClosedChain, q_a: np.ndarray, margin: float) -> tuple[float, float]:
    """``(excess, use)``: how far past the margin-shrunk stroke the actuators are, as a
    fraction of each stroke (0 inside), and the largest fraction of a half-stroke used."""
    lo, hi = chain.limits.position[:, 0], chain.limits.position[:, 1]
    finite = np.isfinite(lo) & np.isfinite(hi)
    if not finite.any():
        return 0.0, 0.0
    lo, hi, q = lo[finite], hi[finite], q_a[finite]
    span = hi - lo
    excess = np.maximum(lo + margin * span - q, q - (hi - margin * span)) / span
    mid = 0.5 * (lo + hi)
    use = np.abs(q - mid) / (0.5 * span)
    return float(max(0.0, excess.max())), float(use.max())


def _sample_workspace(member: Member, target: Target) -> _Samples:
    chain = member.chain
    poses = workspace_poses(member, target)
    out = _Samples([], len(poses))
    q_start = chain.q_reference
    for pose in poses:
        try:
            q = chain.inverse_kinematics(pose, q_start)
        except ConvergenceError:  # AssemblyError: out of reach or singular
            continue
        out.qs.append(q)
        q_a = chain.actuator_positions(q)
        excess, use = _stroke_excess(chain, q_a, target.stroke_margin)
        out.stroke_excess = max(out.stroke_excess, excess)
        out.stroke_use = max(out.stroke_use, use)
        jac = reduced_jacobian(chain, q, member.length_scale_m)
        out.conditioning = min(out.conditioning, inverse_condition(jac))
        pos = _frame_positions(chain, q)
        out.radial_m = max(out.radial_m, float(np.hypot(pos[:, 0], pos[:, 1]).max()))
        out.z_range = (min(out.z_range[0], pos[:, 2].min()), max(out.z_range[1], pos[:, 2].max()))
    return out


# ------------------------------------------------------------------ evaluate
def _unbuildable(fam: Family, x: np.ndarray, reason: str) -> Evaluation:
    return Evaluation(
        fam.name,
        x,
        {k: (False if k == "workspace_ok" else float("nan")) for k in CRITERIA},
        {"buildable": UNBUILDABLE_VIOLATION, "workspace": 0.0, "min_conditioning": 0.0,
         "envelope_m": 0.0},
        {},
        reason,
    )  # fmt: skip


def evaluate(
    family: Family, x: Sequence[float] | np.ndarray, target: Target | None = None
) -> Evaluation:
    """The criteria of design ``x`` of ``family`` against ``target`` (default :class:`Target`).

    Args:
        family: a :class:`~itd_pin.design.families.Family` (``design.family(name)``).
        x: (n,) design vector inside the family's box.
        target: what is asked (default ``Target()``: Micron's workspace and side load).

    Returns:
        :class:`Evaluation`. A design whose robot cannot be built is returned with NaN
        criteria and the ``"buildable"`` constraint violated (never raised).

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
    samples = _sample_workspace(member, target)
    reached = len(samples.qs)
    missed = samples.n_samples - reached
    conditioning = samples.conditioning if reached else 0.0
    envelope = 2.0 * samples.radial_m if reached else float("nan")
    criteria = {
        "workspace_ok": bool(missed == 0 and samples.stroke_excess == 0.0),
        "min_conditioning": float(conditioning),
        "moving_mass_kg": moving_mass(member.chain),
        "envelope_m": envelope,
    }
    envelope_excess = 0.0
    if target.max_envelope_m is not None and reached:
        envelope_excess = max(0.0, envelope - target.max_envelope_m)
    constraints = {
        "buildable": 0.0,
        "workspace": float(missed + samples.stroke_excess),
        "min_conditioning": max(0.0, target.min_conditioning - conditioning),
        "envelope_m": envelope_excess,
    }
    details = {
        "n_samples": samples.n_samples,
        "n_reached": reached,
        "envelope_length_m": float(samples.z_range[1] - samples.z_range[0])
        if reached
        else float("nan"),
        "stroke_use": samples.stroke_use,
    }
    return Evaluation(family.name, x, criteria, constraints, details)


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
    "CRITERIA",
    "DETAIL_KEYS",
    "N_RIM",
    "OBJECTIVES",
    "UNBUILDABLE_OBJECTIVE",
    "UNBUILDABLE_VIOLATION",
    "Evaluation",
    "Target",
    "controls_rotation",
    "evaluate",
    "evaluate_many",
    "inverse_condition",
    "moving_mass",
    "reduced_jacobian",
    "tip_offsets",
    "workspace_poses",
]
