"""``simulate --tool csv --tool-csv PATH``: a tool trajectory read from a file.

The file: a header ``t,x,y,z`` (the tool's position in the world [m]; its orientation
held at the start pose's) or ``t,x,y,z,qx,qy,qz,qw`` (with its orientation, a unit
quaternion), one sample a line. It is read line by line and refused at its first bad
line, naming the file and the line: a row of another length, a cell that is no finite
number, a time that does not increase, a pose that moves the tool along an axis the
robot does not control (its task axes) or beyond its workspace about the start.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import InvalidInputError

FLAG = "--tool-csv"
POSITION = ("t", "x", "y", "z")
POSE = (*POSITION, "qx", "qy", "qz", "qw")
TOLERANCE = 1e-9
"""[m] or [rad] how far a sample may move the tool along an uncontrolled axis (or beyond
the workspace's half-range)."""


def _rows(path: str):
    """``(header, [(line, values), ...])`` of the file, read line by line.

    Raises:
        InvalidInputError: About ``--tool-csv``: the header, a row's length or a cell.
    """
    rows = []
    try:
        with open(path, encoding="utf-8") as fh:
            header = tuple(h.strip() for h in fh.readline().split(","))
            if header not in (POSITION, POSE):
                raise InvalidInputError(
                    FLAG,
                    f"{path}:1: the header must be {','.join(POSITION)} or {','.join(POSE)}, "
                    f"got {','.join(header)}",
                )
            for line, text in enumerate(fh, start=2):
                if not text.strip():
                    continue
                cells = text.split(",")
                if len(cells) != len(header):
                    raise InvalidInputError(
                        FLAG, f"{path}:{line}: expected {len(header)} values, got {len(cells)}"
                    )
                rows.append((line, [_number(cell, path, line) for cell in cells]))
    except UnicodeDecodeError:
        raise InvalidInputError(FLAG, f"{path}: not a text CSV file") from None
    except OSError as exc:
        raise InvalidInputError(FLAG, f"{path}: cannot read ({exc.strerror})") from None
    if len(rows) < 6:
        raise InvalidInputError(
            FLAG, f"{path}: {len(rows)} samples; a trajectory needs at least 6 (a quintic spline)"
        )
    return header, rows


def _number(cell: str, path: str, line: int) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise InvalidInputError(FLAG, f"{path}:{line}: {cell.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise InvalidInputError(FLAG, f"{path}:{line}: {cell.strip()} is not a finite number")
    return value


def tool_trajectory(path: str, start: np.ndarray, chain, robot: str, duration: float):
    """The trajectory of ``path`` as a :class:`~itd_pin.motion.RecordedMotion` (world),
    checked against ``chain``'s task axes and workspace about ``start`` (4, 4), the tool's
    start pose, and against ``duration`` [s].

    Raises:
        InvalidInputError: About ``--tool-csv`` (the file and line at fault) or
            ``--duration`` (longer than the trajectory).
    """
    from itd_pin._io import check_input_path
    from itd_pin.motion import RecordedMotion

    check_input_path(FLAG, path)  # before reading it
    header, rows = _rows(path)
    data = np.array([values for _, values in rows])
    lines = [line for line, _ in rows]
    times = data[:, 0]
    steps = np.diff(times)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise InvalidInputError(
            FLAG,
            f"{path}:{lines[k]}: t = {times[k]:g} s does not follow t = {times[k - 1]:g} s "
            "(the times must increase)",
        )
    if len(header) == len(POSE):
        quats = data[:, 4:8]
        norms = np.linalg.norm(quats, axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-6):
            k = int(np.argmax(np.abs(norms - 1.0) > 1e-6))
            raise InvalidInputError(
                FLAG, f"{path}:{lines[k]}: the quaternion's norm is {norms[k]:.6g}, not 1"
            )
    else:
        xyzw = pin.Quaternion(np.asarray(start)[:3, :3]).coeffs()  # x, y, z, w
        quats = np.tile(xyzw, (len(rows), 1))
    _check_axes(path, lines, data[:, 1:4], quats, len(header) == len(POSE), start, chain, robot)
    span = float(times[-1] - times[0])
    if duration > span + 1e-12:
        raise InvalidInputError(
            "--duration",
            f"{duration:g} s is longer than the tool trajectory of {path} ({span:g} s): "
            f"simulate at most {span:g} s",
        )
    return RecordedMotion.from_samples(times, data[:, 1:4], quats)


def _check_axes(path, lines, positions, quats, oriented, start, chain, robot) -> None:
    """Refuse the first sample that moves the tool along an axis ``chain`` does not
    control (rotations only when the file gives them) or beyond its workspace box."""
    from itd_pin.model.chain import AXES

    start = np.asarray(start, dtype=float)
    controlled = set(chain.task_axes)
    box = None if chain.workspace is None else chain.workspace.half_range
    r0 = start[:3, :3]
    for k, line in enumerate(lines):
        offset = np.zeros(6)
        offset[:3] = positions[k] - start[:3, 3]
        if oriented:
            x, y, z, w = quats[k]
            rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
            offset[3:] = pin.rpy.matrixToRpy(r0.T @ rotation)
        axes = range(6) if oriented else range(3)
        for i in axes:
            unit, scale = ("mm", 1e3) if i < 3 else ("deg", 180.0 / math.pi)
            size = f"{offset[i] * scale:.4g} {unit}"
            if i not in controlled and abs(offset[i]) > TOLERANCE:
                names = " ".join(AXES[j] for j in chain.task_axes)
                raise InvalidInputError(
                    FLAG,
                    f"{path}:{line}: moves the tool {size} along {AXES[i]} from its start, an "
                    f"axis {robot} does not control (its task axes: {names})",
                )
            if box is not None and abs(offset[i]) > box[i] * (1 + 1e-9) + TOLERANCE:
                limit = f"{box[i] * scale:.4g} {unit}"
                raise InvalidInputError(
                    FLAG,
                    f"{path}:{line}: moves the tool {size} along {AXES[i]} from its start, "
                    f"beyond {robot}'s workspace (±{limit})",
                )
