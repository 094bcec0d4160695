r"""Prescribed rigid-body motions with exact derivatives (hand motion of the base, tool paths).

A motion is any object with ``state(t) -> BodyState`` (pose, twist and
acceleration in the world, see ``docs/CONVENTIONS.md``) and a
``max_frequency`` [Hz] attribute (the highest frequency it contains, used to
check that a simulation step resolves it). Every generator here gives the
twist and acceleration analytically, not by differencing.

Rotations are parametrised by fixed zyx Euler angles about a centre pose:
``R(t) = R_c · Rz(ψ) Ry(θ) Rx(φ)``. With the current axes ``u_z = R_c e_z``,
``u_y = R_c Rz e_y``, ``u_x = R_c Rz Ry e_x``:

.. math::
    \omega = \dot\psi u_z + \dot\theta u_y + \dot\phi u_x, \qquad
    \dot\omega = \ddot\psi u_z + \ddot\theta u_y + \ddot\phi u_x
      + \dot\theta\,(\dot\psi u_z) \times u_y
      + \dot\phi\,(\dot\psi u_z + \dot\theta u_y) \times u_x .
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, check_homogeneous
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


def _euler_state(center: np.ndarray, offset, d_offset, dd_offset) -> BodyState:
    """Compose the centre pose with a translation and zyx-Euler offset and their derivatives.

    ``offset`` = (x, y, z, roll φ, pitch θ, yaw ψ) with the translation in the
    centre's axes; the same for the first and second time derivatives.
    """
    rc = center[:3, :3]
    phi, theta, psi = offset[3], offset[4], offset[5]
    dphi, dtheta, dpsi = d_offset[3], d_offset[4], d_offset[5]
    rz = pin.rpy.rpyToMatrix(0.0, 0.0, psi)
    ry = pin.rpy.rpyToMatrix(0.0, theta, 0.0)
    u_z = rc[:, 2]
    u_y = rc @ rz[:, 1]
    u_x = rc @ rz @ ry[:, 0]
    omega = dpsi * u_z + dtheta * u_y + dphi * u_x
    w_zy = dpsi * u_z + dtheta * u_y
    alpha = (
        dd_offset[5] * u_z
        + dd_offset[4] * u_y
        + dd_offset[3] * u_x
        + dtheta * np.cross(dpsi * u_z, u_y)
        + dphi * np.cross(w_zy, u_x)
    )
    pose = np.eye(4)
    pose[:3, :3] = rc @ pin.rpy.rpyToMatrix(phi, theta, psi)
    pose[:3, 3] = center[:3, 3] + rc @ offset[:3]
    twist = np.r_[rc @ d_offset[:3], omega]
    acc = np.r_[rc @ dd_offset[:3], alpha]
    # finite and rigid by construction (validated parameters, exact rotations)
    return BodyState._unchecked(pose, twist, acc)


def _center(center) -> np.ndarray:
    c = np.eye(4) if center is None else as_float_array(center, "center", (4, 4))
    check_homogeneous(c, "center")
    return c


@dataclass(frozen=True, eq=False)
class StaticPose:
    """A body at rest at ``pose`` (4x4, world)."""

    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    max_frequency: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _center(self.pose))
        object.__setattr__(self, "_state", BodyState.at_rest(self.pose))

    def state(self, t: float) -> BodyState:
        return self._state


@dataclass(frozen=True, eq=False)
class MultiSine:
    """Sum of sinusoids on every axis about a centre pose (the paper's stimuli and more).

    ``offset_k(t) = amplitude_k sin(2π f_k t + phase_k)`` for the six axes
    ``x, y, z`` [m] (in the centre's axes) and ``rx, ry, rz`` [rad] (zyx Euler
    angles about the centre's orientation).

    Attributes:
        amplitudes: (6,) [m, m, m, rad, rad, rad].
        frequencies: (6,) [Hz].
        phases: (6,) [rad].
        center: (4, 4) centre pose in the world.
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray = field(default_factory=lambda: np.zeros(6))
    center: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("amplitudes", "frequencies", "phases"):
            object.__setattr__(self, name, as_float_array(getattr(self, name), name, (6,)))
        if np.any(self.frequencies < 0):
            raise InvalidInputError("frequencies", f"must be >= 0 Hz, got {self.frequencies}")
        object.__setattr__(self, "center", _center(self.center))

    @property
    def max_frequency(self) -> float:
        """[Hz] highest frequency with a non-zero amplitude."""
        active = self.amplitudes != 0
        return float(self.frequencies[active].max()) if np.any(active) else 0.0

    def state(self, t: float) -> BodyState:
        w = 2.0 * np.pi * self.frequencies
        arg = w * t + self.phases
        x = self.amplitudes * np.sin(arg)
        dx = self.amplitudes * w * np.cos(arg)
        ddx = -self.amplitudes * w**2 * np.sin(arg)
        return _euler_state(self.center, x, dx, ddx)


def sine(
    axis: str, amplitude: float, frequency: float, phase: float = 0.0, center=None
) -> MultiSine:
    """A single sinusoid on one axis (``x, y, z`` [m] or ``rx, ry, rz`` [rad]).

    Raises:
        InvalidInputError: Unknown axis or negative frequency.
    """
    if axis not in AXES:
        raise InvalidInputError("axis", f"expected one of {AXES}, got {axis!r}")
    k = AXES.index(axis)
    amplitudes, frequencies, phases = np.zeros(6), np.zeros(6), np.zeros(6)
    amplitudes[k], frequencies[k], phases[k] = amplitude, frequency, phase
    return MultiSine(amplitudes, frequencies, phases, center)
