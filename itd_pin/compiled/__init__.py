"""The compiled closed-chain core: :mod:`itd_pin._core` (C++ on Pinocchio's API) from Python.

Generic over any tree model with loop closures: any number of 3-D (``spherical``)
and 6-D (``fixed``) loops, a free-flying or fixed root, any actuated set. The
mathematics is that of the Python reference, which stays the oracle
(``backend="python"``): :mod:`itd_pin.model.closures` (residuals, Jacobians,
drifts, completion) and :mod:`itd_pin.dynamics.closed_loop` (inverse dynamics).
``tests/test_compiled.py`` holds the two to 1e-12 relative.

The model crosses the boundary as the user's own ``pin.Model`` (its Boost
serialization string: no second model description), each loop as its two
anchors (parent joint id, placement in that joint's frame), read from the
``pin.RigidConstraintModel`` list that the loader built. Shapes and values are
checked here, once per call (or once per batch), with the Python path's errors; the core
checks again what it reads and writes through (``src/checks.hpp``: sizes, shapes, index
ranges, the call order; its private entry points included), raising
:class:`~itd_pin.exceptions.InvalidInputError` naming the argument, or
:class:`~itd_pin.compiled.extension.CompiledCoreError`. Arrays it reads that are not
C-contiguous float64 (zero-stride broadcasts included) are copied at the boundary; arrays
it writes into must be.

The package mirrors ``src/``: :mod:`~itd_pin.compiled.extension` (the extension module and
the checks at its boundary), :mod:`~itd_pin.compiled.closed_loop` (the closed-chain core,
``src/closed_loop.cpp``'s side) and :mod:`~itd_pin.compiled.plant` (the plant's steps and
the closed loop, ``src/plant.cpp``'s). Every name is importable from ``itd_pin.compiled``,
as when this was one module.
"""

from itd_pin.compiled.closed_loop import CompiledClosedLoop, LoopClosures, check_residual
from itd_pin.compiled.extension import (
    BACKENDS,
    CompiledCoreError,
    check_backend,
    check_extension,
    log3_batch,
)
from itd_pin.compiled.extension import _core as _core
from itd_pin.compiled.plant import CompiledPlantCore
from itd_pin.compiled.plant import _butcher as _butcher

__all__ = [
    "BACKENDS",
    "CompiledClosedLoop",
    "CompiledCoreError",
    "CompiledPlantCore",
    "LoopClosures",
    "check_backend",
    "check_extension",
    "check_residual",
    "log3_batch",
]
