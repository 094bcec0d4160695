"""What a chain's actuators can do (:class:`ActuatorLimits`): force, speed and stroke."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import InvalidInputError

NO_LIMIT = 1e300
"""A URDF/Pinocchio limit at or above this magnitude (Pinocchio's default is the largest
double), or an effort or velocity limit <= 0 (URDF's "unset"), counts as no limit (inf)."""


@dataclass(frozen=True, eq=False)
class ActuatorLimits:
    """What the actuators can do, in actuator order; ``inf`` where there is no limit.

    Units per actuator: [N] and [m/s] and [m] for a prismatic joint, [N m] and [rad/s]
    and [rad] for a revolute one.

    Attributes:
        force: (n_a,) peak force or torque (> 0).
        velocity: (n_a,) peak joint speed (> 0).
        position: (n_a, 2) lower and upper joint position (lower <= upper).
    """

    force: np.ndarray
    velocity: np.ndarray
    position: np.ndarray

    def __post_init__(self) -> None:
        force = np.array(self.force, dtype=float).reshape(-1)
        n = force.size
        velocity = np.array(self.velocity, dtype=float).reshape(-1)
        if velocity.size != n:
            raise InvalidInputError("velocity", f"expected {n} limits, got {velocity.size}")
        position = np.array(self.position, dtype=float)
        if position.shape != (n, 2) or np.isnan(position).any():
            raise InvalidInputError(
                "position", f"expected ({n}, 2) lower/upper limits, got shape {position.shape}"
            )
        for name, arr in (("force", force), ("velocity", velocity)):
            if np.isnan(arr).any() or np.any(arr <= 0):
                raise InvalidInputError(name, f"limits must be > 0 (inf: none), got {arr}")
        if np.any(position[:, 0] > position[:, 1]):
            raise InvalidInputError("position", f"lower limit above upper: {position.tolist()}")
        object.__setattr__(self, "force", force)
        object.__setattr__(self, "velocity", velocity)
        object.__setattr__(self, "position", position)

    @classmethod
    def from_model(cls, model: pin.Model, joint_names: Sequence[str]) -> ActuatorLimits:
        """The limits Pinocchio read from the description (URDF ``<limit effort velocity
        lower upper>``, MJCF ranges) for one-DOF joints; unset ones are ``inf``."""
        force, velocity, position = [], [], []
        for name in joint_names:
            joint = model.joints[model.getJointId(name)]
            f, w = model.effortLimit[joint.idx_v], model.velocityLimit[joint.idx_v]
            force.append(f if 0 < f < NO_LIMIT else np.inf)
            velocity.append(w if 0 < w < NO_LIMIT else np.inf)
            lo, hi = -np.inf, np.inf
            if joint.nq == 1:  # an unbounded revolute (cos, sin) has no position limit
                lo = model.lowerPositionLimit[joint.idx_q]
                hi = model.upperPositionLimit[joint.idx_q]
                lo = lo if lo > -NO_LIMIT else -np.inf
                hi = hi if hi < NO_LIMIT else np.inf
            position.append((lo, hi))
        return cls(np.array(force), np.array(velocity), np.array(position).reshape(-1, 2))
