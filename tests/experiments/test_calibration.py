"""The paper's one calibrated value (itd_pin.experiments.calibration): Fig. 4's PD-only transfer at
the paper's 0.3, and the calibration's own input checks."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import InvalidInputError
from itd_pin.experiments.calibration import calibrate_slider_mass, fig4_pd_transfer
from itd_pin.robots.itd2 import RobotParams


def test_calibration_holds(robot):
    """The one calibrated value: Fig. 4 PD-only within ±2 dB of the paper's 0.3."""
    t = fig4_pd_transfer(RobotParams.itd2())
    assert abs(20 * np.log10(t / 0.3)) <= 2.0


@pytest.mark.parametrize("iterations", [0, -1, 2.5, True])
def test_calibration_needs_at_least_one_bisection_step(iterations):
    with pytest.raises(InvalidInputError, match="iterations"):
        calibrate_slider_mass(iterations=iterations)
