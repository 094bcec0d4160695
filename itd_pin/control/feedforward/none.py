"""``"none"``: no feed-forward beyond the robot's gravity compensation (the PD alone)."""

from __future__ import annotations

import numpy as np

from itd_pin.control.feedforward.protocol import FeedForward
from itd_pin.control.feedforward.registry import build, default_name
from itd_pin.state import BodyState


class NoFeedForward:
    """``"none"``: the gravity forces of the robot's default model, nothing else.

    With gravity compensation the controller feeds them forward; without, it
    subtracts them again (the PD alone).

    Args:
        gravity_model: the member whose :meth:`FeedForward.gravity` is used.
    """

    name = "none"
    feeds_forward = False  # the PD alone (feedforward.feeds_forward reads it)

    def __init__(self, gravity_model: FeedForward) -> None:
        self.gravity_model = gravity_model

    @classmethod
    def for_robot(cls, robot: object, config: object = None) -> NoFeedForward:
        """On the gravity of ``robot``'s default member (the registry's factory)."""
        return cls(build(default_name(robot), robot, config))

    def forces(self, tool: BodyState, base: BodyState | None) -> tuple[np.ndarray, dict]:
        """``(gravity (n, n_a) [N or N m], {"gravity": gravity})``."""
        gravity = self.gravity(tool, base)
        return gravity, {"gravity": gravity.copy()}

    def gravity(self, tool: BodyState, base: BodyState | None) -> np.ndarray:
        """(n, n_a) [N or N m]: the default member's gravity forces."""
        return self.gravity_model.gravity(tool, base)


__all__ = ["NoFeedForward"]
