"""The robot: parameters, generated URDF, Pinocchio models and kinematics in one object.

Its index maps (:class:`~itd_pin.robots.itd2.indices.RobotIndices`) and its workspace
check (:mod:`itd_pin.robots.itd2.workspace`) live beside it; both names stay importable
from here."""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_batched, as_float_array, check_homogeneous
from itd_pin.dynamics.closed_loop import ClosedLoopForces, closed_loop_inverse_dynamics
from itd_pin.exceptions import InvalidInputError
from itd_pin.model import closures
from itd_pin.model.loader import ClosedLoopModel, load_closed_loop_model
from itd_pin.robots.itd2 import _built, inverse, workspace
from itd_pin.robots.itd2 import kinematics as closed_form
from itd_pin.robots.itd2 import urdf as urdf_gen
from itd_pin.robots.itd2._fast import pack_parameters
from itd_pin.robots.itd2.dynamics import STANDARD_GRAVITY_WORLD
from itd_pin.robots.itd2.feedforward import (
    FORCE_MEMBERS,
    FORCE_MODELS,
    MASS_MODELS,
    register_members,
)
from itd_pin.robots.itd2.indices import RobotIndices, robot_indices
from itd_pin.robots.itd2.params import N_AXES, RobotParams
from itd_pin.robots.itd2.workspace import WorkspaceReport
from itd_pin.state import BodyState, local_motion

if TYPE_CHECKING:
    from itd_pin.analysis.hooks import LinearisationHooks
    from itd_pin.identification.regressor import IdentificationHooks
    from itd_pin.robots.itd2.models import ClosedFormControlModel, ItdChain
    from itd_pin.simulation.plant_config import PlantConfig

_body_motion = local_motion  # the old private name, kept for callers

_DEFAULT_PARAMS: list[RobotParams] = []


def _default_params() -> RobotParams:
    """:meth:`RobotParams.itd2`, made once and shared: the parameters are immutable (a
    frozen dataclass of read-only arrays), and every ``itd-pin simulate`` made them again
    (1 ms of its set-up: the layout and its checks)."""
    if not _DEFAULT_PARAMS:
        _DEFAULT_PARAMS.append(RobotParams.itd2())
    return _DEFAULT_PARAMS[0]


class Robot:
    """A hand-held hexapod: parameters, generated URDF, Pinocchio models, kinematics.

    Args:
        params: The mechanism; :meth:`RobotParams.itd2` when omitted.
        gravity_world: (3,) [m/s^2] gravity in the world (default (0, 0, -9.81)),
            used by every dynamics model.

    Attributes:
        params: The :class:`RobotParams`.
        gravity_world: (3,) [m/s^2].
    """

    def __init__(
        self, params: RobotParams | None = None, gravity_world: np.ndarray | None = None
    ) -> None:
        if params is None:
            params = _default_params()
        if not isinstance(params, RobotParams):
            raise InvalidInputError("params", f"expected RobotParams, got {type(params).__name__}")
        self.params = params
        self.gravity_world = (
            STANDARD_GRAVITY_WORLD.copy()
            if gravity_world is None
            else as_float_array(gravity_world, "gravity_world", (3,))
        )
        self._models: dict[str, ClosedLoopModel] = {}
        self._datas: dict[str, pin.Data] = {}

    @classmethod
    def itd2(cls) -> Robot:
        """The default ITD II-like robot (:meth:`RobotParams.itd2`)."""
        return cls(_default_params())

    # ------------------------------------------------------------- models
    def urdf_string(self, strut_model: str = "distributed") -> str:
        """The generated URDF (with ``<loop>`` elements) for ``strut_model``."""
        return urdf_gen.generate_urdf(self.params, strut_model)

    def mjcf_string(
        self,
        strut_model: str = "distributed",
        base_pose: np.ndarray | None = None,
        timestep: float = 1e-4,
    ) -> str:
        """MJCF of the same robot for MuJoCo, base held at ``base_pose`` (identity if omitted):
        the generic export of :meth:`chain` (:mod:`itd_pin.model.chain_mjcf`), loop
        closures with ``solref = (2 timestep, 1)``."""
        from itd_pin.model.chain_mjcf import chain_mjcf

        return chain_mjcf(
            self.chain(strut_model),
            root_in_world=base_pose,
            timestep=timestep,
            solref=(2.0 * timestep, 1.0),
        )

    def closed_loop(self, strut_model: str = "distributed") -> ClosedLoopModel:
        """The Pinocchio tree model and loop closures for ``strut_model`` (cached).

        Args:
            strut_model: ``"distributed"`` (uniform-rod struts) or ``"lumped"``
                (the paper's two end point masses).
        """
        if strut_model not in self._models:

            def build() -> ClosedLoopModel:
                clm = load_closed_loop_model(self.urdf_string(strut_model))
                clm.model.gravity = pin.Motion(self.gravity_world, np.zeros(3))
                return clm

            key = self._built_key(strut_model)
            clm = build() if key is None else _built.closed_loop(key, build)
            self._models[strut_model] = clm
            self._datas[strut_model] = clm.model.createData()
        return self._models[strut_model]

    def _built_key(self, strut_model: str) -> tuple | None:
        """The key of this robot's built model of ``strut_model`` among those shared by
        robots of equal parameters and gravity (:mod:`itd_pin.robots.itd2._built`; the
        gravity the model was built with), or ``None`` where the model is not a function
        of them alone (a subclass with its own :meth:`urdf_string`: built every time)."""
        if type(self).urdf_string is not Robot.urdf_string:
            return None
        keys = self.__dict__.setdefault("_built_keys", {})
        if strut_model not in keys:
            keys[strut_model] = _built.key(self.params, self.gravity_world, strut_model)
        return keys[strut_model]

    def chain(self, strut_model: str = "distributed") -> ItdChain:
        """The robot as a generic :class:`~itd_pin.model.chain.ClosedChain` (cached).

        Hand-held root, the six sliders ``actuator_i`` actuated, tool frame ``tool``;
        the same Pinocchio model as :meth:`closed_loop`. Everything generic (assembly,
        completion, inverse and forward dynamics, tool IK) runs through it; the
        closed form (eqs. 1-19) stays the robot's own and is checked against it. It is
        an :class:`~itd_pin.robots.itd2.models.ItdChain`: the plant's hooks (start state,
        assembly-mode check) use the closed form, its limits are the ``RobotParams``'.
        """
        cache = self.__dict__.setdefault("_chains", {})
        if strut_model not in cache:
            from itd_pin.model.chain import ActuatorLimits, Workspace
            from itd_pin.robots.itd2.models import ItdChain

            p = self.params
            home = p.tool_home_in_base
            key = self._built_key(strut_model)
            solve = lambda: self.configuration(home, None, strut_model)  # noqa: E731
            q_home = solve() if key is None else _built.home_configuration(key, solve)
            limits = ActuatorLimits(
                force=np.full(N_AXES, float(p.actuator_force_limit)),
                velocity=np.full(N_AXES, float(p.slider_velocity_limit)),
                position=p.stroke,
            )
            cache[strut_model] = ItdChain(
                self,
                strut_model,
                self.closed_loop(strut_model),
                [urdf_gen.slider_joint_name(i) for i in range(N_AXES)],
                root="free",
                tool=urdf_gen.TOOL_LINK,
                q_guess=q_home,
                source=f"itd2 ({strut_model} struts)",
                workspace=Workspace(home, np.r_[p.workspace_translation, p.workspace_rotation]),
                limits=limits,
            )
        return cache[strut_model]

    def view_extras(self) -> dict:
        """What the generic viewer (:class:`itd_pin.viz.Viewer`) shows beyond the chain: the
        paper's frames {B} (``base``) and {T} (``tool``) and the drill tip as triads, and a
        camera on the mechanism (its housing, sliders, struts and tool are URDF visuals)."""
        home_z = float(self.params.tool_home_in_base[2, 3])
        return {
            "frames": (urdf_gen.BASE_LINK, urdf_gen.TOOL_LINK, urdf_gen.DRILL_TIP_LINK),
            "camera_target": np.array([0.0, 0.0, 0.75 * home_z]),  # [m], world
            "camera_offset": np.array([0.14, -0.17, 0.08]),  # [m], world
        }

    def plant_settings(self, chain: ItdChain) -> dict:
        """``{"plant_strut_model": ...}``: the strut model of the plant's chain, the entry
        ``simulate()``'s settings have always carried for the ITD II (read by
        :func:`~itd_pin.simulation.loop.simulate` for its plant's robot)."""
        return {"plant_strut_model": chain.strut_model}

    def closed_chain(self, config: PlantConfig | None = None) -> ItdChain:
        """The plant's chain for a :class:`~itd_pin.simulation.plant.PlantConfig` (the
        protocol of :class:`~itd_pin.simulation.plant.Plant`): :meth:`chain` of the strut
        model its ``chain_options`` name (``{"strut_model": "lumped"}``; default
        ``"distributed"``), of a robot with the options' true ``params`` (``RobotParams``)
        when they differ.

        Raises:
            InvalidInputError: an option other than ``strut_model`` and ``params``, or an
                unknown model.
        """
        options = {} if config is None else config.chain_options
        if set(options) - {"strut_model", "params"}:
            raise InvalidInputError(
                "chain_options",
                f"the ITD II's plant takes strut_model and params only, got {sorted(options)}",
            )
        strut_model = options.get("strut_model", "distributed")
        params = options.get("params")
        robot = self
        if params is not None and params != self.params:
            robot = Robot(params, gravity_world=self.gravity_world)
        return robot.chain(strut_model)

    def control_model(self) -> ClosedFormControlModel:
        """The controller's model of this robot (the protocol of
        :class:`~itd_pin.control.controller.Controller`): the closed forms,
        :class:`~itd_pin.robots.itd2.models.ClosedFormControlModel`."""
        from itd_pin.robots.itd2.models import ClosedFormControlModel

        return ClosedFormControlModel(self)

    def identification_hooks(self) -> IdentificationHooks:
        """The identification's hooks for this robot (the protocol of
        :func:`~itd_pin.identification.regressor.identification_hooks`): its sliders and
        base, its closed-form states (:mod:`itd_pin.robots.itd2.identification`)."""
        from itd_pin.robots.itd2.identification import HOOKS

        return HOOKS

    def linearisation_hooks(self) -> LinearisationHooks:
        """The linearisation's hooks for this robot (the protocol of
        :func:`~itd_pin.analysis.hooks.linearisation_hooks`): its closed-form assembly,
        holding force and drill tip (:mod:`itd_pin.robots.itd2.linearisation`)."""
        from itd_pin.robots.itd2.linearisation import HOOKS

        return HOOKS

    def data(self, strut_model: str = "distributed") -> pin.Data:
        """A Pinocchio data object owned by the robot for ``strut_model``."""
        self.closed_loop(strut_model)
        return self._datas[strut_model]

    @property
    def model(self) -> pin.Model:
        """The Pinocchio model (distributed strut inertia) with a free-flyer base."""
        return self.closed_loop().model

    @property
    def constraint_models(self) -> pin.StdVec_RigidConstraintModel:
        """The six loop-closure ``RigidConstraintModel`` (CONTACT_3D), one per strut."""
        return self.closed_loop().constraint_models

    @cached_property
    def indices(self) -> RobotIndices:
        """Index maps into q, v and the frames (:class:`RobotIndices`)."""
        return robot_indices(self.closed_loop())

    # -------------------------------------------------- closed-form kinematics
    def slider_positions(self, tool_in_base: np.ndarray, check_limits: bool = True) -> np.ndarray:
        """Actuator positions [m] relative to home for a tool pose, eqs. (1)–(5).

        Args:
            tool_in_base: (4, 4) or (N, 4, 4) pose of the ``tool`` link frame
                in the ``base`` link frame.
            check_limits: refuse poses whose sliders would leave their stroke (the rule of
                :meth:`actuator_forces`).

        Returns:
            (6,) or (N, 6) [m].

        Raises:
            UnreachablePoseError: A strut cannot reach its tool joint.
            StrokeLimitError: With ``check_limits``, a slider would leave its stroke.
            InvalidInputError: Wrong shape, NaN/inf, or not a rigid transform.
        """
        _, batched = as_batched(tool_in_base, "tool_in_base", (4, 4))
        q = closed_form.slider_poses(self.params, tool_in_base).q
        if check_limits:
            inverse.check_stroke(self.params, q, batched)
        return q if batched else q[0]

    def slider_kinematics(self, tool: BodyState, base: BodyState) -> closed_form.SliderKinematics:
        """Closed-form slider positions, velocities and accelerations, eqs. (1)–(17)."""
        return closed_form.slider_kinematics(self.params, tool, base)

    def actuator_jacobian(self, tool_in_base: np.ndarray) -> np.ndarray:
        """(6, 6) or (N, 6, 6) ``J`` with ``qd = J [v_T; omega_T]`` (fixed base, base axes)."""
        return closed_form.actuator_jacobian(self.params, tool_in_base)

    # ------------------------------------------------ full Pinocchio state
    def configuration(
        self,
        tool_in_world: np.ndarray,
        base_in_world: np.ndarray | None = None,
        strut_model: str = "distributed",
        polish: bool = True,
    ) -> np.ndarray:
        """Full Pinocchio configuration ``q`` (nq,) for a base and a tool pose in the world.

        Sliders from the closed-form IK (eqs. 1–5), universal-joint angles in
        closed form, then a Gauss–Newton polish onto the closures (base and
        tool held fixed) to 1e-13 m.

        Args:
            tool_in_world: (4, 4) ``tool`` link pose in the world.
            base_in_world: (4, 4) ``base`` link pose in the world (identity if omitted).
            strut_model: which model's data to use (the configuration is the same).
            polish: run the Gauss–Newton polish (``False``: the pure closed form).
        """
        tool_in_world = as_float_array(tool_in_world, "tool_in_world", (4, 4))
        tool_in_world = check_homogeneous(tool_in_world, "tool_in_world")
        base_in_world = (
            np.eye(4)
            if base_in_world is None
            else as_float_array(base_in_world, "base_in_world", (4, 4))
        )
        base_in_world = check_homogeneous(base_in_world, "base_in_world")
        return self._configuration(tool_in_world, base_in_world, strut_model, polish)

    def _configuration(
        self, tool_in_world: np.ndarray, base_in_world: np.ndarray, strut_model: str, polish: bool
    ) -> np.ndarray:
        """:meth:`configuration` on validated poses."""
        clm = self.closed_loop(strut_model)
        idx = self.indices
        base_se3 = pin.SE3(base_in_world)
        tool_in_base = base_se3.actInv(pin.SE3(tool_in_world))
        poses = closed_form._slider_poses(self.params, tool_in_base.homogeneous[None])
        angles = closed_form.strut_universal_angles(self.params, poses, idx.universal_rotations)[0]
        q = np.empty(clm.model.nq)
        q[idx.base_q] = pin.SE3ToXYZQUAT(base_se3)
        q[idx.tool_q] = pin.SE3ToXYZQUAT(tool_in_base)
        q[idx.slider_q] = poses.q[0]
        q[idx.strut_q] = angles
        if not polish:
            return q
        return closures.project_configuration(
            clm, self.data(strut_model), q, fixed_dofs=idx.known_v
        )

    def state(
        self, tool: BodyState, base: BodyState, strut_model: str = "distributed"
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full Pinocchio ``(q, v, a)`` consistent with the closures for one sample.

        The base and tool entries come from the given motions; the 18 passive
        and actuated coordinates (sliders, universal joints) are solved from
        the closure equations at velocity and acceleration level with
        Pinocchio's frame Jacobians and drifts — independently of the closed
        form, which serves as a cross-check.

        Args:
            tool: Tool motion in the world (unbatched).
            base: Base motion in the world (unbatched).
            strut_model: ``"distributed"`` or ``"lumped"``.

        Returns:
            ``q`` (nq,), ``v`` (nv,), ``a`` (nv,) in Pinocchio's conventions
            (free-flyer velocities in the local body frame, spatial accelerations).
        """
        q, v, a, _ = self._state(tool, base, strut_model)
        return q, v, a

    def _state(self, tool: BodyState, base: BodyState, strut_model: str):
        """:meth:`state`, also returning the closure Jacobian at ``q``."""
        if tool.batched or base.batched:
            raise InvalidInputError("tool/base", "state() takes one sample; loop over the batch")
        clm = self.closed_loop(strut_model)
        data = self.data(strut_model)
        idx = self.indices
        model = clm.model
        q = self._configuration(tool.pose, base.pose, strut_model, polish=True)
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        nu_b, acc_b = _body_motion(base)
        nu_t, acc_t = _body_motion(tool)
        tool_in_base = pin.SE3(np.linalg.inv(base.pose) @ tool.pose)
        v_joint = nu_t - tool_in_base.actInv(nu_b)  # tool body twist = X nu_base + v_J
        a_joint = acc_t - tool_in_base.actInv(acc_b) - nu_t.cross(v_joint)
        v[idx.base_v] = nu_b.vector
        a[idx.base_v] = acc_b.vector
        v[idx.tool_v] = v_joint.vector
        a[idx.tool_v] = a_joint.vector
        jac = closures.closure_jacobian(clm, data, q)
        v = closures.complete_velocity(clm, data, q, v, fixed_dofs=idx.known_v, jac=jac)
        a = closures.complete_acceleration(clm, data, q, v, a, fixed_dofs=idx.known_v, jac=jac)
        return q, v, a, jac

    # ------------------------------------------------------------- dynamics
    def actuator_forces(
        self,
        tool: BodyState,
        base: BodyState,
        model: str = "closed_form",
        check_limits: bool = True,
        backend: str = "compiled",
    ) -> inverse.ActuatorForces:
        """Actuator forces [N] that move the tool as given while the base moves as given.

        Args:
            tool: Desired tool motion in the world (single or batched :class:`BodyState`).
            base: Base motion in the world (same batch size).
            model: ``"closed_form"`` (eqs. 18–19, with its force components),
                ``"closed_form_no_velocity_terms"`` (without the centripetal,
                Coriolis and normal parts), ``"pinocchio_lumped"`` or
                ``"pinocchio_distributed"`` (closed-loop RNEA; also the hand wrench).
            check_limits: refuse poses whose sliders would leave their stroke.
            backend: ``"compiled"`` (the closed form: the C++ kernel; the Pinocchio
                models: one call into :mod:`itd_pin._core`) or ``"python"`` (the
                reference: vectorised numpy, sample-by-sample Pinocchio); same results.

        Returns:
            :class:`~itd_pin.robots.itd2.inverse.ActuatorForces`.

        Raises:
            InvalidInputError: Unknown model, mismatched batch sizes.
            UnreachablePoseError, SingularityError, StrokeLimitError: Outside the workspace.
        """
        if model not in FORCE_MEMBERS:
            raise InvalidInputError("model", f"expected one of {FORCE_MODELS}, got {model!r}")
        if not isinstance(tool, BodyState) or not isinstance(base, BodyState):
            raise InvalidInputError("tool/base", "expected BodyState objects")
        return FORCE_MEMBERS[model].actuator_forces(self, tool, base, check_limits, backend)

    def actuator_mass_matrix(
        self, tool_in_base: np.ndarray, model: str = "closed_form"
    ) -> np.ndarray:
        """Generalised mass matrix in actuator space [kg], base fixed: KE = ½ q̇ᵀ M_q q̇.

        Args:
            tool_in_base: (4, 4) or (N, 4, 4).
            model: ``"closed_form"`` (lumped struts, ``J⁻ᵀ M_T J⁻¹ + diag(m_s + m/2)``),
                ``"pinocchio_lumped"`` or ``"pinocchio_distributed"`` (the tree's
                mass matrix reduced onto the actuator coordinates through the closures).

        Returns:
            (6, 6) or (N, 6, 6) [kg].
        """
        poses, batched = as_batched(tool_in_base, "tool_in_base", (4, 4))
        poses = check_homogeneous(poses, "tool_in_base")
        if model not in MASS_MODELS:
            *most, last = map(repr, MASS_MODELS)
            raise InvalidInputError("model", f"expected {', '.join(most)} or {last}, got {model!r}")
        out = FORCE_MEMBERS[model].mass_matrix(self, poses)
        return out if batched else out[0]

    def _kernel_constants(self, check_limits: bool) -> np.ndarray:
        """Packed constants for the compiled closed form (cached per gravity and flag)."""
        key = (self.gravity_world.tobytes(), bool(check_limits))
        cache = self.__dict__.setdefault("_kernel_cache", {})
        if key not in cache:
            cache[key] = pack_parameters(self.params, self.gravity_world, check_limits)
        return cache[key]

    def _reduced_mass_matrix(self, tool_in_base: np.ndarray, strut_model: str) -> np.ndarray:
        """Gᵀ M G with v = G q̇ the closure-consistent velocity for unit slider rates."""
        clm = self.closed_loop(strut_model)
        data = self.data(strut_model)
        idx = self.indices
        q = self.configuration(tool_in_base, None, strut_model)
        jac = closures.closure_jacobian(clm, data, q)
        basis = np.zeros((clm.model.nv, N_AXES))
        basis[idx.slider_v, np.arange(N_AXES)] = 1.0
        passive = np.setdiff1d(np.arange(clm.model.nv), np.r_[np.arange(6), idx.slider_v])
        # J_p v_p + J_a e_i = 0 (base fixed): the passive rates for each unit slider rate
        basis[passive] = -np.linalg.solve(jac[:, passive], jac[:, idx.slider_v])
        mass = pin.crba(clm.model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        return basis.T @ mass @ basis

    def closed_loop_forces(
        self,
        tool: BodyState,
        base: BodyState,
        strut_model: str = "distributed",
        check_limits: bool = True,
    ) -> ClosedLoopForces:
        """Pinocchio closed-loop inverse dynamics for one sample (RNEA + closure solve).

        Gravity is ``gravity_world`` (world frame). With ``check_limits``, poses
        whose sliders leave their stroke raise :class:`StrokeLimitError`.

        Returns:
            :class:`~itd_pin.numerics.force_system.ClosedLoopForces`: ``actuator`` (6,) [N]
            in actuator order, ``closure`` (18,) [N], ``root_wrench`` (6,): the
            wrench the hand applies to the base, base frame ([N], [N m]).
        """
        q, v, a, jac = self._state(tool, base, strut_model)
        idx = self.indices
        if check_limits:
            inverse.check_stroke(self.params, q[idx.slider_q][None], False)
        return closed_loop_inverse_dynamics(
            self.closed_loop(strut_model),
            self.data(strut_model),
            q,
            v,
            a,
            actuated_v=idx.slider_v,
            root_v=np.arange(idx.base_v.start, idx.base_v.stop),
            jac=jac,
        )

    def closure_residual(self, q: np.ndarray, strut_model: str = "distributed") -> np.ndarray:
        """(6, 3) [m] strut end minus tool joint position (world) for every strut."""
        clm = self.closed_loop(strut_model)
        return closures.closure_residual(clm, self.data(strut_model), q).reshape(N_AXES, 3)

    # ------------------------------------------------------------ workspace
    def workspace_poses(self, n_interior: int = 1000, seed: int = 0) -> np.ndarray:
        """The tool poses of the workspace box, in the base: its 64 corners, then
        ``n_interior`` seeded ones (:func:`~itd_pin.robots.itd2.workspace.workspace_poses`).

        Returns:
            (64 + n_interior, 4, 4).
        """
        return workspace.workspace_poses(self.params, n_interior, seed)

    def check_workspace(self, n_interior: int = 1000, seed: int = 0) -> WorkspaceReport:
        """Check the whole workspace: assembly, strokes, conditioning, universal-joint angles
        (:func:`~itd_pin.robots.itd2.workspace.check_workspace`)."""
        return workspace.check_workspace(
            self.params, self.indices.universal_rotations, n_interior, seed
        )


register_members(Robot)  # its feed-forward members, for the controller and the CLI
