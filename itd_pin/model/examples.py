"""Locate robot descriptions shipped by the ``example-robot-data`` package."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, files
from pathlib import Path

from itd_pin.exceptions import InvalidInputError


def example_robot_urdf(filename: str) -> Path:
    """Path of a URDF installed by ``example-robot-data`` (e.g. ``"ur5_robot.urdf"``).

    Raises:
        InvalidInputError: The package is missing or has no such file (lists a few it has).
    """
    try:
        entries = files("example-robot-data") or []
    except PackageNotFoundError:
        raise InvalidInputError(
            "filename", "example-robot-data is not installed: pip install example-robot-data"
        ) from None
    urdfs = [f for f in entries if str(f).endswith(".urdf")]
    for f in urdfs:
        if Path(str(f)).name == filename:
            return Path(f.locate())
    names = sorted({Path(str(f)).name for f in urdfs})
    raise InvalidInputError("filename", f"no {filename!r} in example-robot-data; e.g. {names[:10]}")
