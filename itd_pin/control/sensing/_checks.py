"""The sensors' argument checks (a bad value raises
:class:`~itd_pin.exceptions.InvalidInputError` naming the argument)."""

from __future__ import annotations

import numpy as np

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError


def vec3(value: object, name: str) -> np.ndarray:
    """``value`` as a (3,) float array (argument ``name``)."""
    return as_float_array(value, name, (3,))


def nonnegative(value: object, name: str) -> float:
    """``value`` as a finite float >= 0 (argument ``name``; a bool is no number)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number, got {value!r}")
    if not (np.isfinite(value) and value >= 0):
        raise InvalidInputError(name, f"must be a finite number >= 0, got {value}")
    return float(value)


def positive_rate(value: object, name: str, minimum: float) -> float:
    """``value`` as a finite rate [Hz] > 0 and >= ``minimum`` (argument ``name``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number [Hz], got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise InvalidInputError(name, f"must be a positive rate [Hz], got {value}")
    if value < minimum:
        raise InvalidInputError(name, f"must be at least {minimum:g} Hz, got {value:g} Hz")
    return float(value)
