"""The compiled core's extension module, :mod:`itd_pin._core`, and the checks at its boundary.

Loading it (:func:`check_extension`: missing, or built against another Pinocchio), the
``backend=`` vocabulary (:func:`check_backend`), the index checks every entry point shares
and :func:`log3_batch`. The closed-chain core (:mod:`~itd_pin.compiled.closed_loop`) and
the plant's (:mod:`~itd_pin.compiled.plant`) call the extension through
``_require_core``, so that a missing build is refused by name, once.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError, ItdError

try:
    from itd_pin import _core
except ImportError as exc:  # pragma: no cover - a build without the extension
    _core = None
    _IMPORT_ERROR = str(exc)
else:
    _IMPORT_ERROR = ""

BACKENDS = ("compiled", "python")
"""``backend=`` values: the compiled core, or the Python reference (the oracle)."""


class CompiledCoreError(ItdError, RuntimeError):
    """The compiled core is missing or was built against another Pinocchio than the one loaded,
    or one of its entry points was called out of order (``acceleration`` or ``steps_into``
    before ``init_plant``), or while another thread's call on the same core runs."""


def check_backend(backend: str) -> str:
    """Validate a ``backend=`` argument.

    Raises:
        InvalidInputError: Not one of :data:`BACKENDS`.
    """
    if backend not in BACKENDS:
        raise InvalidInputError("backend", f"expected one of {BACKENDS}, got {backend!r}")
    return backend


def check_extension(module: object | None, name: str, import_error: str) -> object:
    """``module``, one of the package's compiled extensions, once it is known to be usable.

    Args:
        module: The imported extension, or ``None`` where its import failed.
        name: Its dotted name, for the message (e.g. ``"itd_pin._core"``).
        import_error: Why the import failed (the ``ImportError``'s message).

    Raises:
        CompiledCoreError: The extension is missing, or was built against another Pinocchio
            than the one loaded (the wheel's library has no versioned soname).
    """
    if module is None:
        raise CompiledCoreError(
            f"{name} is not built ({import_error}); reinstall with `pip install -e .` "
            "(needs a C++17 compiler), or pass backend='python'"
        )
    if module.pinocchio_version != pin.__version__:
        raise CompiledCoreError(
            f"{name} was built against Pinocchio {module.pinocchio_version} but "
            f"Pinocchio {pin.__version__} is loaded: rebuild with `pip install -e .`"
        )
    return module


def _require_core():
    return check_extension(_core, "itd_pin._core", _IMPORT_ERROR)


def _indices(value, name: str, nv: int) -> np.ndarray:
    idx = np.asarray([] if value is None else value)
    if idx.size and not np.issubdtype(idx.dtype, np.integer):
        raise InvalidInputError(name, f"expected integer v indices, got dtype {idx.dtype}")
    idx = idx.astype(np.int64).ravel()
    if idx.size and (idx.min() < 0 or idx.max() >= nv):
        raise InvalidInputError(name, f"indices must lie in [0, {nv}), got {idx}")
    return idx


_NO_INDICES = np.zeros(0, dtype=np.int64)


def _fast_indices(value, name: str, nv: int):
    """Integer index arrays pass straight to the core (it checks the range); others convert."""
    if value is None:
        return _NO_INDICES
    if type(value) is np.ndarray and value.dtype.kind in "iu":
        return value
    return _indices(value, name, nv)


def log3_batch(rotations: ArrayLike) -> np.ndarray:
    """(n, 3) ``pin.log3`` [rad] of (n, 3, 3) rotations, bit for bit, in one compiled call
    (a Python call per matrix costs about 0.7 µs)."""
    rot = np.ascontiguousarray(as_float_array(rotations, "rotations", (None, 3, 3)))
    out = np.empty((rot.shape[0], 3))
    _require_core().log3_into(rot, out)
    return out
