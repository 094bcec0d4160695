"""The shipped example robots (itd_pin.description.examples): the committed urdf/*.urdf are what
their generators write now."""

from __future__ import annotations

from pathlib import Path

import pytest

from itd_pin.description import examples

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", examples.EXAMPLES)
def test_committed_urdf_does_not_drift(name):
    committed = (ROOT / "urdf" / f"{name}.urdf").read_text(encoding="utf-8")
    assert committed == examples.example_urdf(name), f"make urdf regenerates urdf/{name}.urdf"
