r"""Recordings for identification: validation, CSV, zero-phase filtering, differentiation.

A :class:`Recording` holds time stamps, actuated positions and either actuator
forces or motor currents with a motor constant (``F = k_t i``), optionally
velocities (and, for simulated data, exact accelerations).

**Processing** (:func:`process`, the usual practice of model-based
identification, e.g. Gautier 1997):

1. Time stamps with jitter above 1 % of the median step are resampled onto a
   uniform grid (cubic spline).
2. Positions (and velocities when given) are low-pass filtered *zero-phase*:
   a Butterworth filter of order :attr:`Filtering.order` and cut-off
   :attr:`Filtering.cutoff` [Hz], run forwards and backwards
   (``scipy.signal.sosfiltfilt``; no phase lag, magnitude ``|H|²``). The
   excitation must lie well below the cut-off (the designer's highest harmonic
   is ≤ cut-off / 4 by default).
3. Velocities and accelerations are the derivatives of the filtered signals by
   a Savitzky–Golay differentiator (``scipy.signal.savgol_filter``, local
   quartic least squares over a window of ``1 / (2 cut-off)``) — not raw finite
   differences, which amplify the encoder noise by ``1/Δt`` and ``1/Δt²``.
4. The forces get the same zero-phase filter (*parallel filtering*), so that
   both sides of ``F = Y π`` see the same filter; the friction columns, cheap at
   the full rate, are filtered likewise.
5. The filter's start and end transients (``3 / cut-off`` each) are dropped, and
   the rest is decimated to :attr:`Filtering.decimated_rate` [Hz] for the
   regressor, which is smooth below the cut-off.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy.interpolate
import scipy.signal

from itd_pin.exceptions import RecordingError

if TYPE_CHECKING:
    from itd_pin.identification.friction import FrictionModel

MIN_SAMPLES = 50
"""Fewest samples a recording may have."""
MAX_POSITION_M = 1.0
"""[m] actuated positions beyond this are taken for millimetres (a units error)."""
MAX_FORCE_N = 1e4
"""[N] forces beyond this are taken for a units error (mN?)."""

UNITS = {"t": ("s",), "q": ("m",), "qd": ("m_s", "m/s"), "F": ("N",), "i": ("A",)}
_HEADER = re.compile(r"^(t|time|q|qd|F|i)(\d*)(?:[_ \[]+([A-Za-z/_]+)\]?)?$")


def _finite_2d(arr, name: str, n: int | None = None) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise RecordingError(name, "shape", f"expected a (n, n_axes) array, got shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise RecordingError(name, "shape", f"has {a.shape[0]} rows, the time stamps {n}")
    bad = ~np.isfinite(a)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        count = int(bad.any(axis=1).sum())
        raise RecordingError(
            f"{name}[{col}]",
            "nan",
            f"NaN or inf at row {row} ({count} rows affected): fill or cut the gap "
            "(identification needs a continuous recording)",
        )
    return a


@dataclass(frozen=True, eq=False)
class Recording:
    """A recorded motion of the actuated axes (validated).

    Attributes:
        time: (n,) [s] strictly increasing.
        positions: (n, n_a) [m] (or [rad] for revolute axes).
        forces: (n, n_a) [N] actuator forces.
        velocities: (n, n_a) [m/s] or ``None`` (then differentiated from the positions).
        accelerations: (n, n_a) [m/s²] or ``None``; exact values (simulated data)
            bypass filtering and differentiation altogether when velocities are given.
        force_hold: the forces are commands held over the following sample (zero-order
            hold: sample k acts on ``[t_k, t_k+1)``, on average half a sample later);
            ``False`` for instantaneous measurements (e.g. sampled currents).
    """

    time: np.ndarray
    positions: np.ndarray
    forces: np.ndarray
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    force_hold: bool = False

    def __post_init__(self) -> None:
        t = np.asarray(self.time, dtype=float).ravel()
        if t.size < MIN_SAMPLES:
            raise RecordingError(
                "t", "too_short", f"{t.size} samples; at least {MIN_SAMPLES} are needed"
            )
        if not np.all(np.isfinite(t)):
            raise RecordingError(
                "t", "nan", f"NaN or inf time stamp at row {int(np.argmax(~np.isfinite(t)))}"
            )
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.argmax(dt <= 0))
            raise RecordingError(
                "t",
                "time_not_increasing",
                f"time stamps must increase strictly; row {k + 1} has t = {t[k + 1]:.9g} s "
                f"after t = {t[k]:.9g} s (sort the rows or drop duplicates)",
            )
        object.__setattr__(self, "time", t)
        pos = _finite_2d(self.positions, "q", t.size)
        if np.abs(pos).max() > MAX_POSITION_M:
            raise RecordingError(
                "q",
                "units",
                f"positions reach {np.abs(pos).max():.4g}, beyond {MAX_POSITION_M} m: "
                "they must be in metres (millimetres? divide by 1000)",
            )
        object.__setattr__(self, "positions", pos)
        forces = _finite_2d(self.forces, "F", t.size)
        if forces.shape[1] != pos.shape[1]:
            raise RecordingError(
                "F", "shape", f"{forces.shape[1]} force columns for {pos.shape[1]} position columns"
            )
        if np.abs(forces).max() > MAX_FORCE_N:
            raise RecordingError(
                "F", "units", f"forces reach {np.abs(forces).max():.4g} N: are they in newtons?"
            )
        object.__setattr__(self, "forces", forces)
        for name in ("velocities", "accelerations"):
            value = getattr(self, name)
            if value is not None:
                arr = _finite_2d(value, "qd" if name == "velocities" else "qdd", t.size)
                if arr.shape != pos.shape:
                    raise RecordingError(
                        name, "shape", f"expected shape {pos.shape}, got {arr.shape}"
                    )
                object.__setattr__(self, name, arr)

    @property
    def n_axes(self) -> int:
        """Number of actuated axes."""
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        """[s] time covered."""
        return float(self.time[-1] - self.time[0])

    @classmethod
    def from_arrays(
        cls,
        time: np.ndarray,
        positions: np.ndarray,
        forces: np.ndarray | None = None,
        currents: np.ndarray | None = None,
        motor_constant: float | np.ndarray | None = None,
        velocities: np.ndarray | None = None,
        accelerations: np.ndarray | None = None,
    ) -> Recording:
        """A recording from arrays; forces directly [N], or currents [A] times ``motor_constant``
        [N/A] (a scalar or one per axis, > 0).

        Raises:
            RecordingError: neither or both of forces and currents, a motor constant <= 0, or
                any check of :class:`Recording`.
        """
        if (forces is None) == (currents is None):
            raise RecordingError(
                "F", "missing_column", "give either actuator forces [N] or motor currents [A]"
            )
        if currents is not None:
            forces = _finite_2d(currents, "i") * _motor_constant(motor_constant)
        return cls(time, positions, forces, velocities, accelerations)

    @classmethod
    def from_csv(
        cls, path: str | Path, motor_constant: float | np.ndarray | None = None
    ) -> Recording:
        """Read a CSV with a header row: ``t`` [s], ``q0..q{n-1}`` [m], then ``F0..`` [N] or
        ``i0..`` [A] (with ``motor_constant`` [N/A]), optionally ``qd0..`` [m/s].

        Headers may carry their unit (``q0_m``, ``F0 [N]``, ``qd0_m_s``); any other unit
        for a known quantity (``q0_mm``) is refused. Extra columns are ignored (so the
        CSV of ``itd-pin simulate --csv`` is accepted).

        Raises:
            RecordingError: unreadable, missing columns, wrong units, NaN, bad time stamps.
        """
        path = Path(path)
        header, data = _read_csv(path)
        cols = _columns(header, path)
        if data.ndim != 2 or data.shape[1] != len(header):
            raise RecordingError(
                "path", "shape", f"{path}: rows do not have the {len(header)} header columns"
            )
        if 0 not in cols["t"]:
            raise RecordingError("t", "missing_column", f"{path} has no time column 't' [s]")
        _check_base_at_rest(header, data, path)

        def block(kind: str) -> np.ndarray | None:
            return _block(data, cols[kind], kind, path)

        q = block("q")
        if q is None:
            raise RecordingError(
                "q0", "missing_column", f"{path} has no position columns q0, q1, ..."
            )
        forces, currents = block("F"), block("i")
        if forces is None and currents is None:
            raise RecordingError(
                "F0",
                "missing_column",
                f"{path} has neither force (F0..) nor current (i0..) columns",
            )
        if forces is not None:
            currents = None
        elif motor_constant is None:
            raise RecordingError(
                "motor_constant", "motor_constant", "current columns need a motor constant [N/A]"
            )
        for name, arr in (("F", forces), ("i", currents), ("qd", block("qd"))):
            if arr is not None and arr.shape[1] != q.shape[1]:
                raise RecordingError(
                    f"{name}{arr.shape[1]}",
                    "missing_column",
                    f"{arr.shape[1]} {name} columns for {q.shape[1]} position columns",
                )
        return cls.from_arrays(
            data[:, cols["t"][0]], q, forces, currents, motor_constant, block("qd")
        )


BASE_AT_REST_M = 1e-9
"""[m] the most a recorded base position (``base_x``, ``base_y``, ``base_z``: the columns of
``itd-pin simulate --csv``) may move for the recording to count as one on a stand."""

_BASE_COLUMN = re.compile(r"^base_([xyz])(?:[_ ]\[?m\]?)?$")


def _check_base_at_rest(header: list[str], data: np.ndarray, path: Path) -> None:
    """Refuse a recording whose base moves: the identification takes the base at rest (on
    a stand), and a moving base's inertial forces read as the chain's (a hand-held
    ``simulate --csv`` gave negative masses and friction with a good-looking fit); the CSV
    holds the base's position only, not the attitude and accelerations its identification
    would need.

    Raises:
        RecordingError: A ``base_x``/``base_y``/``base_z`` column spans more than
            :data:`BASE_AT_REST_M` (cause ``"moving_base"``).
    """
    for k, name in enumerate(header):
        if _BASE_COLUMN.match(name) and data.ndim == 2 and data.shape[0] and k < data.shape[1]:
            column = data[:, k]
            span = float(np.nanmax(column) - np.nanmin(column))
            if span > BASE_AT_REST_M:
                raise RecordingError(
                    name,
                    "moving_base",
                    f"{path}: the base moves ({name} spans {span * 1e3:.3g} mm): the "
                    "identification takes the base at rest, on a stand (the file holds its "
                    "position only, not the attitude and accelerations a moving base's "
                    "identification needs); record with the base at rest (simulate "
                    "--stimulus none, or a fixed-base robot)",
                )


ROWS_PER_BLOCK = 4096
"""Rows parsed per block while a recording is read (bounded memory beyond its array)."""


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """``(header names, data rows)`` of a CSV file with one header row, read line by line
    in one pass (blocks of :data:`ROWS_PER_BLOCK` rows parsed into the array as they come;
    the file is never held whole) and refused at its first bad line, naming the file and
    the line.

    Raises:
        RecordingError: The file cannot be read, or a line that is not as many numbers
            as the header has columns (``"PATH:LINE: ..."``).
    """
    blocks: list[np.ndarray] = []
    try:
        with path.open(encoding="utf-8") as fh:
            header = [h.strip() for h in fh.readline().strip().split(",")]
            rows: list[list[str]] = []
            first = 2  # the line number of rows[0]
            for line, text in enumerate(fh, start=2):
                cells = text.strip().split(",")
                if cells == [""]:
                    continue  # a blank line
                if len(cells) != len(header):
                    raise RecordingError(
                        "path",
                        "unreadable",
                        f"{path}:{line}: expected {len(header)} values, got {len(cells)}",
                    )
                if not rows:
                    first = line
                rows.append(cells)
                if len(rows) == ROWS_PER_BLOCK:
                    blocks.append(_parsed(rows, path, first))
                    rows = []
            if rows:
                blocks.append(_parsed(rows, path, first))
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError("path", "unreadable", f"cannot read {path}: {exc}") from None
    width = len(header)
    data = np.concatenate(blocks) if blocks else np.empty((0, width))
    return header, data


def _parsed(rows: list[list[str]], path: Path, first: int) -> np.ndarray:
    """``rows`` (cells) as a float array; a cell that is no number named by its file and
    line (``first``: the first row's line; blank lines between rows counted)."""
    try:
        return np.array(rows, dtype=float)
    except ValueError:
        pass
    for cells in rows:  # the error path only: find the cell
        for cell in cells:
            try:
                float(cell)
            except ValueError:
                line = _line_of(path, first, cells)
                raise RecordingError(
                    "path", "unreadable", f"{path}:{line}: {cell.strip()!r} is not a number"
                ) from None
    raise RecordingError("path", "unreadable", f"cannot read {path}")  # pragma: no cover


def _line_of(path: Path, first: int, cells: list[str]) -> int:
    """The line number of the row ``cells`` at or after line ``first`` (re-read: the
    error path only)."""
    with path.open(encoding="utf-8", errors="replace") as fh:
        for line, text in enumerate(fh, start=1):
            if line >= first and text.strip().split(",") == cells:
                return line
    return first


def _columns(header: list[str], path: Path) -> dict[str, dict[int, int]]:
    """``{quantity: {index: column}}`` of the header's known columns (``t``: index 0).

    Raises:
        RecordingError: A known quantity in another unit, or an index past the columns.
    """
    cols: dict[str, dict[int, int]] = {k: {} for k in UNITS}
    for k, name in enumerate(header):
        m = _HEADER.match(name)
        if not m:
            continue
        kind = "t" if m.group(1) in ("t", "time") else m.group(1)
        unit = m.group(3)
        if unit is not None and unit not in UNITS[kind]:
            raise RecordingError(
                name, "units", f"column in {unit!r}; expected {UNITS[kind][0]!r} (SI units)"
            )
        if kind == "t":
            cols["t"][0] = k
        elif m.group(2):
            index = int(m.group(2))
            if index >= len(header):  # q7 in a 5-column file cannot be a dense block
                raise RecordingError(
                    name, "missing_column", f"{path}: column {name!r} has index {index}, "
                    f"but the file has only {len(header)} columns; number them from 0"
                )  # fmt: skip
            cols[kind][index] = k
    return cols


def _block(data: np.ndarray, found: dict[int, int], kind: str, path: Path) -> np.ndarray | None:
    """The columns ``kind0 .. kind{n-1}`` of ``data`` in index order (``None``: none).

    Raises:
        RecordingError: A gap in the indices (names the first missing column).
    """
    if not found:
        return None
    n = max(found) + 1
    missing = [i for i in range(n) if i not in found]
    if missing:
        raise RecordingError(
            f"{kind}{missing[0]}",
            "missing_column",
            f"{path} lacks column {kind}{missing[0]}",
        )
    return data[:, [found[i] for i in range(n)]]


def _motor_constant(value) -> np.ndarray:
    if value is None:
        raise RecordingError(
            "motor_constant", "motor_constant", "currents need a motor constant [N/A]"
        )
    k = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise RecordingError("motor_constant", "motor_constant", f"must be > 0 N/A, got {value!r}")
    return k


@dataclass(frozen=True)
class Filtering:
    """Zero-phase filtering, differentiation and decimation settings (module doc).

    Attributes:
        cutoff: [Hz] Butterworth cut-off (> 0, below the Nyquist frequency).
        order: Butterworth order (the forward-backward pass doubles it).
        decimated_rate: [Hz] rate of the samples the regressor is evaluated at
            (>= 2 cut-off; the full rate if the recording is slower).
    """

    cutoff: float = 20.0
    order: int = 4
    decimated_rate: float = 100.0

    def __post_init__(self) -> None:
        from itd_pin.exceptions import InvalidInputError

        if not (
            isinstance(self.cutoff, (int, float)) and math.isfinite(self.cutoff) and self.cutoff > 0
        ):
            raise InvalidInputError("cutoff", f"must be > 0 Hz, got {self.cutoff!r}")
        if not (isinstance(self.order, int) and 1 <= self.order <= 10):
            raise InvalidInputError("order", f"must be an integer in 1..10, got {self.order!r}")
        if not (
            isinstance(self.decimated_rate, (int, float)) and self.decimated_rate >= 2 * self.cutoff
        ):
            raise InvalidInputError(
                "decimated_rate",
                f"must be >= 2 x cutoff = {2 * self.cutoff:g} Hz, got {self.decimated_rate!r}",
            )


@dataclass(frozen=True, eq=False)
class Processed:
    """Filtered, differentiated, decimated samples (leading axis = sample).

    Attributes:
        time: (m,) [s]. positions, velocities, accelerations, forces: (m, n_a).
        friction_velocity: (n_full, n_a) [m/s] the velocity at the full rate (for the
            parallel-filtered friction columns), with ``keep`` its decimated rows.
        sample_time: [s] of the (uniform) full-rate grid.
        filtered: whether the filter was applied (``False``: exact simulated data).
    """

    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    forces: np.ndarray
    friction_velocity: np.ndarray
    keep: np.ndarray
    sample_time: float
    filtered: bool
    filtering: Filtering

    def friction_columns(self, friction_model: FrictionModel | None) -> np.ndarray | None:
        """(m, n_a, k n_a) friction columns, parallel-filtered like the forces."""
        if friction_model is None:
            return None
        cols = friction_model.columns(self.friction_velocity)
        if self.filtered:
            sos = _sos(self.filtering, self.sample_time)
            cols = scipy.signal.sosfiltfilt(sos, cols, axis=0)
        return cols[self.keep]


def _sos(filtering: Filtering, dt: float):
    nyquist = 0.5 / dt
    if filtering.cutoff >= nyquist:
        from itd_pin.exceptions import InvalidInputError

        raise InvalidInputError(
            "cutoff", f"{filtering.cutoff:g} Hz is not below the Nyquist frequency {nyquist:g} Hz"
        )
    return scipy.signal.butter(filtering.order, filtering.cutoff, fs=1.0 / dt, output="sos")


def process(recording: Recording, filtering: Filtering | None = None) -> Processed:
    """Filter, differentiate and decimate a recording (module doc).

    With exact velocities and accelerations in the recording (simulated data),
    nothing is filtered or differentiated; the samples are only decimated.

    Raises:
        RecordingError: too short for the filter's transients (``too_short``).
    """
    f = filtering or Filtering()
    rec = recording
    t = rec.time
    dt_all = np.diff(t)
    dt = float(np.median(dt_all))
    exact = rec.velocities is not None and rec.accelerations is not None
    q, F, qd = rec.positions, rec.forces, rec.velocities
    if np.abs(dt_all - dt).max() > 0.01 * dt and not exact:
        grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
        q = scipy.interpolate.CubicSpline(t, q, axis=0)(grid)
        F = scipy.interpolate.interp1d(t, F, axis=0)(grid)
        qd = None if qd is None else scipy.interpolate.CubicSpline(t, qd, axis=0)(grid)
        t = grid
    step = max(1, round(1.0 / (f.decimated_rate * dt)))
    if exact:
        keep = np.arange(0, t.size, step)
        return Processed(
            t[keep], q[keep], qd[keep], rec.accelerations[keep], F[keep], qd, keep, dt, False, f
        )
    sos = _sos(f, dt)
    edge = math.ceil(3.0 / (f.cutoff * dt))
    if t.size <= 2 * edge + MIN_SAMPLES:
        raise RecordingError(
            "t",
            "too_short",
            f"{t[-1] - t[0]:.3g} s recorded; the {f.cutoff:g} Hz filter's transients take "
            f"{3.0 / f.cutoff:.3g} s at each end: record at least "
            f"{(2 * edge + MIN_SAMPLES) * dt:.3g} s",
        )
    window = max(7, round(0.5 / (f.cutoff * dt)) | 1)
    qf = scipy.signal.sosfiltfilt(sos, q, axis=0)
    if qd is None:
        vel = scipy.signal.savgol_filter(qf, window, 4, deriv=1, delta=dt, axis=0)
    else:
        vel = scipy.signal.sosfiltfilt(sos, qd, axis=0)
    acc = scipy.signal.savgol_filter(vel, window, 4, deriv=1, delta=dt, axis=0)
    ff = scipy.signal.sosfiltfilt(sos, F, axis=0)
    if rec.force_hold:  # a held command acts, on average, half a sample after its stamp
        ff = scipy.interpolate.interp1d(
            t + 0.5 * dt, ff, axis=0, bounds_error=False, fill_value="extrapolate"
        )(t)
    keep = np.arange(edge, t.size - edge, step)
    return Processed(t[keep], qf[keep], vel[keep], acc[keep], ff[keep], vel, keep, dt, True, f)
