r"""The controller of the paper's Fig. 3: a local PD servo per axis plus disturbance feed-forward.

**References.** ``q_d, q̇_d`` come from the closed-form inverse kinematics
(eqs. 1–7) of the desired tool motion in the world and the *measured* base
motion.

**PD servo.** :math:`F_{PD} = M_q (\Omega^2 e + 2\Omega \dot e)`, with
:math:`e = q_d - q`, the actuator-space mass matrix :math:`M_q` at the
reference pose (closed form), critically damped at the servo frequency
:math:`\Omega` [rad/s] (the paper: 60 1/s; its Fig. 7 sweeps 10–60).

**Feed-forward.** :math:`F_{FF}` from the inverse dynamics of (desired tool
motion, measured base pose, twist and acceleration), with the model chosen by
name (:data:`FEEDFORWARD_MODELS`): ``none``, the closed form with or without
its velocity terms, or Pinocchio on the lumped or distributed closed chain.

**Gravity compensation** is its own switch: with it, the feed-forward
includes the model's gravity forces (for ``none``: only them); without it,
they are removed. Reports say which the PD-only baseline used.

The base motion does not depend on the actuators, so the references and the
feed-forward for a whole run are computed in one batch (:meth:`Controller.plan`)
from the sensor signals; only the PD acts on the sampled slider measurements.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from itd_pin.dynamics.closed_form import FORCE_COMPONENTS
from itd_pin.exceptions import InvalidInputError
from itd_pin.robot import Robot
from itd_pin.state import BodyState

FEEDFORWARD_MODELS: tuple[str, ...] = (
    "none",
    "closed_form",
    "closed_form_no_velocity_terms",
    "pinocchio_lumped",
    "pinocchio_distributed",
)
"""Feed-forward models selectable by name."""


@dataclass(frozen=True)
class ControllerConfig:
    """Controller settings.

    Attributes:
        omega: [rad/s] servo-loop frequency Ω (> 0).
        feedforward: one of :data:`FEEDFORWARD_MODELS`.
        gravity_compensation: include the model's gravity forces.
        sample_time: [s] controller sample time (zero-order hold on the forces).
        ff_lead: [s] prediction horizon of the feed-forward (>= 0). 0 is the paper's
            controller. The zero-order hold delays a sampled force by half a sample
            on average, which limits the feed-forward (the residual error scales
            with the sample time); ``sample_time / 2`` compensates it, and adding
            the sensor delay compensates the latency too. The measured base motion
            is extrapolated by a Taylor series (measured acceleration, jerk from
            the difference of successive samples); the desired tool motion is
            evaluated at the lead time.
        delay_compensation: [s] predict the measured base motion this far ahead
            (>= 0; typically the known sensor delay) for the references and the
            feed-forward, by the same Taylor series. 0 is the paper's controller.
    """

    omega: float = 60.0
    feedforward: str = "closed_form"
    gravity_compensation: bool = True
    sample_time: float = 1e-3
    ff_lead: float = 0.0
    delay_compensation: float = 0.0

    def __post_init__(self) -> None:
        for name in ("omega", "sample_time", "ff_lead", "delay_compensation"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise InvalidInputError(name, f"expected a number, got {value!r}")
        if not (np.isfinite(self.omega) and self.omega > 0):
            raise InvalidInputError("omega", f"servo frequency must be > 0 rad/s, got {self.omega}")
        if self.feedforward not in FEEDFORWARD_MODELS:
            raise InvalidInputError(
                "feedforward", f"expected one of {FEEDFORWARD_MODELS}, got {self.feedforward!r}"
            )
        if not (np.isfinite(self.sample_time) and self.sample_time > 0):
            raise InvalidInputError("sample_time", f"must be > 0 s, got {self.sample_time}")
        for name in ("ff_lead", "delay_compensation"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidInputError(name, f"must be >= 0 s, got {value}")


@dataclass(frozen=True, eq=False)
class Plan:
    """References and feed-forward for every controller sample (leading axis = sample).

    Attributes:
        q_d: (n, 6) [m], qd_d: (n, 6) [m/s] references.
        mass_matrix: (n, 6, 6) [kg] ``M_q`` at the reference pose.
        feedforward: (n, 6) [N] total feed-forward (gravity per the switch).
        components: ``{name: (n, 6)}`` feed-forward parts (closed form models only).
    """

    q_d: np.ndarray
    qd_d: np.ndarray
    mass_matrix: np.ndarray
    feedforward: np.ndarray
    components: dict = field(default_factory=dict)


class Controller:
    """PD servo + disturbance feed-forward (see the module doc).

    Args:
        robot: the controller's model of the robot.
        config: :class:`ControllerConfig`.
    """

    def __init__(self, robot: Robot, config: ControllerConfig | None = None) -> None:
        self.robot = robot
        self.config = config or ControllerConfig()

    def plan(
        self, tool: BodyState, base_measured: BodyState, tool_lead: BodyState | None = None
    ) -> Plan:
        """References, mass matrices and feed-forward for batched desired tool and measured base.

        Args:
            tool: desired tool states at the sample times (batched).
            base_measured: measured base states at the sample times (batched).
            tool_lead: desired tool states at the sample times plus ``ff_lead``
                (needed when ``ff_lead > 0``).

        Raises:
            UnreachablePoseError, SingularityError: a reference leaves the workspace.
        """
        robot, cfg = self.robot, self.config
        if cfg.delay_compensation > 0:
            base_measured = extrapolate(base_measured, cfg.delay_compensation, cfg.sample_time)
        kin = robot.slider_kinematics(tool, base_measured)
        poses = kin.poses.tool_in_base
        mass = robot.actuator_mass_matrix(poses)
        n = poses.shape[0]
        if cfg.ff_lead > 0:
            if tool_lead is None:
                raise InvalidInputError(
                    "tool_lead", "ff_lead > 0 needs the desired tool at t + lead"
                )
            base_measured = extrapolate(base_measured, cfg.ff_lead, cfg.sample_time)
            tool = tool_lead
        components: dict = {}
        if cfg.feedforward == "none":
            ff = np.zeros((n, 6))
            if cfg.gravity_compensation:
                gravity = robot.actuator_forces(
                    tool, base_measured, "closed_form", check_limits=False
                )
                ff = gravity.components["gravity"].copy()
                components = {"gravity": ff.copy()}
        else:
            res = robot.actuator_forces(tool, base_measured, cfg.feedforward, check_limits=False)
            ff = np.array(res.total, dtype=float)
            components = {k: np.array(v) for k, v in res.components.items()}
            if not cfg.gravity_compensation:
                if "gravity" in components:
                    ff = ff - components.pop("gravity")
                else:  # Pinocchio: the gravity forces are the forces at rest in that pose
                    rest = robot.actuator_forces(
                        BodyState.at_rest(tool.pose),
                        BodyState.at_rest(base_measured.pose),
                        cfg.feedforward,
                        check_limits=False,
                    )
                    ff = ff - rest.total
        return Plan(q_d=kin.q, qd_d=kin.qd, mass_matrix=mass, feedforward=ff, components=components)

    def pd(self, plan: Plan, k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """PD force [N] at sample ``k`` for the measured slider positions and velocities."""
        omega = self.config.omega
        e = plan.q_d[k] - q
        ed = plan.qd_d[k] - qd
        return plan.mass_matrix[k] @ (omega * omega * e + 2.0 * omega * ed)


def extrapolate(states: BodyState, lead: float, sample_time: float) -> BodyState:
    """Predict sampled rigid-body states ``lead`` [s] ahead (third-order Taylor series).

    The jerk and the angular jerk are the backward differences of the sampled
    accelerations (zero at the first sample). The rotation advances by the
    rotation vector ``ω L + α L²/2 + ζ L³/6`` (world axes).
    """
    import pinocchio as pin

    acc = states.acceleration
    jerk = np.zeros_like(acc)
    jerk[1:] = (acc[1:] - acc[:-1]) / sample_time
    v, w = states.twist[:, :3], states.twist[:, 3:]
    a, al = acc[:, :3], acc[:, 3:]
    j, zeta = jerk[:, :3], jerk[:, 3:]
    lead2, lead3 = lead * lead / 2.0, lead**3 / 6.0
    pose = states.pose.copy()
    pose[:, :3, 3] += v * lead + a * lead2 + j * lead3
    rotvec = w * lead + al * lead2 + zeta * lead3
    for k in range(pose.shape[0]):
        pose[k, :3, :3] = pin.exp3(rotvec[k]) @ pose[k, :3, :3]
    twist = states.twist + acc * lead + jerk * lead2
    return BodyState(pose, twist, acc + jerk * lead)


__all__ = [
    "FEEDFORWARD_MODELS",
    "FORCE_COMPONENTS",
    "Controller",
    "ControllerConfig",
    "Plan",
    "extrapolate",
]
