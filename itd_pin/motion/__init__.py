r"""Prescribed rigid-body motions with exact derivatives (hand motion of the base, tool paths).

A motion is any object with ``state(t) -> BodyState`` (pose, twist and
acceleration in the world, see ``docs/CONVENTIONS.md``) and a
``max_frequency`` [Hz] attribute (the highest frequency it contains, used to
check that a simulation step resolves it). Every generator here gives the
twist and acceleration analytically, not by differencing.

The members, one family a module: :mod:`~itd_pin.motion.sines` (the paper's sines,
tremor, drift), :mod:`~itd_pin.motion.paths` (hold, circle, line),
:mod:`~itd_pin.motion.recorded` (CSV replay); :mod:`~itd_pin.motion.base` holds the
:class:`Motion` protocol, :func:`sample` and :class:`Pivoted`.

Rotations are parametrised by fixed zyx Euler angles about a centre pose:
``R(t) = R_c · Rz(ψ) Ry(θ) Rx(φ)``. With the current axes ``u_z = R_c e_z``,
``u_y = R_c Rz e_y``, ``u_x = R_c Rz Ry e_x``:

.. math::
    \omega = \dot\psi u_z + \dot\theta u_y + \dot\phi u_x, \qquad
    \dot\omega = \ddot\psi u_z + \ddot\theta u_y + \ddot\phi u_x
      + \dot\theta\,(\dot\psi u_z) \times u_y
      + \dot\phi\,(\dot\psi u_z + \dot\theta u_y) \times u_x .
"""

from itd_pin.motion.base import AXES, Motion, Pivoted, sample
from itd_pin.motion.paths import CirclePath, LinePath, StaticPose
from itd_pin.motion.recorded import RecordedMotion
from itd_pin.motion.sines import (
    DEFAULT_DRIFT_RMS,
    DEFAULT_TREMOR_RMS,
    MultiSine,
    drift,
    sine,
    tremor,
)

__all__ = [
    "AXES",
    "DEFAULT_DRIFT_RMS",
    "DEFAULT_TREMOR_RMS",
    "CirclePath",
    "LinePath",
    "Motion",
    "MultiSine",
    "Pivoted",
    "RecordedMotion",
    "StaticPose",
    "drift",
    "sample",
    "sine",
    "tremor",
]
