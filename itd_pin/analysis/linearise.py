r"""Linearisations about a tool pose held at rest: the plant (Pinocchio) and the controller.

Any closed chain (:class:`~itd_pin.model.chain.ClosedChain`), its root fixed or hand-held;
what the robot supplies beyond its chain is :class:`~itd_pin.analysis.hooks.LinearisationHooks`
(a chain's own, or the ITD II's closed forms).

**Plant.** The closed chain under a prescribed base, reduced onto the ``n_a`` actuator
coordinates :math:`q_a` with the base deviation :math:`b` (6 for a hand-held root, the
base's own axes: translation [m], rotation vector [rad]; none for a fixed root) as an
input:

.. math::

   \delta\ddot q_a = K\,\delta q_a + D\,\delta\dot q_a + B\,\delta F
                     + E_b\,b + E_{\dot b}\,\dot b + E_{\ddot b}\,\ddot b .

The derivatives come from Pinocchio's ``computeConstraintDynamicsDerivatives``
on the plant's own constraint set (the loop closures plus, for a hand-held root, the 6-D
base–world constraint), contracted with the closure-consistent tangent
directions: a unit actuator shift moves the tool and the passive joints as
``J_p v_p = -J_a e_i`` demands (the closure Jacobian); a base deviation moves
the whole mechanism rigidly. The base's prescribed acceleration enters the KKT
system linearly, so :math:`E_{\ddot b}` is the response to unit prescribed
accelerations (exact: the solve is linear in its right-hand side). Friction,
if the plant has it, enters through its slope at rest (viscous plus
``coulomb / smoothing_velocity``). The linearisation point is the plant's
static equilibrium under the controller (the pose where the PD force plus the
controller's gravity feed-forward holds the *plant*), found by a fixed-point
iteration; it differs from the desired pose by the static error of a wrong
gravity model. ``tests/analysis/test_frequency.py`` checks every matrix against
central differences of :meth:`~itd_pin.simulation.plant.Plant.acceleration`.

**Controller.** :mod:`itd_pin.analysis.linear_controller` (re-exported here).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.analysis.hooks import (
    TOOL,
    LinearisableRobot,
    LinearisationHooks,
    check_robot,
    linearisation_hooks,
    points,
)
from itd_pin.analysis.linear_controller import (
    BASE_AXES,
    POSE_STEP,
    RATE_STEP,
    ControllerLinearisation,
    linearise_controller,
)
from itd_pin.control.controller import Controller
from itd_pin.exceptions import ConvergenceError, InvalidInputError
from itd_pin.model import closures
from itd_pin.simulation.plant import Plant

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class _Coordinates:
    """Where the actuators and the root sit in ``q`` and ``v`` (the plant's chain)."""

    actuated_q: np.ndarray
    actuated_v: np.ndarray
    root_v: np.ndarray


def _coordinates(plant: Plant) -> _Coordinates:
    """The plant chain's actuated coordinates and root.

    Raises:
        InvalidInputError: An actuator with two configuration coordinates (an unbounded
            revolute joint's ``(cos, sin)``): no actuator shift in ``q``.
    """
    chain = plant.chain
    if chain.actuated_q is None:
        raise InvalidInputError(
            "robot",
            f"{chain.source}: an actuated joint without limits (a continuous revolute, two "
            "configuration coordinates) cannot be linearised: give it position limits",
        )
    return _Coordinates(chain.actuated_q, chain.actuated_v, chain.root_v)


@dataclass(frozen=True, eq=False)
class PlantLinearisation:
    """The plant reduced onto the actuator coordinates about a pose at rest.

    ``n_a`` actuators; ``n_b`` base axes (6 for a hand-held root, 0 for a fixed one). Base
    deviations ``b`` are in the base's own axes at rest (the axes of ``motion.sine``'s
    centre): translation [m], rotation vector [rad]; ``b_dot``, ``b_ddot`` their first and
    second time derivatives. Actuator units: [m] (prismatic) or [rad] (revolute), forces
    [N] or [N m].

    Attributes:
        stiffness: (n_a, n_a) ``K`` [1/s²] in ``q̈_a = K q_a + D q̇_a + B F + E_b b + ...``.
        damping: (n_a, n_a) ``D`` [1/s].
        force_gain: (n_a, n_a) ``B`` [m/(N s²)].
        base_pose: (n_a, n_b) ``E_b`` [1/s²].
        base_twist: (n_a, n_b) ``E_ḃ`` [1/s].
        base_acceleration: (n_a, n_b) ``E_b̈`` [-].
        points: ``{name: (6, n_a + n_b)}`` ``[C_q, C_b]``: each output point's deviation
            (world axes, position [m] of the point's frame origin, rotation vector [rad])
            per actuator shift and per base deviation; ``"tool"`` first (:attr:`tool`),
            then the robot's own (the hooks' ``points``: the ITD II's ``"drill_tip"``).
        q: (nq,) the linearisation point (full Pinocchio configuration).
        actuator_q: (n_a,) its actuator positions (``slider_q``: the old name).
        holding_force: (n_a,) the plant's actuator forces at rest there.
        tool_in_base: (4, 4) the plant's tool pose there (in the root).
    """

    stiffness: np.ndarray
    damping: np.ndarray
    force_gain: np.ndarray
    base_pose: np.ndarray
    base_twist: np.ndarray
    base_acceleration: np.ndarray
    points: dict[str, np.ndarray]
    q: np.ndarray
    actuator_q: np.ndarray
    holding_force: np.ndarray
    tool_in_base: np.ndarray

    @property
    def tool(self) -> np.ndarray:
        """(6, n_a + n_b) ``[C_q, C_b]`` at the tool frame's origin (``points["tool"]``)."""
        return self.points[TOOL]

    @property
    def drill_tip(self) -> np.ndarray | None:
        """Deprecated: ``points.get("drill_tip")`` (the ITD II's point; ``None`` without)."""
        warnings.warn(
            "PlantLinearisation.drill_tip is deprecated: use points['drill_tip']",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.points.get("drill_tip")

    @property
    def n_actuated(self) -> int:
        """``n_a``: the number of actuators."""
        return self.stiffness.shape[0]

    @property
    def slider_q(self) -> np.ndarray:
        """``actuator_q`` (deprecated name)."""
        warnings.warn(
            "PlantLinearisation.slider_q is deprecated: use actuator_q",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.actuator_q


def _passive_solve(jac_passive: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``jac_passive⁻¹ rhs``; least squares where redundant closure rows make it tall (a
    planar loop closed by a 3-D constraint: consistent rows, the solution exact)."""
    if jac_passive.shape[0] == jac_passive.shape[1]:
        return np.linalg.solve(jac_passive, rhs)
    return np.linalg.lstsq(jac_passive, rhs, rcond=None)[0]


def _tangent_maps(plant: Plant, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(nv, n_a) and (nv, n_b) tangent directions of a unit actuator shift and of a unit
    base deviation.

    Actuator shifts move the passive coordinates (tool, passive joints) as the
    loop closures demand, base held; a base deviation moves everything rigidly.
    """
    model, idx = plant.model, _coordinates(plant)
    n_a = len(idx.actuated_v)
    jac = closures.closure_jacobian(plant.clm, plant.data, q)
    base_v = idx.root_v
    passive = np.setdiff1d(np.arange(model.nv), np.r_[base_v, idx.actuated_v])
    g_s = np.zeros((model.nv, n_a))
    g_s[idx.actuated_v, np.arange(n_a)] = 1.0
    g_s[passive] = -_passive_solve(jac[:, passive], jac[:, idx.actuated_v])
    g_b = np.zeros((model.nv, base_v.size))
    if base_v.size:
        g_b[base_v, np.arange(base_v.size)] = 1.0
        g_b[passive] = -_passive_solve(jac[:, passive], jac[:, base_v])
    return g_s, g_b


def configuration_for_actuators(
    plant: Plant, q_guess: np.ndarray, actuator_q: np.ndarray
) -> np.ndarray:
    """Full configuration on the closures with the base and the actuators held at
    ``actuator_q`` (n_a,) (forward kinematics from ``q_guess``).

    Raises:
        ConvergenceError: no assembly near ``q_guess``.
    """
    idx = _coordinates(plant)
    q = q_guess.copy()
    q[idx.actuated_q] = actuator_q
    fixed = np.r_[idx.root_v, idx.actuated_v]
    return closures.project_configuration(plant.clm, plant.data, q, fixed_dofs=fixed, tol=1e-14)


def configuration_for_sliders(
    plant: Plant, q_guess: np.ndarray, slider_q: np.ndarray
) -> np.ndarray:
    """:func:`configuration_for_actuators` (deprecated name)."""
    warnings.warn(
        "configuration_for_sliders is deprecated: use configuration_for_actuators",
        DeprecationWarning,
        stacklevel=2,
    )
    return configuration_for_actuators(plant, q_guess, slider_q)


def holding_force(plant: Plant, q: np.ndarray) -> np.ndarray:
    """(n_a,) [N or N m] actuator forces that hold the plant at rest in configuration ``q``
    (the hooks' ``holding_force``: a chain's inverse dynamics at rest, the ITD II's
    Pinocchio model of the plant's struts)."""
    return linearisation_hooks(plant.robot).holding_force(plant, q)


def equilibrium(
    plant: Plant,
    controller: Controller,
    tool_in_world: np.ndarray,
    base_in_world: np.ndarray,
    lin: ControllerLinearisation | None = None,
    tol: float = 1e-13,
) -> np.ndarray:
    """The plant's configuration at rest under the controller (static error included).

    Fixed point of ``q_a = q_d0 − (Ω² M_q)⁻¹ (F_hold(q_a) − F_FF0)``: the PD force
    of the static error supplies what the feed-forward's gravity model misses. It
    starts from the hooks' assembly of the desired pose.

    Args:
        plant: the plant (the true mechanism).
        controller: the controller (its model).
        tool_in_world: (4, 4) desired tool pose.
        base_in_world: (4, 4) base pose at rest (the identity for a fixed root).
        lin: the controller's linearisation there (``None``: computed).
        tol: [m or rad] the fixed point's convergence bound on the actuator positions.

    Raises:
        ConvergenceError: no equilibrium within 30 iterations.
    """
    hooks = linearisation_hooks(plant.robot)
    q = hooks.configuration(plant, tool_in_world, base_in_world)
    if lin is None:
        lin = linearise_controller(controller, tool_in_world, base_in_world)
    omega = controller.config.omega
    gain = np.linalg.inv(omega * omega * lin.mass_matrix)
    qs = lin.q_d0.copy()
    step = np.inf
    for _ in range(30):
        q = configuration_for_actuators(plant, q, qs)
        new = lin.q_d0 - gain @ (hooks.holding_force(plant, q) - lin.feedforward0)
        step = float(np.abs(new - qs).max())
        qs = new
        if step <= tol:
            return configuration_for_actuators(plant, q, qs)
    raise ConvergenceError("no static equilibrium of the plant under the controller", step, 30)


def _fixed_root_derivatives(plant: Plant, q, f0, g_s) -> tuple[np.ndarray, ...]:
    """``(K, D, B)`` of a fixed-root plant by central differences of ``constraintDynamics``
    along the tangent directions ``g_s`` (friction aside, as Pinocchio's derivatives).

    Pinocchio 4.x's ``computeConstraintDynamicsDerivatives`` misses the column of the first
    velocity coordinate on a fixed-root model (measured against central differences:
    O(1) off on the example Delta and five-bar; the hand-held ITD II and Gough–Stewart
    match them to 1e-6). Steps: 1e-6 in ``q`` (error O(h²) and rounding ~1e-10), 1e-7 in
    ``v`` (the accelerations are quadratic in ``v`` at rest: exact to rounding); the
    forces enter linearly (exact).
    """
    model, data, act = plant.model, plant.data, plant.chain.actuated_v
    tau0 = np.zeros(model.nv)
    tau0[act] = f0
    zero = np.zeros(model.nv)

    def acc(qq, vv, tau):
        a = pin.constraintDynamics(
            model,
            data,
            qq,
            vv,
            tau,
            plant.constraint_models,
            plant.constraint_datas,
            plant.proximal,
        )
        return a[act]

    h_q, h_v = 1e-6, 1e-7
    k_cols, d_cols, b_cols = [], [], []
    for g in g_s.T:
        plus, minus = pin.integrate(model, q, h_q * g), pin.integrate(model, q, -h_q * g)
        k_cols.append((acc(plus, zero, tau0) - acc(minus, zero, tau0)) / (2.0 * h_q))
        d_cols.append((acc(q, h_v * g, tau0) - acc(q, -h_v * g, tau0)) / (2.0 * h_v))
    for j in act:
        unit = np.zeros(model.nv)
        unit[j] = 1.0  # [N] or [N m]
        b_cols.append((acc(q, zero, tau0 + unit) - acc(q, zero, tau0 - unit)) / 2.0)
    return np.column_stack(k_cols), np.column_stack(d_cols), np.column_stack(b_cols)


def _base_acceleration_gain(plant: Plant, q, f0, a0, rows) -> np.ndarray:
    """(n_a, n_b) ``E_b̈``: the actuators' acceleration per unit prescribed base
    acceleration (it enters the KKT right-hand side linearly: exact)."""
    n_b = BASE_AXES if plant.hand_held else 0
    v0 = np.zeros(plant.model.nv)
    e_acc = np.empty((len(rows), n_b))
    for k in range(n_b):
        unit = np.zeros(6)
        unit[k] = 1.0
        a = plant.acceleration(q, v0, f0, pin.Motion(unit[:3], unit[3:]))
        e_acc[:, k] = (a - a0)[rows]
    return e_acc


def _outputs(plant: Plant, q, g_s, g_b) -> dict:
    """``{point: (6, n_a + n_b)}``: each output frame's deviation (world axes) per actuator
    shift and per base deviation."""
    model, data = plant.model, plant.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out = {}
    for name, frame in points(plant).items():
        jac = pin.getFrameJacobian(model, data, frame, LWA)
        out[name] = np.hstack([jac @ g_s, jac @ g_b])
    return out


def linearise_plant(plant: Plant, q: np.ndarray) -> PlantLinearisation:
    """Linearise the plant about configuration ``q`` (on the closures) at rest.

    Uses ``pin.computeConstraintDynamicsDerivatives`` after ``constraintDynamics``
    with the plant's constraint set and the holding force at ``q`` (a fixed root: central
    differences of ``constraintDynamics``, :func:`_fixed_root_derivatives`).

    Args:
        plant: the plant.
        q: (nq,) configuration on the closures (:func:`equilibrium`).

    Raises:
        InvalidInputError: ``q`` not a finite (nq,) vector; closures with redundant rows
            (their constraint forces, hence Pinocchio's derivatives, are not unique).
        ConvergenceError: the holding force does not hold the plant at rest in ``q``.
    """
    model, data, idx = plant.model, plant.data, _coordinates(plant)
    if not np.all(np.isfinite(q)) or q.shape != (model.nq,):
        raise InvalidInputError("q", f"expected a finite ({model.nq},) configuration")
    chain = plant.chain
    if chain.closure_rank < plant.clm.n_constraints:
        raise InvalidInputError(
            "robot",
            f"{chain.source}: its closures have redundant rows (rank {chain.closure_rank} of "
            f"{plant.clm.n_constraints}: a planar loop closed by a 3-D constraint); Pinocchio's "
            "constraint-dynamics derivatives need independent rows (close the loop with "
            "independent constraints)",
        )
    f0 = holding_force(plant, q)
    v0 = np.zeros(model.nv)
    a0 = plant.acceleration(q, v0, f0, pin.Motion.Zero())
    rows = idx.actuated_v
    if np.abs(a0[rows]).max() > 1e-8:
        raise ConvergenceError(
            "the holding force does not hold the plant at rest", float(np.abs(a0[rows]).max()), 1
        )
    if plant.hand_held:
        ddq_dq, ddq_dv, ddq_dtau = pin.computeConstraintDynamicsDerivatives(
            model, data, plant.constraint_models, plant.constraint_datas, plant.proximal
        )[:3]
        g_s, g_b = _tangent_maps(plant, q)  # after the derivatives: it runs the kinematics
        b_force = ddq_dtau[np.ix_(rows, idx.actuated_v)]
        stiffness = ddq_dq[rows] @ g_s
        damping = ddq_dv[rows] @ g_s
        base_pose, base_twist = ddq_dq[rows] @ g_b, ddq_dv[rows] @ g_b
    else:
        g_s, g_b = _tangent_maps(plant, q)
        stiffness, damping, b_force = _fixed_root_derivatives(plant, q, f0, g_s)
        base_pose, base_twist = np.zeros((len(rows), 0)), np.zeros((len(rows), 0))
    fr = plant.friction  # sized: one coefficient per actuator
    if fr is not None:
        slope = fr.viscous + fr.coulomb / fr.smoothing_velocity  # -dF_friction/dv at v = 0
        damping = damping - b_force * slope[None, :]
    e_acc = _base_acceleration_gain(plant, q, f0, a0, rows)
    outputs = _outputs(plant, q, g_s, g_b)
    tool, base = plant.poses(q)
    return PlantLinearisation(
        stiffness=stiffness,
        damping=damping,
        force_gain=b_force,
        base_pose=base_pose,
        base_twist=base_twist,
        base_acceleration=e_acc,
        points=outputs,
        q=q.copy(),
        actuator_q=q[idx.actuated_q].copy(),
        holding_force=f0,
        tool_in_base=np.linalg.inv(base) @ tool,
    )


__all__ = [
    "BASE_AXES",
    "POSE_STEP",
    "RATE_STEP",
    "ControllerLinearisation",
    "LinearisableRobot",
    "LinearisationHooks",
    "PlantLinearisation",
    "check_robot",
    "configuration_for_actuators",
    "configuration_for_sliders",
    "equilibrium",
    "holding_force",
    "linearise_controller",
    "linearise_plant",
]
