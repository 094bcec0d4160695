"""The stepping engine: one driver for the plant's steps and for the closed loop.

A run is ``n`` *samples* of ``substeps`` plant steps each, the forces held over a
sample: :meth:`Plant.simulate <itd_pin.simulation.plant.Plant.simulate>` (a sample is
one plant step, the forces from the caller's callback) and :func:`simulate()
<itd_pin.simulation.loop.simulate>` (a sample is one controller period: sense →
control → clip → step). Both run here, on any plant through its public stepping
methods (``Plant.steps_into``, ``Plant.compiled``):

* the states go into arrays allocated once per run (:class:`Stepper`);
* they are checked in blocks of :func:`check_block` samples (the one block policy,
  :meth:`Stepper.check`: the chain's
  ``check_states`` at every step, the actuators' stroke at every sample's end), and
  a failure is reported at the first failing state, as a check after every step
  would (a failed step first has the states before it checked): a block of one
  sample *is* the step-by-step loop, so the block size changes the speed only
  (``tests/simulation/test_simulate_loop.py``);
* the samples run one by one from Python (:meth:`Stepper.drive`), or, on the compiled
  plant with the controller's PD law, a block of them in one compiled call
  (:meth:`Stepper.drive_native`, ``_core.closed_loop_into``).

:func:`clip_forces` is the one clip of the actuator forces at their limits in Python
(the compiled closed loop, ``src/closed_loop.cpp``, applies the same bound itself).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from itd_pin.exceptions import SingularityError, StrokeLimitError

if TYPE_CHECKING:
    from itd_pin.motion import Motion
    from itd_pin.simulation.plant import Plant

CHECK_EVERY = 500
"""Samples between two checks of the states on the compiled plant (:func:`check_block`:
the chain's ``check_states`` and the stroke, vectorised over the block; the Python plant's
are checked every sample). A failure is reported at its own time, as a check after every
step would. Each check (and each compiled call of the native loop) costs about 0.1 ms
after a block, so fewer, larger blocks are cheaper; a failure costs at most one block of
steps past it. A sample is a controller period in :func:`~itd_pin.simulation.loop.simulate`,
a plant step in :meth:`Plant.simulate <itd_pin.simulation.plant.Plant.simulate>`."""

BLOCK_CHECKS = True
"""``False``: every sample checked as it ends, on any plant (the stepwise reference; tests)."""


def check_block(plant: Plant) -> int:
    """Samples between two checks of a run's states on ``plant``: :data:`CHECK_EVERY` on the
    compiled plant (with :data:`BLOCK_CHECKS`), else 1 (the Python plant's steps are slow
    beside a check: every sample is checked as it ends)."""
    return CHECK_EVERY if plant.compiled is not None and BLOCK_CHECKS else 1


def clip_forces(force: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """The forces the actuators deliver: ``force`` clipped at ``±limit`` [N or N m]."""
    return np.minimum(np.maximum(force, -limit), limit)


@dataclass(frozen=True, eq=False)
class Failure:
    """Why a run stopped: at sample ``sample`` (its start state is the last good one)."""

    sample: int
    error: Exception


class NoBar:
    """A progress bar that shows nothing."""

    def update(self, _n: int) -> None:
        """Nothing."""


def _sample_rows(g: np.ndarray, n: int, substeps: int) -> np.ndarray:
    """(n, 2 substeps + 1, m) read-only views of a half-step grid ``g`` (2 n substeps + 1,
    m): each sample's rows, its last shared with the next sample's first."""
    shape = (n, 2 * substeps + 1, g.shape[1])
    strides = (2 * substeps * g.strides[0], *g.strides)
    return np.lib.stride_tricks.as_strided(g, shape, strides, writeable=False)


class Stepper:
    """The arrays and checks of one run of ``n`` samples of ``substeps`` plant steps.

    Args:
        plant: the :class:`~itd_pin.simulation.plant.Plant`.
        n: samples to run.
        substeps: plant steps per sample.
        sample_time: [s] a sample's length (``substeps`` plant steps).
        block: samples between two checks of the states (1: every sample as it ends).
        hint: the stroke error's hint for the end time ``t`` [s] of the failing sample.
        base_motion: the hand's motion of a hand-held root (``None``: a fixed root).
        grid: the base motion on the run's half-step grid (``Plant.base_grid`` at
            ``step / 2 * arange(2 n substeps + 1)``), or ``None``: each sample evaluates
            its own.
        bar: progress bar (``update(samples)`` as they are checked).
        start: [s] the run's start time (its first sample's).
        stroke: check the actuators' stroke at every sample's end (``False``: the chain's
            ``check_states`` only, for :meth:`Plant.advance
            <itd_pin.simulation.plant.Plant.advance>`).

    Attributes:
        Q, V, R: (n, substeps, nq), (n, substeps, nv), (n, substeps) the states and closure
            residuals after each step.
        F: (n + 1, n_a) the forces held over each sample (row ``n``: the caller's).
        times: (n, substeps) [s] the time of each state.
        checked: samples whose states were checked.
    """

    def __init__(
        self,
        plant: Plant,
        n: int,
        substeps: int,
        sample_time: float,
        block: int,
        hint: Callable[[float], str],
        base_motion: Motion | None = None,
        grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        bar: Any = None,
        start: float = 0.0,
        stroke: bool = True,
    ) -> None:
        self.plant, self.n, self.substeps, self.sample_time = plant, n, substeps, sample_time
        getattr(plant, "_check_step_once", lambda: None)()  # stepping=False: its guard now
        self.start, self.stroke = start, stroke
        self.block, self.hint, self.base_motion = block, hint, base_motion
        self.bar = bar or NoBar()
        h = plant.config.step
        shape = (n, substeps)
        self.Q = np.empty((*shape, plant.model.nq))
        self.V = np.empty((*shape, plant.model.nv))
        self.R = np.empty(shape)
        self.F = np.empty((n + 1, plant.n_actuated))
        self.times = (start + np.arange(n) * sample_time)[:, None] + h * np.arange(1, substeps + 1)
        self.checked = 0
        self.grid = grid
        self._rows = None
        if grid is not None:  # each sample's 2 substeps + 1 rows: views of the run's grid
            self._rows = tuple(_sample_rows(g, n, substeps) for g in grid)

    # ------------------------------------------------------------------ checks
    def check(self, k1: int) -> Failure | None:
        """Check the states of the samples from :attr:`checked` up to ``k1``: the chain's
        ``check_states`` (every step) and the stroke (every sample's end), in the order a
        check after every step meets them; the first failing state's :class:`Failure`,
        else ``None`` (and the samples count as checked)."""
        k0 = self.checked
        if k1 <= k0:
            return None
        pl, s = self.plant, self.substeps
        bad = pl.stroke_violation(self.Q[k0:k1, s - 1]) if self.stroke else -1
        end = k1 if bad < 0 else k0 + bad + 1
        failure = self._check_states(k0, end)
        if failure is not None:
            return failure
        if bad >= 0:
            k = k0 + bad
            t = self.start + k * self.sample_time + self.sample_time
            try:
                pl.check_stroke(self.Q[k, s - 1], t, self.hint(t))
            except StrokeLimitError as exc:
                return Failure(k, exc)
        self.bar.update(k1 - k0)
        self.checked = k1
        return None

    def _check_states(self, k0: int, k1: int, steps: int | None = None) -> Failure | None:
        """``chain.check_states`` on the states of samples ``k0 .. k1 - 1`` (their first
        ``steps`` steps; default all) in one pass; on a refusal, which sample (one at a time)."""
        check = self.plant.chain.check_states
        cut = slice(None, steps)
        nq = self.Q.shape[2]
        try:
            check(self.Q[k0:k1, cut].reshape(-1, nq), self.times[k0:k1, cut].reshape(-1))
        except (SingularityError, StrokeLimitError) as exc:
            for k in range(k0, k1):  # which sample: one at a time (only on a failure)
                try:
                    check(self.Q[k, cut], self.times[k, cut])
                except (SingularityError, StrokeLimitError) as one:
                    return Failure(k, one)
            return Failure(k1 - 1, exc)
        return None

    def fail(self, k: int, done: int, error: Exception) -> Failure:
        """A step of sample ``k`` failed after ``done`` steps with ``error``: the states
        before it are checked first (a singularity or stroke end met earlier is what a
        check after every step reports), then the step's error."""
        return self.check(k) or (done and self._check_states(k, k + 1, done)) or Failure(k, error)

    # ------------------------------------------------------------------ driving
    def drive(
        self,
        force_of: Callable[[int, np.ndarray, np.ndarray], np.ndarray],
        q: np.ndarray,
        v: np.ndarray,
    ) -> Failure | None:
        """Every sample from ``(q, v)``: ``force_of(k, q, v) -> (n_a,)`` at its start (held
        over it, recorded in ``F``), its steps, the checks every ``block``
        samples. The first :class:`Failure`, else ``None``."""
        s, Q, V, R, F = self.substeps, self.Q, self.V, self.R, self.F
        steps_into, ts, motion = self.plant.steps_into, self.sample_time, self.base_motion
        t0 = self.start
        grid_q, grid_v, grid_a = self._rows or (None, None, None)
        for k in range(self.n):
            force = force_of(k, q, v)
            F[k] = force
            rows = None if grid_q is None else (grid_q[k], grid_v[k], grid_a[k])
            stopped = steps_into(q, v, t0 + k * ts, force, Q[k], V[k], R[k], motion, rows)
            if stopped is not None:
                return self.fail(k, *stopped)
            q, v = Q[k, s - 1], V[k, s - 1]
            if k + 1 - self.checked >= self.block:
                failure = self.check(k + 1)
                if failure is not None:
                    return failure
        return self.check(self.n)

    def drive_native(
        self,
        call: Callable[[np.ndarray, np.ndarray, int, int], tuple[int, int, int, float]],
        q: np.ndarray,
        v: np.ndarray,
    ) -> Failure | None:
        """:meth:`drive` with each block of samples in one compiled call: ``call(q, v, k0,
        k1) -> (status, sample, steps done in it, value)`` runs samples ``k0 .. k1 - 1``
        (the force of sample ``n`` with the last block) into the arrays."""
        n, s = self.n, self.substeps
        step_error = self.plant.step_error
        k = 0
        while k <= n:
            k1 = min(k + self.block, n + 1)
            status, kf, done, value = call(q, v, k, k1)
            if status:
                q_last = q if kf == k else self.Q[kf - 1, s - 1]
                if done:
                    q_last = self.Q[kf, done - 1]
                t = self.start + kf * self.sample_time + done * self.plant.config.step
                return self.fail(kf, done, step_error(status, t, value, q_last))
            last = min(k1, n)  # samples stepped: k .. last - 1
            if last > k:
                q, v = self.Q[last - 1, s - 1], self.V[last - 1, s - 1]
            failure = self.check(last)
            if failure is not None:
                return failure
            k = k1
        return None

    # ------------------------------------------------------------------ records
    def states(
        self, q0: np.ndarray, v0: np.ndarray, residual0: float, last: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The start state of every sample up to ``last`` (default: all ``n + 1``, the
        final state included) and its closure residual: ``(q, v, res)``."""
        s = self.substeps
        m = self.n if last is None else last
        return (
            np.concatenate((q0[None], self.Q[:m, s - 1])),
            np.concatenate((v0[None], self.V[:m, s - 1])),
            np.concatenate(([residual0], self.R[:m, s - 1])),
        )
