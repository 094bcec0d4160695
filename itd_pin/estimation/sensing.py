"""The base-sensing choice of a simulation, by name (``--base-sensing`` on the command line).

The registry is the control layer's (:mod:`itd_pin.control.sensing.registry`: the
shipped members, ``estimator`` among them, and :func:`register_base_sensing` for a new
one); its names are kept here, where the estimator lives, as they were.
"""

from __future__ import annotations

from itd_pin.control.sensing.registry import (
    BASE_SENSING,
    base_sensing,
    base_sensing_names,
    register_base_sensing,
)

__all__ = ["BASE_SENSING", "base_sensing", "base_sensing_names", "register_base_sensing"]
