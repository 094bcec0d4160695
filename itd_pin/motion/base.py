"""The motion protocol, its batched evaluation, the shared argument checks and
:class:`Pivoted` (any motion turned about another point)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from itd_pin._validation import as_float_array, check_homogeneous, finite_real
from itd_pin.exceptions import InvalidInputError
from itd_pin.state import BodyState

AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Axis names: translations along, then rotations about, the centre pose's axes."""


class Motion(Protocol):
    """What a prescribed motion provides."""

    max_frequency: float

    def state(self, t: float) -> BodyState:
        """Pose, twist and acceleration at time ``t`` [s]."""
        ...


def sample(motion: Motion, times: np.ndarray) -> BodyState:
    """The states of ``motion`` at ``times`` (N,) [s], batched.

    One vectorised evaluation where the motion has ``states`` (sines, static poses); one
    :meth:`Motion.state` call per time otherwise. Raises what ``state`` raises.
    """
    times = np.asarray(times, dtype=float)
    states = getattr(motion, "states", None)
    if states is not None:
        return states(times)
    rows = [motion.state(float(t)) for t in times]
    return BodyState._unchecked(
        np.array([r.pose for r in rows]).reshape(-1, 4, 4),
        np.array([r.twist for r in rows]).reshape(-1, 6),
        np.array([r.acceleration for r in rows]).reshape(-1, 6),
    )


def _finite(value, name: str) -> float:
    """``value`` as a finite float, else a typed error naming ``name``."""
    out = finite_real(value)
    if out is None:
        raise InvalidInputError(name, f"expected a finite number, got {value!r}")
    return out


def _center(center) -> np.ndarray:
    c = np.eye(4) if center is None else as_float_array(center, "center", (4, 4))
    return check_homogeneous(c, "center")


@dataclass(frozen=True, eq=False)
class Pivoted:
    """A motion moved so that its rotation turns about ``pivot`` [m] (world) instead of the
    motion's own origin: the pose ``P M(t) P⁻¹`` with ``P`` the translation to ``pivot``.

    With ``r = R_M(t) pivot`` (the pivot's lever arm as the motion rotates it):
    position ``o_M + pivot − r``, velocity ``v_M − ω × r``, acceleration
    ``a_M − α × r − ω × (ω × r)`` (rigid-body transport; rotation, ω and α unchanged).
    The paper's Fig. 6 rotates the base about an axis of unpublished height; this
    lets the experiment choose it.
    """

    motion: object
    pivot: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "pivot", as_float_array(self.pivot, "pivot", (3,)))

    @property
    def max_frequency(self) -> float:
        """[Hz] the wrapped motion's (0 when it has none)."""
        return float(getattr(self.motion, "max_frequency", 0.0))

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        s = self.motion.state(t)
        rot = s.pose[:3, :3]
        r = rot @ self.pivot
        w, al = s.twist[3:], s.acceleration[3:]
        w_r = np.cross(w, r)
        pose = s.pose.copy()
        pose[:3, 3] = s.pose[:3, 3] + self.pivot - r
        twist = np.r_[s.twist[:3] - w_r, w]
        acc = np.r_[s.acceleration[:3] - np.cross(al, r) - np.cross(w, w_r), al]
        return BodyState._unchecked(pose, twist, acc)
