r"""The :class:`FeedForward` protocol: what the controller asks of a feed-forward model."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from itd_pin.state import BodyState


class FeedForward(Protocol):
    r"""A feed-forward model: the actuator forces that make the desired motion happen.

    How to write one (a class with these three members; no base class needed):

    * ``name`` (str): what ``ControllerConfig(feedforward=...)``, ``itd-pin simulate
      --ff`` and the results' ``settings["feedforward"]`` call it.
    * ``forces(tool, base)`` returns ``(total, components)``:

      - ``tool``: the desired tool states, a *batched* :class:`~itd_pin.state.BodyState`
        of ``n`` controller samples, world frame (pose (n, 4, 4) [m], twist (n, 6)
        [m/s, rad/s] of the body origin and its time derivative (n, 6) [m/s², rad/s²],
        linear part first, world axes);
      - ``base``: the measured base (the chain's root) states, batched like ``tool``,
        world frame; ``None`` for a chain with a fixed root;
      - ``total``: (n, n_a) float array, the force [N] or torque [N m] of each
        actuator (the chain's actuator order, along its joint axis), **gravity
        included**: the model's whole inverse dynamics;
      - ``components``: ``{name: (n, n_a)}``, named parts of ``total`` for the plots
        (``{}`` if the model has none); if one of them is ``"gravity"`` it must equal
        :meth:`gravity` of the same states (the controller then subtracts it instead of
        calling :meth:`gravity`).
    * ``gravity(tool, base)`` returns (n, n_a) [N or N m]: the model's gravity forces in
      the poses of ``tool`` and ``base`` (the forces that hold the chain at rest there).
      The controller subtracts it when gravity compensation is off, or takes it from
      another path's poses (``ControllerConfig.gravity_path``).

    A member is bound to its robot when it is built: either an instance given to
    ``ControllerConfig(feedforward=...)``, or a name registered with a factory
    ``factory(robot, config)``
    (:func:`~itd_pin.control.feedforward.registry.register`) that the
    :class:`~itd_pin.control.controller.Controller` calls with its robot and its
    ``ControllerConfig``. For example, a chain's model at 1.1 times its closed-loop
    inverse dynamics, offered by every :class:`~itd_pin.model.chain.ClosedChain`::

        from itd_pin.control.feedforward import Pinocchio, register

        class Scaled:
            name = "scaled"

            def __init__(self, chain):
                self.exact = Pinocchio(chain)

            def forces(self, tool, base):
                total, _ = self.exact.forces(tool, base)
                return 1.1 * total, {}

            def gravity(self, tool, base):
                return 1.1 * self.exact.gravity(tool, base)

        register("scaled", lambda chain, config: Scaled(chain), robots=ClosedChain)
        simulate(chain, None, tool, ControllerConfig(feedforward="scaled"), ...)
    """

    name: str

    def forces(
        self, tool: BodyState, base: BodyState | None
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``(total (n, n_a) [N or N m], components {name: (n, n_a)})``, gravity included."""
        ...

    def gravity(self, tool: BodyState, base: BodyState | None) -> np.ndarray:
        """(n, n_a) [N or N m] the gravity forces in the poses of ``tool`` and ``base``."""
        ...


def is_feedforward(obj: object) -> bool:
    """Whether ``obj`` has what :class:`FeedForward` asks: a str ``name`` and callable
    ``forces`` and ``gravity``."""
    return (
        isinstance(getattr(obj, "name", None), str)
        and callable(getattr(obj, "forces", None))
        and callable(getattr(obj, "gravity", None))
    )


__all__ = ["FeedForward", "is_feedforward"]
