"""Actuator friction, :mod:`itd_pin.simulation.friction`: the model's force (viscous,
smoothed Coulomb, Stribeck), its symmetry and dissipation, its sizing to a chain and its
refusals. The plant's energy under it is ``tests/simulation/test_plant.py``'s."""

from __future__ import annotations

import math

import numpy as np
import pytest

from itd_pin import InvalidInputError
from itd_pin.simulation.friction import Friction


def test_the_force_is_the_documented_model_per_actuator():
    """-(c v + (F_c + F_s exp(-(v / v_s)^2)) tanh(v / v_d)) on each actuator, with its
    own coefficients, against the formula evaluated in plain floats."""
    fr = Friction([2.0, 0.5], [0.2, 0.1], 1e-3, [0.3, 0.0], 1e-2)
    for v in ([0.0, 0.0], [1e-4, -2e-3], [0.05, 3e-3], [-1.0, 1.0]):
        got = fr.force(np.array(v))
        for i, vi in enumerate(v):
            c, fc, fs = (float(x[i]) for x in (fr.viscous, fr.coulomb, fr.stribeck))
            static = fc + fs * math.exp(-((vi / 1e-2) ** 2))
            assert got[i] == pytest.approx(-(c * vi + static * math.tanh(vi / 1e-3)), rel=1e-14)


def test_friction_is_odd_and_never_does_work():
    """f(-v) = -f(v), and f(v) v <= 0 at every velocity: friction only takes energy out;
    past a few smoothing velocities the Coulomb part is its full value."""
    fr = Friction(1.5, 0.4, 1e-3, 0.2, 5e-3)
    v = np.linspace(-0.5, 0.5, 2001)
    f = fr.force(v)
    assert np.array_equal(fr.force(-v), -f)
    assert np.all(f * v <= 0) and f[v > 0].max() < 0
    fast = np.array([0.1])
    assert fr.force(fast)[0] == pytest.approx(-(1.5 * 0.1 + 0.4), rel=1e-12)


def test_sizing_to_a_chain_and_the_refusals():
    """One number becomes one per actuator; a list of another length, a negative or
    non-finite coefficient and a non-positive velocity scale are refused by name."""
    sized = Friction(viscous=[1.0, 2.0, 3.0], coulomb=0.5).sized(3)
    assert sized.viscous.tolist() == [1.0, 2.0, 3.0] and sized.coulomb.tolist() == [0.5] * 3
    with pytest.raises(InvalidInputError, match=r"viscous.*3 coefficients for a chain with 2"):
        Friction(viscous=[1.0, 2.0, 3.0]).sized(2)
    for kwargs, name in (
        ({"coulomb": -0.1}, "coulomb"),
        ({"viscous": [1.0, np.nan]}, "viscous"),
        ({"stribeck": [[1.0]]}, "stribeck"),
        ({"viscous": "x"}, "viscous"),
        ({"smoothing_velocity": 0.0}, "smoothing_velocity"),
        ({"stribeck_velocity": -1.0}, "stribeck_velocity"),
    ):
        with pytest.raises(InvalidInputError, match=f"'{name}'"):
            Friction(**kwargs)
