"""What a closed-loop run keeps of its samples as its chunks end (:func:`simulate()
<itd_pin.simulation.loop.simulate>` runs the loop in chunks of
:data:`~itd_pin.simulation.loop.CHUNK` samples and hands each chunk's rows here):

* :class:`FullRecord` (``record_every=1``): every sample's state and forces;
* :class:`DecimatedRecord` (``record_every=K``): the states and forces of the recorded
  samples (0, K, 2K, ... and the last) and, of every sample, only what the metrics read
  (:data:`METRIC_FLOATS` floats a sample: the tool error, the tool's position, the
  actuators' positions, velocities and forces, the closure residual), computed as each
  chunk ends, row by row as the full-rate result computes them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.compiled import log3_batch


def pose_error(actual: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """(n, 6) error of actual vs desired: position [m], rotation vector [rad], world axes."""
    out = np.empty((actual.shape[0], 6))
    out[:, :3] = actual[:, :3, 3] - desired[:, :3, 3]
    # the products in one batched call (the same per-matrix products), then pin.log3 of
    # each in one compiled call
    out[:, 3:] = log3_batch(actual[:, :3, :3] @ np.swapaxes(desired[:, :3, :3], 1, 2))
    return out


def recorded_rows(m: int, every: int) -> np.ndarray:
    """Rows 0, K, 2K, ... of ``m`` samples and the last one."""
    rows = np.arange(0, m, every)
    return rows if rows[-1] == m - 1 else np.append(rows, m - 1)


@dataclass(eq=False)
class Record:
    """The per-sample series of a run: the plant's state at each recorded sample (``q``,
    ``v``: (m, nq), (m, nv)), the closure residual after the sample's last step (``res``),
    the forces held from the sample on (``f``, ``fpd``)."""

    q: np.ndarray
    v: np.ndarray
    res: np.ndarray
    f: np.ndarray
    fpd: np.ndarray


@dataclass(eq=False)
class Kept:
    """What a run keeps of its controller's plan at the recorded samples (the plan itself
    is made chunk by chunk): the desired tool poses (m, 4, 4), the references ``q_d`` and
    the feed-forward (m, n_a) and its named parts ``{name: (m, n_a)}``."""

    desired: np.ndarray | None
    q_d: np.ndarray
    feedforward: np.ndarray
    components: dict

    @classmethod
    def empty(cls, m: int, na: int) -> Kept:
        """``m`` rows to fill (the parts' arrays made on the first rows given)."""
        return cls(np.empty((m, 4, 4)), np.empty((m, na)), np.empty((m, na)), {})

    def put(self, rows, desired: np.ndarray, plan, local) -> None:
        """``rows`` of every array from ``desired`` and ``plan``'s rows ``local``."""
        self.desired[rows], self.q_d[rows] = desired[local], plan.q_d[local]
        self.feedforward[rows] = plan.feedforward[local]
        m = self.q_d.shape[0]
        for name, part in plan.components.items():
            if name not in self.components:
                self.components[name] = np.empty((m, *part.shape[1:]))
            self.components[name][rows] = part[local]


class FullRecord:
    """Every sample of a run of ``n`` samples (``n + 1`` rows: the final state's too)."""

    def __init__(self, n: int, nq: int, nv: int, na: int) -> None:
        m = n + 1
        self.record = Record(
            np.empty((m, nq)), np.empty((m, nv)), np.empty(m), np.empty((m, na)),
            np.empty((m, na)),
        )  # fmt: skip
        self.kept = Kept.empty(m, na)

    def add(self, k0: int, q, v, res, f, fpd, desired, plan, c: int) -> None:
        """Rows ``k0 .. k0 + len(q) - 1`` of every series (``desired`` and ``plan``: the
        chunk's from its first sample on; their first ``c`` rows are these)."""
        rec, k1 = self.record, k0 + q.shape[0]
        rec.q[k0:k1], rec.v[k0:k1], rec.res[k0:k1] = q, v, res
        rec.f[k0:k1], rec.fpd[k0:k1] = f, fpd
        self.kept.put(slice(k0, k1), desired, plan, slice(0, c))


METRIC_FLOATS = 6 + 4 + 1
"""Floats a sample that :class:`DecimatedRecord` keeps of every sample besides the
actuators' four series (``4 n_a``): the tool error 6, the tool's position (4: its view's
column), the residual."""


class DecimatedRecord:
    """The recorded samples (:func:`recorded_rows`) of a run of ``n`` samples and, of every
    sample, what its metrics read.

    Args:
        n: samples run (``n + 1`` rows).
        every: ``record_every``.
        nq, nv, na: the plant's coordinates, velocities and actuators.
        plant: the run's plant (``pose_series``, ``actuator_series``).
        desired: (n + 1, 4, 4) the desired tool poses.
    """

    def __init__(self, n: int, every: int, nq: int, nv: int, na: int, plant) -> None:
        m = n + 1
        self.rows = recorded_rows(m, every)
        r = self.rows.size
        self.record = Record(
            np.empty((r, nq)), np.empty((r, nv)), np.empty(r), np.empty((r, na)),
            np.empty((r, na)),
        )  # fmt: skip
        self.plant = plant
        self.kept = Kept.empty(r, na)
        self.error, self.position = np.empty((m, 6)), np.zeros((m, 4))
        self.actuator_q, self.actuator_qd = np.empty((m, na)), np.empty((m, na))
        self.res, self.f, self.fpd = np.empty(m), np.empty((m, na)), np.empty((m, na))
        self.ff = np.empty((m, na))  # the feed-forward (the saturated share reads it)

    def add(self, k0: int, q, v, res, f, fpd, desired, plan, c: int) -> None:
        """Samples ``k0 .. k0 + len(q) - 1``: their metrics' inputs, the recorded ones'
        states, forces, desired tool poses and plan rows (``desired`` and ``plan``: the
        chunk's from its first sample on; their first ``c`` rows are these)."""
        k1 = k0 + q.shape[0]
        lo, hi = np.searchsorted(self.rows, (k0, k1))
        local = self.rows[lo:hi] - k0
        rec = self.record
        rec.q[lo:hi], rec.v[lo:hi], rec.res[lo:hi] = q[local], v[local], res[local]
        rec.f[lo:hi], rec.fpd[lo:hi] = f[local], fpd[local]
        self.kept.put(slice(lo, hi), desired, plan, local)
        self.ff[k0:k1] = plan.feedforward[:c]
        tool, _ = self.plant.pose_series(q)
        self.error[k0:k1] = pose_error(tool, desired[:c])
        self.position[k0:k1, :3] = tool[:, :3, 3]
        self.actuator_q[k0:k1], self.actuator_qd[k0:k1] = self.plant.actuator_series(q, v)
        self.res[k0:k1], self.f[k0:k1], self.fpd[k0:k1] = res, f, fpd

    def tool_view(self) -> np.ndarray:
        """An (m, 4, 4) read-only view whose every column is the tool's position: what the
        circle test reads of the tool's poses (``[:, :3, 3]``); no poses held."""
        p = self.position
        return np.lib.stride_tricks.as_strided(
            p, (p.shape[0], 4, 4), (p.strides[0], p.strides[1], 0), writeable=False
        )


STATE_FLOATS = 16 + 6 + 6
"""Floats of one rigid body's state (pose, twist, acceleration)."""
PLAN_PARTS = 6
"""The most named parts a feed-forward's plan has (the ITD II's closed form: six)."""


@dataclass(frozen=True)
class Footprint:
    """What a closed-loop run holds, in floats (8 bytes), by what it scales with:
    ``per_sample`` for each controller sample of the run, ``per_recorded`` for each recorded
    one (``record_every``), ``per_chunk`` for each sample of a chunk of the loop."""

    per_sample: float
    per_recorded: float
    per_chunk: float

    def bytes(self, samples: float, recorded: float, chunk: float) -> float:
        """[B] the run's arrays for that many samples, recorded samples and chunk samples."""
        return 8.0 * (
            self.per_sample * samples + self.per_recorded * recorded + self.per_chunk * chunk
        )


def footprint(
    nq: int,
    nv: int,
    na: int,
    every: int,
    substeps: int = 1,
    ik_states: bool = False,
    whole_base: bool = False,
) -> Footprint:
    """The arrays of a run on a plant of ``nq`` coordinates, ``nv`` velocities and ``na``
    actuators, ``substeps`` plant steps a sample, recorded every ``every`` samples, counted
    from the code (peak, floats):

    * every sample: its time (1) and, with ``every = 1``, what the run keeps of the plan
      (the desired tool pose 16, ``q_d`` and the feed-forward ``2 na``, up to
      :data:`PLAN_PARTS` parts ``na`` each), the record (``nq + nv + 1 + 2 na``: states,
      residual, forces) and the result (the tool and base poses 32, the tool error 6, the
      actuators ``2 na``, the poses' transient 32 and the error's 32); with ``every > 1``
      what the metrics read (:data:`METRIC_FLOATS`, the actuators' four series and the
      feed-forward: ``5 na``); with ``whole_base`` (a base sensing measured for the whole
      run: noise drawn in arrays, a tracker, an estimator; ``loop.chunked_sensing``) the
      measured base (:data:`STATE_FLOATS`), and while it is measured the hand's kept states
      and the sensing's copies (two more);
    * each recorded sample of a decimated run: its record, its result (the rows of the
      desired poses, ``q_d``, the feed-forward and its parts kept) and the transient;
    * each chunk sample: its plan (made chunk by chunk: the desired tool, the measured base
      and the hand's kept states, :data:`STATE_FLOATS` each, ``q_d``, ``qd_d``, the
      feed-forward ``3 na``, ``M_q`` ``na²``, the parts and, for a chain without closed
      forms (``ik_states``), its IK's ``q``, ``v``, ``a``: ``nq + 2 nv``), the steps'
      states (``substeps (nq + nv + 1)``), the hand's motion on the half-step grid
      (``2 substeps`` rows of its state and the root's 19 coordinates), the chunk's start
      states and the rows handed on (``2 (nq + nv + 1)``), the poses' transient (32) and
      the PD record (``na``).
    """
    plan = 3 * na + na * na
    parts = PLAN_PARTS * na
    ik = nq + 2 * nv if ik_states else 0
    record = nq + nv + 1 + 2 * na
    result = 32 + 6 + 2 * na
    transient = 32 + 32
    looping = 1.0
    if every == 1:
        looping += 16 + 2 * na + parts + record + result + transient
        recorded = 0.0
    else:
        looping += METRIC_FLOATS + 5 * na
        recorded = record + result + 16 + 2 * na + parts + 1 + transient
    per_sample = looping
    if whole_base:
        per_sample = max(1 + 3 * STATE_FLOATS, looping + STATE_FLOATS)
    planning = 3 * STATE_FLOATS + plan + parts + ik
    chunk = substeps * (nq + nv + 1) + 2 * substeps * (STATE_FLOATS + 19) + 2 * (nq + nv + 1)
    return Footprint(per_sample, recorded, planning + chunk + 32 + na)


__all__ = [
    "DecimatedRecord",
    "Footprint",
    "FullRecord",
    "Kept",
    "Record",
    "footprint",
    "pose_error",
    "recorded_rows",
]
