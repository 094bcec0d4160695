"""The ITD II's feed-forward members (the :class:`~itd_pin.control.feedforward.FeedForward`
protocol), registered for its ``Robot`` by :func:`register_members`:

* ``"closed_form"`` — :class:`ClosedForm`: eqs. 18–19 with their force components
  (the ITD II's default);
* ``"closed_form_no_velocity_terms"`` — :class:`ClosedFormNoVelocityTerms`: without the
  centripetal, Coriolis and normal parts;
* ``"pinocchio_lumped"``, ``"pinocchio_distributed"`` — :class:`PinocchioLumped`,
  :class:`PinocchioDistributed`: Pinocchio's closed-loop inverse dynamics of that strut
  model (``Robot.actuator_forces``);
* ``"identified"`` — :class:`Identified`: an identified model
  (``ControllerConfig(feedforward=Identified(robot, model))``).

Each is bound to the controller's ``Robot``; forces [N] of the six sliders along the
base's +z, batched over the samples. A model member is one class: it calls its own force
function (``actuator_forces``, what ``Robot.actuator_forces(model=name)`` runs) and, where it
has one, its mass matrix (``mass_matrix``, ``Robot.actuator_mass_matrix``);
:data:`FORCE_MODELS` and :data:`MASS_MODELS` are their names.
"""

from __future__ import annotations

import warnings

import numpy as np

from itd_pin.control.feedforward import register
from itd_pin.exceptions import InvalidInputError
from itd_pin.robots.itd2.dynamics import actuator_mass_matrix_closed_form
from itd_pin.robots.itd2.inverse import ActuatorForces, closed_form_forces, pinocchio_forces
from itd_pin.state import BodyState


class _OnRobot:
    """What the ITD's model members share: bound to the controller's ``Robot``, built by
    the registry's factory :meth:`for_robot`."""

    def __init__(self, robot: object) -> None:
        self.robot = robot

    @classmethod
    def for_robot(cls, robot: object, config: object = None) -> _OnRobot:
        """The member on ``robot`` (the registry's factory; ``config`` unused)."""
        return cls(robot)


class ClosedForm(_OnRobot):
    """``"closed_form"``: the closed-form inverse dynamics (eqs. 18–19).

    Args:
        robot: the controller's ``Robot``.
    """

    name = "closed_form"

    @classmethod
    def actuator_forces(
        cls, robot: object, tool: BodyState, base: BodyState, check_limits: bool, backend: str
    ) -> ActuatorForces:
        """The model's forces on ``robot`` (``Robot.actuator_forces(model=name)``)."""
        return closed_form_forces(robot, tool, base, cls.name, check_limits, backend)

    @classmethod
    def mass_matrix(cls, robot: object, poses: np.ndarray) -> np.ndarray:
        """(N, 6, 6) [kg] ``J⁻ᵀ M_T J⁻¹ + diag(m_s + m/2)`` (lumped struts) at the tool
        poses (N, 4, 4) in the base."""
        return actuator_mass_matrix_closed_form(robot.params, poses)

    def forces(self, tool: BodyState, base: BodyState) -> tuple[np.ndarray, dict]:
        """``(total (n, 6) [N], components)``: the force components of eqs. 18–19
        (:data:`~itd_pin.robots.itd2.dynamics.FORCE_COMPONENTS`, ``"gravity"`` among them)."""
        res = self.actuator_forces(self.robot, tool, base, False, "compiled")
        return (
            np.array(res.total, dtype=float),
            {k: np.array(v) for k, v in res.components.items()},
        )

    def gravity(self, tool: BodyState, base: BodyState) -> np.ndarray:
        """(n, 6) [N] the closed form's gravity component in the poses of (tool, base)."""
        res = ClosedForm.actuator_forces(self.robot, tool, base, False, "compiled")
        return np.array(res.components["gravity"], dtype=float)


class ClosedFormNoVelocityTerms(ClosedForm):
    """``"closed_form_no_velocity_terms"``: :class:`ClosedForm` without the velocity terms
    (:data:`~itd_pin.robots.itd2.dynamics.VELOCITY_COMPONENTS`); the same gravity."""

    name = "closed_form_no_velocity_terms"
    mass_matrix = None  # Robot.actuator_mass_matrix names "closed_form" for its matrix


class PinocchioDistributed(_OnRobot):
    """``"pinocchio_distributed"``: Pinocchio's closed-loop inverse dynamics of the chain
    with distributed strut masses (``Robot.actuator_forces``).

    Args:
        robot: the controller's ``Robot``.
    """

    name = "pinocchio_distributed"
    strut_model = "distributed"

    @classmethod
    def actuator_forces(
        cls, robot: object, tool: BodyState, base: BodyState, check_limits: bool, backend: str
    ) -> ActuatorForces:
        """The model's forces on ``robot`` (``Robot.actuator_forces(model=name)``)."""
        return pinocchio_forces(robot, tool, base, cls.strut_model, check_limits, backend)

    @classmethod
    def mass_matrix(cls, robot: object, poses: np.ndarray) -> np.ndarray:
        """(N, 6, 6) [kg]: the tree's mass matrix of this strut model reduced onto the
        actuator coordinates through the closures, at the tool poses (N, 4, 4) in the base."""
        return np.array([robot._reduced_mass_matrix(p, cls.strut_model) for p in poses])

    def forces(self, tool: BodyState, base: BodyState) -> tuple[np.ndarray, dict]:
        """``(total (n, 6) [N], {})``."""
        res = self.actuator_forces(self.robot, tool, base, False, "compiled")
        return np.array(res.total, dtype=float), {}

    def gravity(self, tool: BodyState, base: BodyState) -> np.ndarray:
        """(n, 6) [N] the forces at rest in the poses of (tool, base)."""
        rest = self.actuator_forces(
            self.robot, BodyState.at_rest(tool.pose), BodyState.at_rest(base.pose), False,
            "compiled",
        )  # fmt: skip
        return np.array(rest.total, dtype=float)


class PinocchioLumped(PinocchioDistributed):
    """``"pinocchio_lumped"``: :class:`PinocchioDistributed` on the chain with each strut's
    mass lumped at its ends."""

    name = "pinocchio_lumped"
    strut_model = "lumped"


class Identified:
    """``"identified"``: an identified model's forces (``IdentifiedModel.forces``).

    Pass it as the controller's feed-forward, bound to the robot:
    ``ControllerConfig(feedforward=Identified(robot, model))`` (the name
    ``"identified"`` with ``ControllerConfig.identified`` is the deprecated form).

    Args:
        robot: the controller's ``Robot``.
        model: an :class:`~itd_pin.identification.identify.IdentifiedModel`, or anything
            with ``forces(robot, tool, base)`` and ``gravity(robot, tool, base)``; an
            :class:`~itd_pin.identification.identify.IdentificationResult` gives its
            ``feedforward_model()`` (the WLS estimate).

    Raises:
        InvalidInputError: ``model`` is none of these (named ``model``; ``identified``
            when it came from that ``ControllerConfig`` field).
    """

    name = "identified"

    def __init__(self, robot: object, model: object, *, _argument: str = "model") -> None:
        # duck-typed, so that the robot layer needs nothing of itd_pin.identification
        to_model = getattr(model, "feedforward_model", None)  # an IdentificationResult
        if callable(to_model):
            model = to_model()
        if not (
            callable(getattr(model, "forces", None)) and callable(getattr(model, "gravity", None))
        ):
            raise InvalidInputError(
                _argument,
                'the "identified" feed-forward needs an IdentificationResult or IdentifiedModel '
                f"(itd_pin.identification), got {type(model).__name__}",
            )
        self.robot, self.model = robot, model

    @classmethod
    def for_robot(cls, robot: object, config: object = None) -> Identified:
        """The member on ``robot`` with ``config.identified`` (the registry's factory, for
        ``feedforward="identified"``; deprecated: pass ``feedforward=Identified(robot,
        model)``)."""
        model = getattr(config, "identified", None)
        warnings.warn(
            'ControllerConfig(feedforward="identified", identified=model) is deprecated: pass '
            "feedforward=itd_pin.robots.itd2.feedforward.Identified(robot, model)",
            DeprecationWarning,
            stacklevel=2,
        )
        return cls(robot, model, _argument="identified")

    def forces(self, tool: BodyState, base: BodyState) -> tuple[np.ndarray, dict]:
        """``(total (n, 6) [N], {})``: the model's forces, friction included."""
        return self.model.forces(self.robot, tool, base), {}

    def gravity(self, tool: BodyState, base: BodyState) -> np.ndarray:
        """(n, 6) [N]: the model's forces at rest in those poses."""
        return self.model.gravity(self.robot, tool, base)


MEMBERS = (ClosedForm, ClosedFormNoVelocityTerms, PinocchioLumped, PinocchioDistributed, Identified)
"""The ITD II's own members, in the order :func:`register_members` registers them."""

FORCE_MEMBERS = {m.name: m for m in MEMBERS if callable(getattr(m, "actuator_forces", None))}
"""Model name -> the member whose ``actuator_forces`` ``Robot.actuator_forces`` runs."""

FORCE_MODELS: tuple[str, ...] = tuple(FORCE_MEMBERS)
"""Inverse-dynamics models selectable by name (``Robot.actuator_forces(model=...)``): the
members of :data:`MEMBERS` with a force function of their own."""

MASS_MODELS: tuple[str, ...] = tuple(
    m.name for m in MEMBERS if callable(getattr(m, "mass_matrix", None))
)
"""The models ``Robot.actuator_mass_matrix(model=...)`` takes."""


def register_members(robot_type: type) -> None:
    """Register :data:`MEMBERS` for robots of ``robot_type`` (``Robot``), ``"closed_form"``
    its default."""
    for member in MEMBERS:
        register(member.name, member.for_robot, robots=robot_type, default=member is ClosedForm)


__all__ = [
    "FORCE_MEMBERS",
    "FORCE_MODELS",
    "MASS_MODELS",
    "MEMBERS",
    "ClosedForm",
    "ClosedFormNoVelocityTerms",
    "Identified",
    "PinocchioDistributed",
    "PinocchioLumped",
    "register_members",
]
