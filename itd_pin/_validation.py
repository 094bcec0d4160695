"""Input checking helpers: convert, check shape and finiteness, raise typed errors."""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    import numpy.typing as npt


def finite_real(value: object) -> float | None:
    """``value`` as a float when it is a finite real number (not a bool, a string, or an integer
    too large for a float), else ``None``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    try:
        out = float(value)
    except (OverflowError, TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def plain(x: float) -> str:
    """A number as people write it in a message: ``1000000``, ``0.001``, ``2.5`` (no exponent
    for ordinary magnitudes, no numpy repr such as ``np.float64(2.5)``)."""
    x = float(x)
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    text = f"{x:.12f}".rstrip("0").rstrip(".")
    return text if text.strip("-0.") else repr(x)


def as_float_array(
    value: npt.ArrayLike, name: str, shape: tuple[int | None, ...] | None = None
) -> np.ndarray:
    """Return ``value`` as a finite float64 array, checking its shape.

    Args:
        value: Anything ``np.asarray`` accepts.
        name: Argument name used in the error message.
        shape: Expected shape; ``None`` entries match any size.

    Raises:
        InvalidInputError: Not numeric, wrong shape, or NaN/inf present.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, f"cannot convert to a float array ({exc})") from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == a for s, a in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
            raise InvalidInputError(name, f"expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InvalidInputError(
            name,
            f"contains a non-finite value ({float(arr[tuple(bad)])}) at index "
            f"{tuple(int(i) for i in bad)}",
        )
    return arr


def as_batched(value: npt.ArrayLike, name: str, tail: tuple[int, ...]) -> tuple[np.ndarray, bool]:
    """Accept a single item of shape ``tail`` or a batch ``(N, *tail)``.

    Returns:
        The array with a leading batch axis, and whether the input was batched.

    Raises:
        InvalidInputError: Wrong shape or non-finite values.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, f"cannot convert to a float array ({exc})") from None
    if arr.shape == tail:
        return as_float_array(arr, name, tail)[None], False
    if arr.ndim == len(tail) + 1 and arr.shape[1:] == tail:
        if arr.shape[0] == 0:
            raise InvalidInputError(name, f"empty batch {arr.shape}: give at least one sample")
        return as_float_array(arr, name, (None, *tail)), True
    want = "(" + ", ".join(map(str, tail)) + ")"
    wantb = "(N, " + ", ".join(map(str, tail)) + ")"
    raise InvalidInputError(name, f"expected shape {want} or {wantb}, got {np.shape(value)}")


ROTATION_TOLERANCE = 1e-6
"""Largest ``max |R^T R - I|`` accepted for a rotation block. Rotations off by more than
machine precision but within it (float32 data: ~3e-8; a CSV rounded to 6 decimals: ~1e-6) are
replaced by the nearest rotation (polar decomposition); beyond it a matrix is refused."""

_EXACT = 1e-12  # below this a rotation is used as given


def check_rotation(rotation: np.ndarray, name: str, tol: float = ROTATION_TOLERANCE) -> np.ndarray:
    """Check that ``rotation`` (..., 3, 3) is a proper rotation to ``tol``; re-orthonormalise.

    Returns:
        ``rotation`` itself when orthonormal to 1e-12, else a copy in which every block off by
        more than that (and at most ``tol``) is replaced by its nearest rotation
        (``U V^T`` of its SVD: the orthogonal polar factor, closest in the Frobenius norm; not
        Gram-Schmidt, which would favour the first column).

    Raises:
        InvalidInputError: Not orthonormal to ``tol`` or not right-handed.
    """
    r = rotation
    gram = np.swapaxes(r, -1, -2) @ r
    gram[..., 0, 0] -= 1.0
    gram[..., 1, 1] -= 1.0
    gram[..., 2, 2] -= 1.0
    err = np.abs(gram).max(axis=(-1, -2))
    det = (  # triple product of the columns
        r[..., 0, 0] * (r[..., 1, 1] * r[..., 2, 2] - r[..., 2, 1] * r[..., 1, 2])
        - r[..., 0, 1] * (r[..., 1, 0] * r[..., 2, 2] - r[..., 2, 0] * r[..., 1, 2])
        + r[..., 0, 2] * (r[..., 1, 0] * r[..., 2, 1] - r[..., 2, 0] * r[..., 1, 1])
    )
    bad = (err > tol) | (det < 0)
    if np.any(bad):
        idx = int(np.argmax(bad)) if np.ndim(bad) else 0
        e = float(np.ravel(err)[idx])
        d = float(np.ravel(det)[idx])
        where = f" (sample {idx})" if np.ndim(bad) else ""
        raise InvalidInputError(
            name,
            f"rotation block{where} is not a proper rotation (|R^T R - I| = {e:.3e}, "
            f"det = {d:.6f}; need orthonormal to {tol:g} and det = +1)",
        )
    fix = err > _EXACT
    if not np.any(fix):
        return rotation
    out = np.array(rotation, dtype=float, copy=True)
    u, _, vt = np.linalg.svd(out[fix] if np.ndim(fix) else out)
    nearest = u @ vt
    if np.ndim(fix):
        out[fix] = nearest
    else:
        out = nearest
    return out


_BOTTOM = np.array([0.0, 0.0, 0.0, 1.0])


def check_homogeneous(pose: np.ndarray, name: str) -> np.ndarray:
    """Check that ``pose`` (..., 4, 4) is a homogeneous rigid transform.

    Returns:
        ``pose``, or a copy whose rotation blocks were re-orthonormalised (see
        :func:`check_rotation` and :data:`ROTATION_TOLERANCE`).

    Raises:
        InvalidInputError: Bottom row is not (0, 0, 0, 1) or the rotation is invalid.
    """
    if np.abs(pose[..., 3, :] - _BOTTOM).max() > 1e-12:
        raise InvalidInputError(name, "bottom row of a homogeneous transform must be (0, 0, 0, 1)")
    view = pose[..., :3, :3]
    rot = check_rotation(view, name)
    if rot is view:
        return pose
    out = np.array(pose, dtype=float, copy=True)
    out[..., :3, :3] = rot
    return out
