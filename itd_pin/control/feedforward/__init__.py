"""Feed-forward models: the :class:`FeedForward` protocol, its registry and the generic members.

A member computes the actuator forces of the desired motion (:class:`FeedForward`);
the registry maps names to members (:func:`register`, :func:`names`, :func:`build`).
The generic members, offered by every robot:

* ``"none"`` — :class:`NoFeedForward`: only the gravity of the robot's default member;
* ``"pinocchio"`` — :class:`Pinocchio`: the chain's closed-loop inverse dynamics (the
  default of a :class:`~itd_pin.model.chain.ClosedChain`);
* ``"pinocchio_no_velocity_terms"`` — :class:`PinocchioNoVelocityTerms`: the same at
  ``v = 0``, the accelerations kept.

A robot adds its own (the ITD II: :mod:`itd_pin.robots.itd2.feedforward`); a user adds
one with ``register(name, factory)``.
"""

from __future__ import annotations

from itd_pin.control.feedforward.none import NoFeedForward
from itd_pin.control.feedforward.pinocchio import (
    Pinocchio,
    PinocchioNoVelocityTerms,
    as_chain,
    tool_states,
)
from itd_pin.control.feedforward.protocol import FeedForward, is_feedforward
from itd_pin.control.feedforward.registry import (
    build,
    default_name,
    feeds_forward,
    names,
    register,
    unregister,
)

register(NoFeedForward.name, NoFeedForward.for_robot, feeds_forward=NoFeedForward.feeds_forward)
register(Pinocchio.name, Pinocchio.for_robot, default=True)
register(PinocchioNoVelocityTerms.name, PinocchioNoVelocityTerms.for_robot)

__all__ = [
    "FeedForward",
    "NoFeedForward",
    "Pinocchio",
    "PinocchioNoVelocityTerms",
    "as_chain",
    "build",
    "default_name",
    "feeds_forward",
    "is_feedforward",
    "names",
    "register",
    "tool_states",
    "unregister",
]
