"""The identification's friction model (itd_pin.identification.friction) against the
plant's friction (itd_pin.simulation.friction)."""

from __future__ import annotations

import numpy as np

from itd_pin.identification.friction import FrictionModel
from itd_pin.simulation.plant import Friction


def test_regressor_friction_columns_match_the_plant_friction(robot):
    fm = FrictionModel(smoothing_velocity=1e-3, stribeck_velocity=0.02)
    fr = Friction(
        viscous=np.arange(6) + 1.0,
        coulomb=np.full(6, 0.3),
        stribeck=np.full(6, 0.1),
        stribeck_velocity=0.02,
    )
    v = np.random.default_rng(0).normal(0, 0.02, 6)
    np.testing.assert_allclose(fm.force(fm.coefficients(fr), v), -fr.force(v), rtol=1e-14)
