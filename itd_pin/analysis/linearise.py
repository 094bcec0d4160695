r"""Linearisations about a tool pose held at rest: the plant (Pinocchio) and the controller.

**Plant.** The closed chain under a prescribed base, reduced onto the six
actuator coordinates :math:`q_s` (slider shifts) with the base deviation
:math:`b` (6, the base's own axes: translation [m], rotation vector [rad]) as
an input:

.. math::

   \delta\ddot q_s = K\,\delta q_s + D\,\delta\dot q_s + B\,\delta F
                     + E_b\,b + E_{\dot b}\,\dot b + E_{\ddot b}\,\ddot b .

The derivatives come from Pinocchio's ``computeConstraintDynamicsDerivatives``
on the plant's own constraint set (six 3-D loop closures plus the 6-D
base–world constraint), contracted with the closure-consistent tangent
directions: a unit slider shift moves the tool and the struts as
``J_p v_p = -J_a e_i`` demands (the closure Jacobian); a base deviation moves
the whole mechanism rigidly. The base's prescribed acceleration enters the KKT
system linearly, so :math:`E_{\ddot b}` is the response to unit prescribed
accelerations (exact: the solve is linear in its right-hand side). Friction,
if the plant has it, enters through its slope at rest (viscous plus
``coulomb / smoothing_velocity``). The linearisation point is the plant's
static equilibrium under the controller (the pose where the PD force plus the
controller's gravity feed-forward holds the *plant*), found by a fixed-point
iteration; it differs from the desired pose by the static error of a wrong
gravity model. ``tests/test_frequency.py`` checks every matrix against
central differences of :meth:`~itd_pin.simulation.plant.Plant.acceleration`.

**Controller.** References, mass matrix and feed-forward of
:meth:`~itd_pin.control.controller.Controller.plan` (the controller's own
model, so model errors and perturbed parameters show), linearised in the
measured base pose, twist and acceleration by central differences of ``plan``
itself on one batch (exact for the twist and the acceleration, in which the
forces are at most quadratic at rest; second order in the pose step for the
pose).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin

from itd_pin.control.controller import Controller
from itd_pin.exceptions import ConvergenceError, InvalidInputError
from itd_pin.model import closures
from itd_pin.simulation.plant import Plant
from itd_pin.state import BodyState

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
BASE_AXES = 6
"""Base deviations: translation x, y, z [m] and rotation vector [rad], the base's own axes."""
POSE_STEP = 1e-6
"""[m, rad] central-difference step of the controller linearisation in the base pose."""
RATE_STEP = 1e-2
"""[m/s, rad/s, m/s², rad/s²] step in the base twist and acceleration (the forces are at
most quadratic in them at rest, so central differences are exact)."""


class LinearisableRobot(Protocol):
    """What the linearisation asks of the robot that owns the plant's chain and the
    controller's model, beyond :class:`~itd_pin.simulation.plant.Plant` and
    :class:`~itd_pin.control.controller.Controller` (the ITD II's ``Robot`` provides it):

    * ``params``: ``tool_home_in_base`` (4, 4) and the workspace box,
      ``workspace_translation`` [m] and ``workspace_rotation`` [rad];
    * ``indices``: ``slider_q``, ``slider_v`` (the actuated coordinates), ``base_v`` (a
      slice: the hand-held root), ``tool_frame``, ``drill_tip_frame`` (the two outputs);
    * ``configuration(tool_in_world, base_in_world, strut_model) -> q`` (the assembly);
    * ``actuator_forces(tool, base, model, check_limits)``: ``.total`` (n, n_a) [N], the
      model ``"pinocchio_" + strut_model`` the plant's own inverse dynamics.
    """

    params: object
    indices: object

    def configuration(self, tool_in_world, base_in_world, strut_model: str):
        """The assembly ``q`` of the chain for these tool and base poses (world)."""

    def actuator_forces(self, tool, base, model: str, check_limits: bool = True):
        """The inverse dynamics of ``model``: ``.total`` (n, n_a) [N]."""


_PROTOCOL = ("params", "indices", "configuration", "actuator_forces")


def check_robot(robot, name: str = "robot"):
    """``robot`` if it provides :class:`LinearisableRobot` (read from its type and its own
    attributes: no property is evaluated).

    Raises:
        InvalidInputError: A member is missing (named).
    """
    own = getattr(robot, "__dict__", {})
    missing = [m for m in _PROTOCOL if not (m in own or hasattr(type(robot), m))]
    if missing:
        raise InvalidInputError(
            name,
            f"expected a Robot (params, indices, configuration, actuator_forces: the "
            f"linearisation's protocol), got {type(robot).__name__} without {missing}",
        )
    return robot


def _indices(plant: Plant):
    """The index maps of the plant's robot (:class:`LinearisableRobot`)."""
    return check_robot(plant.robot, "plant").indices


@dataclass(frozen=True, eq=False)
class PlantLinearisation:
    """The plant reduced onto the actuator coordinates about a pose at rest.

    Base deviations ``b`` are in the base's own axes at rest (the axes of
    ``motion.sine``'s centre): translation [m], rotation vector [rad]; ``b_dot``,
    ``b_ddot`` their first and second time derivatives.

    Attributes:
        stiffness: (6, 6) ``K`` [1/s²] in ``q̈_s = K q_s + D q̇_s + B F + E_b b + ...``.
        damping: (6, 6) ``D`` [1/s].
        force_gain: (6, 6) ``B`` [m/(N s²)].
        base_pose: (6, 6) ``E_b`` [1/s²].
        base_twist: (6, 6) ``E_ḃ`` [1/s].
        base_acceleration: (6, 6) ``E_b̈`` [-].
        tool: (6, 12) ``[C_q, C_b]``: tool deviation (world axes, position [m] of the
            tool frame's origin, rotation vector [rad]) per slider shift and per base deviation.
        drill_tip: (6, 12): the same at the drill tip.
        q: (nq,) the linearisation point (full Pinocchio configuration).
        slider_q: (6,) [m] its slider positions.
        holding_force: (6,) [N] the plant's actuator forces at rest there.
        tool_in_base: (4, 4) the plant's tool pose there.
    """

    stiffness: np.ndarray
    damping: np.ndarray
    force_gain: np.ndarray
    base_pose: np.ndarray
    base_twist: np.ndarray
    base_acceleration: np.ndarray
    tool: np.ndarray
    drill_tip: np.ndarray
    q: np.ndarray
    slider_q: np.ndarray
    holding_force: np.ndarray
    tool_in_base: np.ndarray


@dataclass(frozen=True, eq=False)
class ControllerLinearisation:
    """First-order controller signals per measured base deviation (base axes at rest).

    Each gain is a dict ``{"pose", "twist", "acceleration"}`` of (6, 6) matrices:
    the change of the signal per unit change of the measured base's pose,
    twist and acceleration.

    Attributes:
        q_d: [m per unit] references.
        qd_d: [m/s per unit] reference rates.
        feedforward: [N per unit] feed-forward without the gravity forces.
        gravity: [N per unit] the gravity forces' part (zero without gravity compensation).
        mass_pd: [N per unit] the PD force's change through its mass matrix at the
            equilibrium error (``∂M_q/∂b · (Ω² e_0)``; zero without a static error).
        mass_matrix: (6, 6) [kg] ``M_q`` at the reference pose.
        q_d0: (6,) [m] reference at rest.
        feedforward0: (6,) [N] feed-forward at rest (gravity included per the switch).
    """

    q_d: dict
    qd_d: dict
    feedforward: dict
    gravity: dict
    mass_pd: dict
    mass_matrix: np.ndarray
    q_d0: np.ndarray
    feedforward0: np.ndarray


def _base_direction(k: int, step: float, base_in_world: np.ndarray) -> BodyState:
    """``exp`` of a base-axes pose deviation ``step e_k`` applied to the base at rest."""
    delta = np.zeros(6)
    delta[k] = step
    pose = base_in_world @ pin.exp6(pin.Motion(delta[:3], delta[3:])).homogeneous
    return BodyState.at_rest(pose)


def linearise_controller(
    controller: Controller, tool_in_world: np.ndarray, base_in_world: np.ndarray, error0=None
) -> ControllerLinearisation:
    """Linearise :meth:`Controller.plan` in the measured base motion about rest.

    The timing options (path delays, ``delay_compensation``, ``ff_lead``, the hold's
    lead, the gravity path) are linear operators on the sampled signals and are
    applied by the frequency response in the z-domain, so ``plan`` is evaluated here
    with all of them off, and once more without gravity to split the gravity forces
    from the rest of the feed-forward.

    Args:
        controller: the controller (its robot is the controller's model).
        tool_in_world: (4, 4) desired tool pose (held still).
        base_in_world: (4, 4) base pose at rest.
        error0: (6,) [m] static error ``q_d − q`` at the operating point (for the
            mass-matrix term of the PD); ``None``: zero.
    """
    # every path on the same, undelayed, unpredicted measurement: the frequency response
    # applies each path's delay and prediction itself
    cfg = dataclasses.replace(
        controller.config,
        delay_compensation=0.0,
        ff_lead=0.0,
        reference_delay=0.0,
        feedforward_delay=0.0,
        gravity_path="feedforward",
        hold="zoh",
    )
    ctrl = Controller(controller.robot, cfg)
    bare = Controller(controller.robot, dataclasses.replace(cfg, gravity_compensation=False))
    rot = base_in_world[:3, :3]
    rows = [BodyState.at_rest(base_in_world)]
    for k in range(BASE_AXES):
        for sign in (1.0, -1.0):
            rows.append(_base_direction(k, sign * POSE_STEP, base_in_world))
    for kind in ("twist", "acceleration"):
        for k in range(BASE_AXES):
            for sign in (1.0, -1.0):
                local = np.zeros(6)
                local[k] = sign * RATE_STEP
                world = np.r_[rot @ local[:3], rot @ local[3:]]
                zero = np.zeros(6)
                if kind == "twist":
                    rows.append(BodyState(base_in_world, world, zero))
                else:
                    rows.append(BodyState(base_in_world, zero, world))
    base = BodyState.stack(rows)
    tool = BodyState.at_rest(np.repeat(tool_in_world[None], len(rows), axis=0))
    plan = ctrl.plan(tool, base)
    ff_bare = bare.plan(tool, base).feedforward  # without the gravity forces
    omega = cfg.omega
    e0 = np.zeros(plan.q_d.shape[1]) if error0 is None else np.asarray(error0, float)
    pd_mass = plan.mass_matrix @ (omega * omega * e0)

    def gains(signal):
        out = {}
        for j, (kind, step) in enumerate(
            (("pose", POSE_STEP), ("twist", RATE_STEP), ("acceleration", RATE_STEP))
        ):
            plus = signal[1 + 12 * j : 13 + 12 * j : 2]
            minus = signal[2 + 12 * j : 13 + 12 * j : 2]
            out[kind] = ((plus - minus) / (2.0 * step)).T
        return out

    return ControllerLinearisation(
        q_d=gains(plan.q_d),
        qd_d=gains(plan.qd_d),
        feedforward=gains(ff_bare),
        gravity=gains(plan.feedforward - ff_bare),
        mass_pd=gains(pd_mass),
        mass_matrix=plan.mass_matrix[0],
        q_d0=plan.q_d[0],
        feedforward0=plan.feedforward[0],
    )


def _tangent_maps(plant: Plant, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(nv, 6) tangent directions of a unit slider shift and of a unit base deviation.

    Slider shifts move the passive coordinates (tool, universal joints) as the
    loop closures demand, base held; a base deviation moves everything rigidly.
    """
    model, idx = plant.model, _indices(plant)
    n_a = len(idx.slider_v)
    jac = closures.closure_jacobian(plant.clm, plant.data, q)
    base_v = np.arange(idx.base_v.start, idx.base_v.stop)
    passive = np.setdiff1d(np.arange(model.nv), np.r_[base_v, idx.slider_v])
    g_s = np.zeros((model.nv, n_a))
    g_s[idx.slider_v, np.arange(n_a)] = 1.0
    g_s[passive] = -np.linalg.solve(jac[:, passive], jac[:, idx.slider_v])
    g_b = np.zeros((model.nv, 6))
    g_b[base_v, np.arange(6)] = 1.0
    g_b[passive] = -np.linalg.solve(jac[:, passive], jac[:, base_v])
    return g_s, g_b


def configuration_for_sliders(
    plant: Plant, q_guess: np.ndarray, slider_q: np.ndarray
) -> np.ndarray:
    """Full configuration on the closures with the base and the sliders held (forward kinematics).

    Raises:
        ConvergenceError: no assembly near ``q_guess``.
    """
    idx = _indices(plant)
    q = q_guess.copy()
    q[idx.slider_q] = slider_q
    fixed = np.r_[np.arange(idx.base_v.start, idx.base_v.stop), idx.slider_v]
    return closures.project_configuration(plant.clm, plant.data, q, fixed_dofs=fixed, tol=1e-14)


def holding_force(plant: Plant, q: np.ndarray) -> np.ndarray:
    """(6,) [N] actuator forces that hold the plant at rest in configuration ``q``."""
    tool, base = plant.poses(q)
    forces = plant.robot.actuator_forces(
        BodyState.at_rest(tool),
        BodyState.at_rest(base),
        "pinocchio_" + plant.config.strut_model,
        check_limits=False,
    )
    return np.asarray(forces.total, dtype=float)


def equilibrium(
    plant: Plant,
    controller: Controller,
    tool_in_world: np.ndarray,
    base_in_world: np.ndarray,
    lin: ControllerLinearisation | None = None,
    tol: float = 1e-13,
) -> np.ndarray:
    """The plant's configuration at rest under the controller (static error included).

    Fixed point of ``q_s = q_d0 − (Ω² M_q)⁻¹ (F_hold(q_s) − F_FF0)``: the PD force
    of the static error supplies what the feed-forward's gravity model misses.

    Raises:
        ConvergenceError: no equilibrium within 30 iterations.
    """
    q = plant.robot.configuration(tool_in_world, base_in_world, plant.config.strut_model)
    if lin is None:
        lin = linearise_controller(controller, tool_in_world, base_in_world)
    omega = controller.config.omega
    gain = np.linalg.inv(omega * omega * lin.mass_matrix)
    qs = lin.q_d0.copy()
    step = np.inf
    for _ in range(30):
        q = configuration_for_sliders(plant, q, qs)
        new = lin.q_d0 - gain @ (holding_force(plant, q) - lin.feedforward0)
        step = float(np.abs(new - qs).max())
        qs = new
        if step <= tol:
            return configuration_for_sliders(plant, q, qs)
    raise ConvergenceError("no static equilibrium of the plant under the controller", step, 30)


def linearise_plant(plant: Plant, q: np.ndarray) -> PlantLinearisation:
    """Linearise the plant about configuration ``q`` (on the closures) at rest.

    Uses ``pin.computeConstraintDynamicsDerivatives`` after ``constraintDynamics``
    with the plant's constraint set and the holding force at ``q``.
    """
    model, data, idx = plant.model, plant.data, _indices(plant)
    if not np.all(np.isfinite(q)) or q.shape != (model.nq,):
        raise InvalidInputError("q", f"expected a finite ({model.nq},) configuration")
    f0 = holding_force(plant, q)
    v0 = np.zeros(model.nv)
    a0 = plant.acceleration(q, v0, f0, pin.Motion.Zero())
    if np.abs(a0[idx.slider_v]).max() > 1e-8:
        raise ConvergenceError(
            "the holding force does not hold the plant at rest",
            float(np.abs(a0[idx.slider_v]).max()),
            1,
        )
    ddq_dq, ddq_dv, ddq_dtau = pin.computeConstraintDynamicsDerivatives(
        model, data, plant.constraint_models, plant.constraint_datas, plant._prox
    )[:3]
    g_s, g_b = _tangent_maps(plant, q)
    rows = idx.slider_v
    b_force = ddq_dtau[np.ix_(rows, idx.slider_v)]
    stiffness = ddq_dq[rows] @ g_s
    damping = ddq_dv[rows] @ g_s
    fr = plant.friction  # sized: one coefficient per actuator
    if fr is not None:
        slope = fr.viscous + fr.coulomb / fr.smoothing_velocity  # -dF_friction/dv at v = 0
        damping = damping - b_force * slope[None, :]
    # the prescribed base acceleration enters the KKT right-hand side linearly: exact
    e_acc = np.empty((len(rows), BASE_AXES))
    for k in range(6):
        unit = np.zeros(6)
        unit[k] = 1.0
        a = plant.acceleration(q, v0, f0, pin.Motion(unit[:3], unit[3:]))
        e_acc[:, k] = (a - a0)[rows]
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    outputs = []
    for frame in (idx.tool_frame, idx.drill_tip_frame):
        jac = pin.getFrameJacobian(model, data, frame, LWA)
        outputs.append(np.hstack([jac @ g_s, jac @ g_b]))
    tool, base = plant.poses(q)
    return PlantLinearisation(
        stiffness=stiffness,
        damping=damping,
        force_gain=b_force,
        base_pose=ddq_dq[rows] @ g_b,
        base_twist=ddq_dv[rows] @ g_b,
        base_acceleration=e_acc,
        tool=outputs[0],
        drill_tip=outputs[1],
        q=q.copy(),
        slider_q=q[idx.slider_q].copy(),
        holding_force=f0,
        tool_in_base=np.linalg.inv(base) @ tool,
    )


__all__ = [
    "BASE_AXES",
    "ControllerLinearisation",
    "LinearisableRobot",
    "PlantLinearisation",
    "check_robot",
    "configuration_for_sliders",
    "equilibrium",
    "holding_force",
    "linearise_controller",
    "linearise_plant",
]
