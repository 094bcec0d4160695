"""What a plant must offer to be run: :class:`RunnablePlant` and the record it returns,
:class:`PlantRecord`.

Two plants satisfy it: :class:`~itd_pin.simulation.plant.Plant` (Pinocchio's
constrained dynamics, the loop's plant) and
:class:`~itd_pin.simulation.mujoco_plant.MujocoPlant` (MuJoCo on the chain's MJCF
export, the cross-check). Code that runs "a plant" (the benchmark of
``benchmarks/bench_plant.py``, a cross-check) calls :meth:`RunnablePlant.run` and reads a
:class:`PlantRecord`; it never asks which plant it holds::

    def tool_path(plant: RunnablePlant, base, forces, duration, tool0):
        q0, v0 = plant.initial_state(tool0, None if base is None else base.state(0.0))
        return plant.run(base, forces, duration, q0, v0).tool_in_world[:, :3, 3]

A run is open loop: the actuator forces are a function of time (or a constant), held
over each of the plant's steps from its start, so that every plant sees the same input
whatever its state representation. The closed loop (:func:`~itd_pin.simulation.loop.simulate`)
needs the plant's own stepping (:class:`~itd_pin.simulation.plant.Plant` only).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from itd_pin.model.chain import ClosedChain
from itd_pin.motion import Motion
from itd_pin.state import BodyState


@runtime_checkable
class PlantRecord(Protocol):
    """What a plant's run records, in Pinocchio's conventions (rows = recorded instants).

    Attributes:
        time: (n,) [s].
        q: (n, nq) configurations of the chain's Pinocchio model.
        v: (n, nv) their velocities.
        actuator_q: (n, n_a) the actuated joints' positions [m or rad].
        tool_in_world: (n, 4, 4) the tool poses (``(0, 4, 4)`` for a chain without a tool).
        closure_residual: (n,) [m] largest loop-closure gap.
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    actuator_q: np.ndarray
    tool_in_world: np.ndarray
    closure_residual: np.ndarray


@runtime_checkable
class RunnablePlant(Protocol):
    """A plant that can be run: its chain, a consistent initial state, an open-loop run.

    Attributes:
        chain: the :class:`~itd_pin.model.chain.ClosedChain` it simulates (its ``q``, ``v``
            are what the plant takes and records).
    """

    chain: ClosedChain

    def initial_state(
        self, tool: BodyState, base: BodyState | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` on the closures for the tool's state and the root's (``base``: only
        for a hand-held root; accelerations unused)."""
        ...

    def run(
        self,
        base_motion: Motion | None,
        forces: Callable[[float], np.ndarray] | np.ndarray,
        duration: float,
        q0: np.ndarray,
        v0: np.ndarray,
        record_every: int = 1,
    ) -> PlantRecord:
        """Integrate from ``(q0, v0)`` at t = 0 for ``duration`` [s] with the open-loop
        ``forces`` (``f(t) -> (n_a,)`` [N or N m] at each step's start time ``t`` [s], held
        over the step, or one (n_a,) vector for the whole run), the root moved by
        ``base_motion`` (``state(t) ->`` :class:`~itd_pin.state.BodyState`; ``None`` for a
        fixed root), every ``record_every``-th step recorded (and the final state).

        Raises:
            InvalidInputError: a bad argument, or a base motion this plant cannot follow.
            ItdError: the run failed (the plant's own typed error).
        """
        ...


__all__ = ["PlantRecord", "RunnablePlant"]
