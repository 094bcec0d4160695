"""The one calibration of the default robot against the paper (issue "Reproduce the paper").

No masses or geometry of the ITD II were published. The paper's PD-only
transfer factor for a 12 Hz, 1 mm base translation in x (Fig. 4: 0.3, −10 dB)
depends mostly on how much of the effective moving mass sits in the sliders.
With the tool mass fixed at its assumed value, this module finds the slider
mass (hence the slider/tool mass ratio) that reproduces it, by bisection on
the logarithm of the mass. Run once with ``itd-pin calibrate``; the result is
written into :meth:`RobotParams.itd2` by hand, rounded to 10 g, and
``docs/PARAMETERS.md`` records the procedure and the scan. Nothing else is
tuned to the paper.
"""

from __future__ import annotations

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.experiments.paper import run_case
from itd_pin.robots.itd2.params import RobotParams

PAPER_FIG4_PD_TRANSFER = 0.3


def fig4_pd_transfer(params: RobotParams, duration: float = 1.0) -> float:
    """PD-only transfer factor of the Fig. 4 experiment for ``params`` (ideal lumped plant)."""
    return run_case({"experiment": "fig4", "ff": "none", "duration": duration}, params)["transfer"]


def calibrate_slider_mass(
    target: float = PAPER_FIG4_PD_TRANSFER,
    bounds: tuple[float, float] = (0.05, 0.6),
    iterations: int = 8,
    params: RobotParams | None = None,
) -> dict:
    """Bisect the slider mass [kg] so that the Fig. 4 PD-only transfer factor equals ``target``.

    Returns:
        ``{"slider_mass_kg", "tool_mass_kg", "ratio", "transfer", "scan": [(mass, transfer)]}``.

    Raises:
        InvalidInputError: ``iterations`` is not an integer >= 1 (no bisection step: no
            calibrated value), or ``bounds`` is not ``0 < low < high`` [kg].
    """
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)):
        raise InvalidInputError("iterations", f"expected an integer >= 1, got {iterations!r}")
    if iterations < 1:
        raise InvalidInputError(
            "iterations", f"must be >= 1 (each one is a bisection step), got {iterations}"
        )
    try:
        low, high = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise InvalidInputError("bounds", f"expected (low, high) [kg], got {bounds!r}") from None
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
        raise InvalidInputError("bounds", f"need 0 < low < high [kg], got {bounds!r}")
    params = params or RobotParams.itd2()
    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    scan = []
    f_lo = fig4_pd_transfer(params.with_slider_mass(np.exp(lo))) - target
    scan.append((float(np.exp(lo)), f_lo + target))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f_mid = fig4_pd_transfer(params.with_slider_mass(np.exp(mid))) - target
        scan.append((float(np.exp(mid)), f_mid + target))
        if np.sign(f_mid) == np.sign(f_lo):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    mass = float(np.exp(0.5 * (lo + hi)))
    return {
        "slider_mass_kg": mass,
        "tool_mass_kg": params.tool_mass,
        "ratio": mass / params.tool_mass,
        "transfer": float(fig4_pd_transfer(params.with_slider_mass(mass))),
        "scan": scan,
    }
