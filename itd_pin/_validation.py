"""Input checking helpers: convert, check shape and finiteness, raise typed errors."""

from __future__ import annotations

import numpy as np

from itd_pin.exceptions import InvalidInputError


def as_float_array(value, name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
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
            name, f"contains a non-finite value ({arr[tuple(bad)]}) at index {tuple(bad)}"
        )
    return arr


def as_batched(value, name: str, tail: tuple[int, ...]) -> tuple[np.ndarray, bool]:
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


def check_rotation(rotation: np.ndarray, name: str, tol: float = 1e-9) -> None:
    """Check that ``rotation`` (..., 3, 3) is a proper rotation to ``tol``.

    Raises:
        InvalidInputError: Not orthonormal or not right-handed.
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
        raise InvalidInputError(
            name,
            f"rotation block is not a proper rotation (|R^T R - I| = {e:.3e}, det = {d:.6f}; "
            f"need orthonormal to {tol:g} and det = +1)",
        )


_BOTTOM = np.array([0.0, 0.0, 0.0, 1.0])


def check_homogeneous(pose: np.ndarray, name: str) -> None:
    """Check that ``pose`` (..., 4, 4) is a homogeneous rigid transform.

    Raises:
        InvalidInputError: Bottom row is not (0, 0, 0, 1) or the rotation is invalid.
    """
    if np.abs(pose[..., 3, :] - _BOTTOM).max() > 1e-12:
        raise InvalidInputError(name, "bottom row of a homogeneous transform must be (0, 0, 0, 1)")
    check_rotation(pose[..., :3, :3], name)
