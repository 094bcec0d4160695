"""Replay of a recorded trajectory (CSV or samples) with quintic-spline derivatives."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion._euler import _euler_state
from itd_pin.state import BodyState


def _content_frequency(spline, t: np.ndarray, share: float = 0.9999) -> float:
    """[Hz] frequency below which ``share`` of the velocity power of a spline motion lies."""
    dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], dt)
    vel = spline(grid, 1)
    vel = (vel - vel.mean(axis=0)) * np.hanning(grid.size)[:, None]  # window: no leakage
    power = np.abs(np.fft.rfft(vel, axis=0)) ** 2
    freqs = np.fft.rfftfreq(grid.size, dt)
    total = power.sum(axis=0)
    out = 0.0
    for k in range(power.shape[1]):
        if total[k] > 0:
            cumulative = np.cumsum(power[:, k]) / total[k]
            out = max(out, float(freqs[np.searchsorted(cumulative, share)]))
    return out


@dataclass(frozen=True, eq=False)
class RecordedMotion:
    """Replay of a recorded trajectory, resampled with smooth (quintic spline) derivatives.

    The poses are expressed relative to the first one (``center``) as a
    translation and zyx Euler angles, each interpolated by a quintic spline
    (continuous acceleration); twist and acceleration come from the spline's
    exact derivatives. The times are shifted so that the replay starts at
    t = 0 (:attr:`start_time`); asking for a time outside the recorded span
    raises, so that a simulation longer than the recording is noticed (a
    delayed sensor reads the first sample until the delay has passed).

    Build with :meth:`from_csv` or :meth:`from_samples`.
    """

    times: np.ndarray
    splines: object
    center: np.ndarray
    max_frequency: float

    @classmethod
    def from_samples(
        cls,
        times: np.ndarray,
        positions: np.ndarray,
        quaternions_xyzw: np.ndarray,
        max_frequency: float | None = None,
    ) -> RecordedMotion:
        """From (n,) times [s], (n, 3) positions [m], (n, 4) quaternions (x, y, z, w) in the world.

        ``max_frequency`` [Hz] is the highest frequency the motion contains (used to
        check that a simulation step resolves it); by default it is estimated as
        the frequency below which 99.99 % of the power of the recorded velocity lies.

        Raises:
            InvalidInputError: fewer than 6 samples, times not strictly increasing,
                NaN, zero quaternions.
        """
        from scipy.interpolate import make_interp_spline

        t = as_float_array(times, "times", (None,))
        p = as_float_array(positions, "positions", (t.shape[0], 3))
        quat = as_float_array(quaternions_xyzw, "quaternions", (t.shape[0], 4))
        if t.shape[0] < 6:
            raise InvalidInputError(
                "times", f"need at least 6 samples for a quintic spline, got {t.shape[0]}"
            )
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise InvalidInputError(
                "times", f"must increase strictly; sample {k + 1} ({t[k + 1]}) <= {t[k]}"
            )
        norms = np.linalg.norm(quat, axis=1)
        if np.any(norms < 1e-9):
            raise InvalidInputError(
                "quaternions", f"sample {int(np.argmin(norms))} has a zero quaternion"
            )
        quat = quat / norms[:, None]
        t = t - t[0]  # the replay starts at t = 0
        rots = np.array([pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix() for q in quat])
        center = np.eye(4)
        center[:3, :3] = rots[0]
        center[:3, 3] = p[0]
        offsets = np.empty((t.shape[0], 6))
        offsets[:, :3] = (p - p[0]) @ rots[0]  # translation in the centre's axes
        offsets[:, 3:] = np.array([pin.rpy.matrixToRpy(rots[0].T @ r) for r in rots])
        offsets[:, 3:] = np.unwrap(offsets[:, 3:], axis=0)
        spline = make_interp_spline(t, offsets, k=5)
        if max_frequency is None:
            max_frequency = _content_frequency(spline, t)
        return cls(times=t, splines=spline, center=center, max_frequency=float(max_frequency))

    @classmethod
    def from_csv(cls, path: str | os.PathLike) -> RecordedMotion:
        """From a CSV with a header ``t,x,y,z,qx,qy,qz,qw`` ([s], [m], unit quaternion).

        Raises:
            InvalidInputError: missing file or columns, non-numeric cells, bad samples.
        """
        import csv
        from pathlib import Path

        path = Path(path)
        if not path.is_file():
            why = "is a folder" if path.is_dir() else "no such file"
            raise InvalidInputError("path", f"{path}: {why}")
        try:
            return cls._read_csv(path)
        except UnicodeDecodeError as exc:
            raise InvalidInputError(
                "path", f"{path}: not a text CSV file (byte {exc.start} is not UTF-8)"
            ) from None
        except csv.Error as exc:
            raise InvalidInputError("path", f"{path}: not a CSV file ({exc})") from None
        except OSError as exc:
            raise InvalidInputError("path", f"{path}: cannot read ({exc.strerror})") from None

    @classmethod
    def _read_csv(cls, path) -> RecordedMotion:
        import csv

        want = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = [h.strip() for h in next(reader, [])]
            if header != want:
                raise InvalidInputError(
                    "path", f"{path}: header must be {','.join(want)}, got {','.join(header)}"
                )
            rows = []
            for line, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(want):
                    raise InvalidInputError(
                        "path", f"{path}:{line}: expected {len(want)} values, got {len(row)}"
                    )
                try:
                    rows.append([float(x) for x in row])
                except ValueError:
                    raise InvalidInputError(
                        "path", f"{path}:{line}: non-numeric value in {row}"
                    ) from None
        data = np.array(rows)
        if data.shape[0] == 0:
            raise InvalidInputError("path", f"{path}: no samples")
        return cls.from_samples(data[:, 0], data[:, 1:4], data[:, 4:8])

    @property
    def start_time(self) -> float:
        """[s] first recorded instant (0)."""
        return float(self.times[0])

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        if t < self.times[0] - 1e-12 or t > self.times[-1] + 1e-12:
            raise InvalidInputError(
                "t", f"{t} s is outside the recording [{self.times[0]}, {self.times[-1]}] s"
            )
        x = self.splines(t)
        dx = self.splines(t, 1)
        ddx = self.splines(t, 2)
        return _euler_state(self.center, x, dx, ddx)
