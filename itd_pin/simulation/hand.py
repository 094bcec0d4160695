"""The hand's motion evaluated once per run: :class:`SampledMotion`.

A closed-loop run needs the base's world states at several sets of instants: the plant's
half-step grid (the root's trajectory, which either backend's steps read), the base
sensing's sample instants (``BaseSensing.sample_times``: ``t − delay``), and t = 0 (the
initial state).
:func:`~itd_pin.simulation.loop.simulate` evaluates the motion once, at all of them in one
call (``states(times)``, or ``state(t)`` at each instant for a motion without a batch
form), and hands the result on: :class:`SampledMotion` is the motion to whoever asks for
those instants, the true motion for any others (an estimator's IMU at its own rate).

The root's coordinates (:meth:`SampledMotion.root_coordinates`) are converted in one
batch (:func:`~itd_pin.state.root_coordinates`, the one conversion), however the states
were evaluated.
"""

from __future__ import annotations

import numpy as np

from itd_pin.exceptions import InvalidInputError, ItdError
from itd_pin.motion import Motion, sample
from itd_pin.state import BodyState, root_coordinates


class SampledMotion:
    """A motion evaluated once at given instants, served from there.

    Args:
        motion: the true motion (``state(t) -> BodyState``, optionally ``states(times)``).
        *instants: arrays of times [s] (``None`` entries skipped) evaluated together in one
            call; :meth:`states` of exactly one of them returns its slice. Where the
            evaluation fails (an invalid state), nothing is kept: every caller evaluates
            the motion itself, and reports the failure in its own words.

    Attributes:
        motion: the true motion (every other attribute is read from it).
        samples: the world states at the instants, batched (``None``: not evaluated).
        batched: whether they came from one ``states`` call (else ``state`` per instant).
    """

    def __init__(self, motion: Motion, *instants: np.ndarray | None) -> None:
        self.motion = motion
        self.batched = callable(getattr(motion, "states", None))
        self.samples: BodyState | None = None
        self._keys: list[tuple[np.ndarray, slice]] = []
        arrays = [np.asarray(t, dtype=float) for t in instants if t is not None]
        if not arrays:
            return
        try:
            samples = self._evaluate(np.concatenate(arrays))
        except ItdError:
            return
        start = 0
        for times in arrays:
            self._keys.append((times, slice(start, start + times.size)))
            start += times.size
        self.samples = samples

    def _evaluate(self, times: np.ndarray) -> BodyState:
        """The motion's states at ``times``: one ``states`` call, or ``state`` at each."""
        if self.batched:
            states = self.motion.states(times)
            if not isinstance(states, BodyState) or states.batch_size != times.size:
                raise InvalidInputError("base", "states(times) must return a batched BodyState")
            return states
        rows = [self.motion.state(float(t)) for t in times]
        if any(not isinstance(r, BodyState) or r.batched for r in rows):
            raise InvalidInputError("base", "state(t) must return one BodyState")
        return BodyState._unchecked(
            np.array([r.pose for r in rows]).reshape(-1, 4, 4),
            np.array([r.twist for r in rows]).reshape(-1, 6),
            np.array([r.acceleration for r in rows]).reshape(-1, 6),
        )

    def _lookup(self, times: np.ndarray) -> BodyState | None:
        """The kept states of exactly ``times`` (one of the instants), else ``None``."""
        for key, rows in self._keys:
            if key.shape == times.shape and np.array_equal(key, times):
                return self.samples[rows]
        return None

    def states(self, times: np.ndarray) -> BodyState:
        """The states at ``times`` [s], batched: kept ones for one of the instants."""
        times = np.asarray(times, dtype=float)
        kept = self._lookup(times)
        return kept if kept is not None else sample(self.motion, times)

    def state(self, t: float) -> BodyState:
        """The state at ``t`` [s] (a kept one at t = 0 when the instants start there)."""
        if t == 0.0 and self._keys and self._keys[0][0].size and self._keys[0][0][0] == 0.0:
            return self.samples[0]
        return self.motion.state(t)

    def root_coordinates(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The root's XYZQUAT (k, 7), body twist and spatial acceleration (k, 6) at ``times``
        [s] (one of the instants; else evaluated now), in one batch."""
        times = np.asarray(times, dtype=float)
        kept = self._lookup(times)
        states = kept if kept is not None else self._evaluate(times)
        return root_coordinates(states)

    def forget(self) -> None:
        """Let go of the kept states (a long run's sensing instants): from now on every
        instant is evaluated when asked for."""
        self.samples, self._keys = None, []

    def __getattr__(self, name: str) -> object:
        """Every other attribute (``max_frequency``, ``start_time``, ...) is the motion's."""
        if name == "motion":  # not set yet (during construction): no recursion
            raise AttributeError(name)
        return getattr(self.motion, name)


__all__ = ["SampledMotion"]
