"""The identification study (itd_pin.experiments.identification, identification_doc):
the identified feed-forward on Fig. 4, and docs/IDENTIFICATION.md's results block."""

from __future__ import annotations

import pytest


@pytest.mark.slow
def test_identified_feedforward_matches_the_true_plant_on_fig4(heavier_plant, identified_heavier):
    """Fig. 4 (12 Hz, 1 mm) on the heavier plant with friction: the identified model's
    feed-forward within 1 dB of the one that knows the plant, and better than the nominal
    model's by several dB (measured 7.6 dB over 1 s: docs/IDENTIFICATION.md)."""
    from itd_pin.experiments import identification as ex

    _, true, friction, _ = heavier_plant
    res = ex.fig4_feedforward(identified_heavier, true, friction, duration=0.6)
    assert abs(res["identified_minus_true_db"]) <= 1.0
    assert res["nominal_minus_identified_db"] >= 3.0
    assert res["transfer_db"]["pd_only"] > res["transfer_db"]["nominal"]


def test_identification_doc_quotes_the_committed_simulation():
    """docs/IDENTIFICATION.md's results block is generated from the committed report, and the
    report meets the issue's bounds (20 s at 1 kHz, plant +20 %, friction on)."""
    import json
    from pathlib import Path

    from itd_pin.experiments import identification as ex

    root = Path(__file__).resolve().parents[2]
    report = json.loads((root / "docs" / "identification" / "simulate.json").read_text())
    text = (root / "docs" / "IDENTIFICATION.md").read_text(encoding="utf-8")
    assert ex.updated_doc(text, report) == text
    assert report["mass_relative_error_max"] <= 0.02
    assert report["friction_relative_error_max"] <= 0.05
    assert report["validation_force_rms_N"] < report["validation_force_rms_nominal_N"]
    assert abs(report["fig4"]["identified_minus_true_db"]) <= 1.0
    assert report["fig4"]["nominal_minus_identified_db"] > 0
