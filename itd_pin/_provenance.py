"""What produced a result: the versions and the machine, recorded in every results JSON."""

from __future__ import annotations

import platform

import numpy as np
import pinocchio as pin


def versions() -> dict:
    """Versions of itd-pin, Pinocchio, NumPy and Python, and the machine."""
    import itd_pin

    return {
        "itd_pin": itd_pin.__version__,
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
    }
