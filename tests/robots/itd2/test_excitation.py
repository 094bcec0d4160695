"""The ITD II's excitation designer (itd_pin.robots.itd2.excitation): a better-conditioned
excitation within the limits, and a rescaling that holds them."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.mark.slow
def test_excitation_designer_lowers_the_condition_number_within_the_limits(itd_setup):
    from itd_pin.robots.itd2.excitation import design_excitation

    robot, reg, _, base = itd_setup
    exc = design_excitation(robot, reg, base, base_frequency=1.0, harmonics=3, n_grid=16, maxiter=1)
    assert exc.condition_number <= exc.initial_condition_number
    p = robot.params
    assert exc.peak_slider_speed <= 0.5 * p.slider_velocity_limit + 1e-9
    assert exc.peak_force <= 0.5 * p.actuator_force_limit + 1e-9 and exc.stroke_margin > 0
    assert np.isfinite(exc.condition_number) and exc.condition_number >= 1.0


@pytest.mark.slow
def test_excitation_scaling_holds_every_limit_or_raises(itd_setup):
    """The rescaling checks its last pass: a design with a tight speed limit ends inside it."""
    from itd_pin.robots.itd2.excitation import design_excitation

    robot, reg, _, base = itd_setup
    p = robot.params
    exc = design_excitation(robot, reg, base, base_frequency=2.0, harmonics=3, n_grid=16,
                            maxiter=0, speed=0.05, workspace=1.0)  # fmt: skip
    assert exc.peak_slider_speed <= 0.05 * p.slider_velocity_limit * (1 + 1e-12)
