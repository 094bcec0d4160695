"""The shipped example robots (itd_pin.description.examples): the committed urdf/*.urdf are what
their generators write now."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from itd_pin.description import examples

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", examples.EXAMPLES)
def test_committed_urdf_does_not_drift(name):
    committed = (ROOT / "urdf" / f"{name}.urdf").read_text(encoding="utf-8")
    assert committed == examples.example_urdf(name), f"make urdf regenerates urdf/{name}.urdf"


def test_the_urdf_builders_cross_product_is_numpys_bit_for_bit():
    """The examples' URDFs are written with ``repr``: their cross product must round as
    ``np.cross`` does, signed zeros included (unit axes, exact zeros, mixed magnitudes)."""
    from itd_pin.description.examples._urdf import _cross

    rng = np.random.default_rng(5)
    pairs = [(rng.standard_normal(3) * 10.0 ** rng.integers(-8, 8, 3), rng.standard_normal(3))
             for _ in range(2000)]  # fmt: skip
    pairs += [([0.0, 0.0, 1.0], [-0.5, 0.0, -0.0]), ([-0.0, 0.0, 0.0], [1.0, -2.0, 3.0]),
              (np.array([1.0, 0.0, 0.0]), np.array([0.0, -1.0, 0.0]))]  # fmt: skip
    for a, b in pairs:
        got, want = _cross(a, b), np.cross(a, b)
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes()
