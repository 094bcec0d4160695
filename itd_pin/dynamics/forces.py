"""The result of closed-loop inverse dynamics, shared by both backends:
:class:`~itd_pin.numerics.force_system.ClosedLoopForces`, under the name it has had here.

It is defined in :mod:`itd_pin.numerics.force_system`, below both
:func:`~itd_pin.dynamics.closed_loop.closed_loop_inverse_dynamics` (the Python reference)
and :class:`~itd_pin.compiled.closed_loop.CompiledClosedLoop` (the compiled core), which both return
it: the compiled core sits below this folder (the reference dispatches to it), so it
cannot import this module (tests/test_layering.py: no folder circle).
"""

from __future__ import annotations

from itd_pin.numerics.force_system import ClosedLoopForces

__all__ = ["ClosedLoopForces"]
