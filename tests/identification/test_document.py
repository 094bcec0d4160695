"""docs/IDENTIFICATION.md is held to its command: the command it quotes gives the committed
report's settings, and the command's own code, rerun at quick settings, prints a block of
the document's form that meets the claims the document makes (the full run takes ~18 min
here: regenerate with the quoted command; its block then equals the committed report's,
tests/experiments/test_identification.py)."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _shape(block: str) -> str:
    """The block with every number replaced (its form, not its figures)."""
    return re.sub(r"[-+−]?\d+(\.\d+)?(e[-+]?\d+)?", "#", block)


@pytest.mark.slow
def test_the_document_is_what_its_command_prints_at_quick_settings():
    from itd_pin.cli import parse_args
    from itd_pin.experiments import identification as ex

    committed = json.loads((ROOT / "docs" / "identification" / "simulate.json").read_text())
    args = parse_args(shlex.split(ex.RESULTS_COMMAND)[1:])  # the command the document quotes
    assert args.simulate and args.fig4 and args.report == "docs/IDENTIFICATION.md"
    assert (args.perturb, args.perturb_mode) == (committed["perturb"], committed["perturb_mode"])
    assert committed["seed"] == 0 and committed["duration_s"] == ex.DURATION  # the defaults
    quick = ex.simulate_identification(
        perturb=args.perturb, perturb_mode=args.perturb_mode, fig4=True, duration=4.0,
        validation_duration=1.0, design_iterations=0, log=lambda _: None,
    )  # fmt: skip
    text = (ROOT / "docs" / "IDENTIFICATION.md").read_text(encoding="utf-8")
    start, end = ex.DOC_MARKERS
    block = text.split(start, 1)[1].split(end, 1)[0]
    assert _shape(ex.results_section(quick)) == _shape(block)
    assert quick["mass_relative_error_max"] <= 0.02  # the document's "masses <= 2 %"
    assert quick["friction_relative_error_max"] <= 0.05  # "friction <= 5 %"
    assert abs(quick["fig4"]["identified_minus_true_db"]) <= 1.0  # "within 1 dB"
    assert quick["fig4"]["nominal_minus_identified_db"] > 0  # "beats the nominal one"
    assert quick["validation_force_rms_N"] < quick["validation_force_rms_nominal_N"]
