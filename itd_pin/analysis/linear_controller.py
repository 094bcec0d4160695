r"""The controller linearised about a tool pose held at rest, in the measured base motion.

References, mass matrix and feed-forward of
:meth:`~itd_pin.control.controller.Controller.plan` (the controller's own
model, so model errors and perturbed parameters show), linearised in the
measured base pose, twist and acceleration by central differences of ``plan``
itself on one batch (exact for the twist and the acceleration, in which the
forces are at most quadratic at rest; second order in the pose step for the
pose). For a chain's Pinocchio control model the pose rows' configurations are the
closures' tangent at rest (``q_0 ⊕ ±h t_k``, ``_tangent_states``) rather than each
solved by the tool IK: the same derivative to second order in the step, without the
IK's convergence noise (the desired positions' pose gain then equals the rates' twist
gain to ~1e-16 relative, against ~1e-7 with an IK per row).

A chain with a fixed root has no base signal: the gains have no columns.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.control.controller import Controller, PinocchioControlModel
from itd_pin.control.feedforward import as_chain
from itd_pin.control.feedforward.pinocchio import keep_states
from itd_pin.exceptions import InvalidInputError
from itd_pin.model import closures
from itd_pin.state import BodyState

BASE_AXES = 6
"""Base deviations of a hand-held root: translation x, y, z [m] and rotation vector [rad],
the base's own axes."""
POSE_STEP = 1e-6
"""[m, rad] central-difference step of the controller linearisation in the base pose."""
RATE_STEP = 1e-2
"""[m/s, rad/s, m/s², rad/s²] step in the base twist and acceleration (the forces are at
most quadratic in them at rest, so central differences are exact)."""


@dataclass(frozen=True, eq=False)
class ControllerLinearisation:
    """First-order controller signals per measured base deviation (base axes at rest).

    Each gain is a dict ``{"pose", "twist", "acceleration"}`` of (n_a, n_b) matrices
    (``n_b`` = 6 for a hand-held root, 0 for a fixed one): the change of the signal per
    unit change of the measured base's pose, twist and acceleration. Actuator units: [m]
    or [rad], forces [N] or [N m].

    Attributes:
        q_d: [m per unit] references.
        qd_d: [m/s per unit] reference rates.
        feedforward: [N per unit] feed-forward without the gravity forces.
        gravity: [N per unit] the gravity forces' part (zero without gravity compensation).
        mass_pd: [N per unit] the PD force's change through its mass matrix at the
            equilibrium error (``∂M_q/∂b · (Ω² e_0)``; zero without a static error).
        mass_matrix: (n_a, n_a) [kg] ``M_q`` at the reference pose.
        q_d0: (n_a,) [m] reference at rest.
        feedforward0: (n_a,) [N] feed-forward at rest (gravity included per the switch).
        mass_matrix_rows: (rows, n_a, n_a) [kg] ``M_q`` at each row of the batch the gains
            were differenced over (what :func:`with_static_error` needs; ``None``: not kept).
    """

    q_d: dict
    qd_d: dict
    feedforward: dict
    gravity: dict
    mass_pd: dict
    mass_matrix: np.ndarray
    q_d0: np.ndarray
    feedforward0: np.ndarray
    mass_matrix_rows: np.ndarray | None = None


_KINDS = (("pose", POSE_STEP), ("twist", RATE_STEP), ("acceleration", RATE_STEP))
"""The measured base signals of the controller linearisation and their steps."""


def _base_rows(base_in_world: np.ndarray) -> BodyState:
    """The measured base batch: at rest, then ``±`` a step on each axis of its pose, twist
    and acceleration (``1 + 3 · 12`` rows; world axes for the rates). Built as arrays and
    validated once (37 states validated one by one cost a few ms per linearisation)."""
    rot = base_in_world[:3, :3]
    n = 1 + 3 * 2 * BASE_AXES
    pose = np.empty((n, 4, 4))
    pose[:] = base_in_world
    twist = np.zeros((n, 6))
    acc = np.zeros((n, 6))
    row = 1
    for k in range(BASE_AXES):
        for sign in (1.0, -1.0):
            delta = np.zeros(6)
            delta[k] = sign * POSE_STEP
            pose[row] = base_in_world @ pin.exp6(pin.Motion(delta[:3], delta[3:])).homogeneous
            row += 1
    for out in (twist, acc):
        for k in range(BASE_AXES):
            for sign in (1.0, -1.0):
                local = np.zeros(6)
                local[k] = sign * RATE_STEP
                out[row, :3], out[row, 3:] = rot @ local[:3], rot @ local[3:]
                row += 1
    return BodyState(pose, twist, acc)


def _gains(signal: np.ndarray, n_b: int) -> dict:
    """``{kind: (n_a, n_b)}`` central differences of ``signal`` over :func:`_base_rows`."""
    out = {}
    for j, (kind, step) in enumerate(_KINDS):
        if n_b == 0:  # a fixed root: no base signal
            out[kind] = np.zeros((signal.shape[1], 0))
            continue
        plus = signal[1 + 12 * j : 13 + 12 * j : 2]
        minus = signal[2 + 12 * j : 13 + 12 * j : 2]
        out[kind] = ((plus - minus) / (2.0 * step)).T
    return out


def linearise_controller(
    controller: Controller,
    tool_in_world: np.ndarray,
    base_in_world: np.ndarray,
    error0: np.ndarray | None = None,
) -> ControllerLinearisation:
    """Linearise :meth:`Controller.plan` in the measured base motion about rest.

    The timing options (path delays, ``delay_compensation``, ``ff_lead``, the hold's
    lead, the gravity path) are linear operators on the sampled signals and are
    applied by the frequency response in the z-domain, so ``plan`` is evaluated here
    with all of them off, and once more without gravity to split the gravity forces
    from the rest of the feed-forward. The controller's own feed-forward member is
    used (a registered name or an instance alike).

    Args:
        controller: the controller (its robot is the controller's model; a chain with a
            fixed root has no base signal: its gains have no columns).
        tool_in_world: (4, 4) desired tool pose (held still).
        base_in_world: (4, 4) base pose at rest (the identity for a fixed root).
        error0: (n_a,) [m or rad] static error ``q_d − q`` at the operating point (for
            the mass-matrix term of the PD); ``None``: zero.
    """
    # every path on the same, undelayed, unpredicted measurement: the frequency response
    # applies each path's delay and prediction itself
    cfg = dataclasses.replace(
        controller.config,
        feedforward=controller.feedforward,
        delay_compensation=0.0,
        ff_lead=0.0,
        reference_delay=0.0,
        feedforward_delay=0.0,
        gravity_path="feedforward",
        hold="zoh",
    )
    ctrl = Controller(controller.robot, cfg)
    hand_held = _hand_held(controller)
    base = _base_rows(base_in_world) if hand_held else None
    n = len(base) if hand_held else 1
    tool = BodyState.at_rest(np.repeat(tool_in_world[None], n, axis=0))
    if hand_held:
        _tangent_states(ctrl, tool, base)
    plan = ctrl.plan(tool, base)
    ff_bare = plan.feedforward  # without the gravity forces
    if cfg.gravity_compensation:
        ff_bare = ff_bare - _gravity(ctrl, plan, tool, base)
    omega = cfg.omega
    e0 = np.zeros(plan.q_d.shape[1]) if error0 is None else np.asarray(error0, float)
    pd_mass = plan.mass_matrix @ (omega * omega * e0)
    n_b = BASE_AXES if hand_held else 0
    return ControllerLinearisation(
        q_d=_gains(plan.q_d, n_b),
        qd_d=_gains(plan.qd_d, n_b),
        feedforward=_gains(ff_bare, n_b),
        gravity=_gains(plan.feedforward - ff_bare, n_b),
        mass_pd=_gains(pd_mass, n_b),
        mass_matrix=plan.mass_matrix[0],
        q_d0=plan.q_d[0],
        feedforward0=plan.feedforward[0],
        mass_matrix_rows=plan.mass_matrix,
    )


def with_static_error(
    lin: ControllerLinearisation, omega: float, error0: np.ndarray
) -> ControllerLinearisation:
    """``lin`` with its ``mass_pd`` gains at the static error ``error0`` instead: what
    :func:`linearise_controller` with ``error0`` gives, bit for bit, without planning again
    (only the PD's mass-matrix term depends on the static error).

    Args:
        lin: a linearisation that kept its ``mass_matrix_rows``.
        omega: [1/s] the controller's Ω.
        error0: (n_a,) [m or rad] static error ``q_d − q``.

    Raises:
        InvalidInputError: ``lin`` kept no ``mass_matrix_rows``.
    """
    rows = lin.mass_matrix_rows
    if rows is None:
        raise InvalidInputError(
            "lin", "a linearisation without its mass_matrix_rows (linearise_controller keeps them)"
        )
    e0 = np.asarray(error0, dtype=float)
    n_b = lin.q_d["pose"].shape[1]
    return dataclasses.replace(lin, mass_pd=_gains(rows @ (omega * omega * e0), n_b))


def _tangent_states(ctrl: Controller, tool: BodyState, base: BodyState) -> None:
    """The chain's states of :func:`_base_rows` handed to ``ctrl``'s plan (a Pinocchio
    control model whose feed-forward member, if it has a chain, has the same): the rows at
    the base's pose at rest by the chain's tool IK (one solve, the rate rows repeating
    it), each pose row ``q_0 ⊕ ±h t_k`` at rest, ``t_k`` the closures' and the held tool's
    tangent for the root's velocity ``e_k`` (its body axes, Pinocchio's free-flyer
    increment, the rows' ``exp6``). The central difference over the tangent's two points
    is the one over the closed chain's (its IK's) to second order in the step, as the
    difference itself is: no IK per pose row."""
    model = ctrl.model
    if not isinstance(model, PinocchioControlModel):
        return
    chain = model.chain
    if getattr(ctrl.feedforward, "chain", chain) is not chain or chain.tool_frame is None:
        return
    n = len(base)

    def rows(state: BodyState, which: np.ndarray) -> BodyState:
        return BodyState._unchecked(
            state.pose[which], state.twist[which], state.acceleration[which]
        )

    rates = np.arange(1 + 2 * BASE_AXES, n)  # the rate rows, at row 0's poses
    q_0, v_0, a_0 = chain.tool_states(rows(tool, np.array([0])), rows(base, np.array([0])))
    q0 = q_0[0]
    qs = np.empty((n, chain.nq))
    vs, accs = np.zeros((n, chain.nv)), np.zeros((n, chain.nv))
    qs[0], vs[0], accs[0] = q0, v_0[0], a_0[0]
    qs[rates] = q0
    system, free = chain._tool_system(q0)
    vs[rates], accs[rates] = chain._tool_motions_at(
        q0, system, free, rows(tool, rates), rows(base, rates)
    )
    # the tangents of the root's velocities e_k, their solves in one LU
    root_v = chain.root_v[:BASE_AXES]
    tangents = np.zeros((BASE_AXES, chain.nv))
    tangents[np.arange(BASE_AXES), root_v] = 1.0
    tangents[:, free] = closures._solve_columns(system[:, free], -system[:, root_v]).T
    for k in range(BASE_AXES):
        for j, sign in enumerate((1.0, -1.0)):
            qs[1 + 2 * k + j] = pin.integrate(chain.model, q0, sign * POSE_STEP * tangents[k])
    keep_states(chain, tool, base, (qs, vs, accs))


def _gravity(ctrl: Controller, plan, tool: BodyState, base: BodyState | None) -> np.ndarray:
    """(n, n_a) [N or N m] the gravity forces inside ``plan``'s feed-forward: what
    ``Controller.plan`` without gravity compensation subtracts (the member's named
    ``"gravity"`` component, else its ``gravity`` on the same path), without planning twice
    (every timing option is off, so the feed-forward's path is the measured base itself)."""
    if "gravity" in plan.components:
        return plan.components["gravity"]
    return ctrl.feedforward.gravity(tool, base)


def _hand_held(controller: Controller) -> bool:
    """Whether the controller's robot has a hand-held root (its chain's ``root``)."""
    return as_chain(controller.robot).root == "free"


__all__ = [
    "BASE_AXES",
    "POSE_STEP",
    "RATE_STEP",
    "ControllerLinearisation",
    "linearise_controller",
    "with_static_error",
]
