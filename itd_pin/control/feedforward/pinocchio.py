"""The generic members on Pinocchio: the closed-loop inverse dynamics of any closed chain.

* :class:`Pinocchio` (``"pinocchio"``): :meth:`ClosedChain.inverse_dynamics` of the
  desired motion, the measured base motion included (RNEA on the tree, one solve for
  the actuator and closure forces);
* :class:`PinocchioNoVelocityTerms` (``"pinocchio_no_velocity_terms"``): the same at
  ``v = 0`` with the desired accelerations kept, i.e. ``M(q) a`` and gravity, no
  Coriolis, centripetal or root-twist forces.

Both take the chain's states from :func:`tool_states` (tool IK with the closures), the
ones :class:`~itd_pin.control.controller.PinocchioControlModel`'s references use.
"""

from __future__ import annotations

import weakref

import numpy as np

from itd_pin.compiled import CompiledClosedLoop
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.state import BodyState

_STATES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""chain -> (tool, base, (qs, vs, accs)) of the last pair of batches given."""


class WarmStarts:
    """The start of each IK chain of a run's next chunk (:class:`warm_starts`): while active,
    the ``i``-th batch :func:`tool_states` solves in a chunk starts from the solution the
    ``i``-th one of the chunk before kept (its row ``-1 - tail``: the chunk's last sample
    when its plan reads one sample beyond it), so that a run planned chunk by chunk solves
    every sample from the previous sample's solution, as one batch does.

    Attributes:
        tail: the rows after the one to keep (0: the batch's last).
    """

    def __init__(self) -> None:
        self.tail = 0
        self._last: list[tuple[ClosedChain, np.ndarray]] = []
        self._next: list[tuple[ClosedChain, np.ndarray]] = []

    def _start(self, chain: ClosedChain) -> np.ndarray | None:
        i = len(self._next)
        if i < len(self._last) and self._last[i][0] is chain:
            return self._last[i][1]
        return None

    def _keep(self, chain: ClosedChain, qs: np.ndarray, start: np.ndarray | None) -> None:
        row = len(qs) - 1 - self.tail
        self._next.append((chain, qs[row].copy() if row >= 0 else start))

    def next_chunk(self) -> None:
        """The chunk ended: its solutions start the next one's chains."""
        self._last, self._next = self._next, []


_WARM: list[WarmStarts] = []


class warm_starts:
    """Within ``with warm_starts(store):``, :func:`tool_states` starts each of its IK chains
    from ``store``'s (:class:`WarmStarts`)."""

    def __init__(self, store: WarmStarts) -> None:
        self.store = store

    def __enter__(self) -> WarmStarts:
        _WARM.append(self.store)
        return self.store

    def __exit__(self, *exc) -> None:
        _WARM.pop()


def as_chain(robot: object) -> ClosedChain:
    """The :class:`ClosedChain` of ``robot``: itself, or what its ``closed_chain(None)``
    returns (the ITD II's ``Robot``: its distributed chain).

    Raises:
        InvalidInputError: neither.
    """
    chain = robot
    if not isinstance(chain, ClosedChain) and callable(getattr(robot, "closed_chain", None)):
        chain = robot.closed_chain(None)
    if not isinstance(chain, ClosedChain):
        raise InvalidInputError(
            "robot",
            "expected a ClosedChain or an object with control_model() or closed_chain(config) "
            f"(the ITD II's Robot), got {type(robot).__name__}",
        )
    return chain


def tool_states(
    chain: ClosedChain, tool: BodyState, base: BodyState | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q (n, nq), v (n, nv), a (n, nv))`` of ``chain`` following the batched desired
    ``tool`` under the batched measured ``base`` (``None``: a fixed root).

    Sample by sample :meth:`ClosedChain.tool_state`, each started from the previous
    sample's ``q`` (:meth:`ClosedChain.tool_states`). The last result of each chain is kept
    for the same ``tool`` and ``base`` objects (references and feed-forward share it).
    """
    cached = _STATES.get(chain)
    if cached is not None and cached[0] is tool and cached[1] is base:
        return cached[2]
    warm = _WARM[-1] if _WARM else None
    start = warm._start(chain) if warm is not None else None
    qs, vs, accs = chain.tool_states(tool, base, start)  # row by row, bit for bit
    if warm is not None:
        warm._keep(chain, qs, start)
    _STATES[chain] = (tool, base, (qs, vs, accs))
    return qs, vs, accs


def keep_states(
    chain: ClosedChain,
    tool: BodyState,
    base: BodyState | None,
    states: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    """Have :func:`tool_states` return ``states`` ``(qs, vs, accs)`` of ``chain`` for these
    very batches ``tool`` and ``base`` (the last pair it keeps): states computed otherwise
    (:func:`~itd_pin.analysis.linear_controller.linearise_controller`'s pose rows, on the
    closures' tangent) that the references and the feed-forward then share."""
    _STATES[chain] = (tool, base, states)


def _actuator_forces(
    chain: ClosedChain, qs: np.ndarray, vs: np.ndarray, accs: np.ndarray
) -> np.ndarray:
    """(n, n_a) ``chain.inverse_dynamics(q, v, a).actuator`` row by row: one batched call of
    the compiled core for a fully actuated chain (the same solve per row, bit for bit; the
    same errors at the first failing row), else row by row (its own error)."""
    if not chain.fully_actuated or len(qs) == 0:
        return np.array(
            [chain.inverse_dynamics(*x).actuator for x in zip(qs, vs, accs, strict=True)]
        )
    core = CompiledClosedLoop.from_closed_loop_model(chain.clm)
    root = chain.root_v if chain.root_v.size else None
    return core.inverse_dynamics_batch(qs, vs, accs, chain.actuated_v, root)[0]


class Pinocchio:
    """``"pinocchio"``: the chain's closed-loop inverse dynamics of the desired motion.

    Args:
        chain: the controller's model of the robot.
    """

    name = "pinocchio"

    def __init__(self, chain: ClosedChain) -> None:
        if not isinstance(chain, ClosedChain):
            raise InvalidInputError("chain", f"expected a ClosedChain, got {type(chain).__name__}")
        self.chain = chain

    @classmethod
    def for_robot(cls, robot: object, config: object = None) -> Pinocchio:
        """The member on ``robot``'s chain (:func:`as_chain`): the registry's factory."""
        return cls(as_chain(robot))

    def forces(self, tool: BodyState, base: BodyState | None) -> tuple[np.ndarray, dict]:
        """``(total (n, n_a) [N or N m], {})``: ``inverse_dynamics(q, v, a).actuator``."""
        qs, vs, accs = tool_states(self.chain, tool, base)
        return _actuator_forces(self.chain, qs, vs, accs), {}

    def gravity(self, tool: BodyState, base: BodyState | None) -> np.ndarray:
        """(n, n_a) [N or N m]: ``inverse_dynamics(q, 0, 0).actuator`` in the same poses."""
        qs = tool_states(self.chain, tool, base)[0]  # the poses are what matters
        zero = np.zeros_like(qs[:, : self.chain.nv])
        return _actuator_forces(self.chain, qs, zero, zero)


class PinocchioNoVelocityTerms(Pinocchio):
    """``"pinocchio_no_velocity_terms"``: :class:`Pinocchio` without the velocity terms.

    ``inverse_dynamics(q, 0, a).actuator`` with the desired (closure-consistent)
    accelerations ``a``: gravity and ``M(q) a`` through the closures, no Coriolis,
    centripetal or root-twist forces (gravity as :class:`Pinocchio`'s).
    """

    name = "pinocchio_no_velocity_terms"

    def forces(self, tool: BodyState, base: BodyState | None) -> tuple[np.ndarray, dict]:
        """``(total (n, n_a) [N or N m], {})``: ``inverse_dynamics(q, 0, a).actuator``."""
        qs, _, accs = tool_states(self.chain, tool, base)
        zero = np.zeros(self.chain.nv)
        f = [
            self.chain.inverse_dynamics(q, zero, a).actuator for q, a in zip(qs, accs, strict=True)
        ]
        return np.array(f), {}


__all__ = [
    "Pinocchio",
    "PinocchioNoVelocityTerms",
    "WarmStarts",
    "as_chain",
    "keep_states",
    "tool_states",
    "warm_starts",
]
