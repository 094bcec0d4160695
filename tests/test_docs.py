"""Numbers quoted in the docs equal what the code measures now."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from itd_pin.summary import robot_summary

ROOT = Path(__file__).resolve().parents[1]


def test_parameters_doc_quotes_the_current_workspace_check(robot):
    text = (ROOT / "docs" / "PARAMETERS.md").read_text(encoding="utf-8")
    ws = robot_summary(robot, n_interior=1000, seed=0)["workspace"]
    quoted = {
        "condition number": f"**{ws['max_condition']:.2f}**",
        "stroke margin": f"| {ws['stroke_margin_m'] * 1e3:.1f} mm |",
        "strut z ratio": f"| {ws['min_strut_z_ratio']:.3f}:",
        "strut angle": f"{np.degrees(np.arccos(ws['min_strut_z_ratio'])):.1f}°",
        "universal angle": f"{np.degrees(ws['max_universal_angle_rad']):.1f}° (singular at 90°)",
        "slider range": f"{min(ws['q_min_m']) * 1e3:.1f} … +{max(ws['q_max_m']) * 1e3:.1f} mm",
    }
    for what, fragment in quoted.items():
        assert fragment in text, f"docs/PARAMETERS.md is stale ({what}: expected {fragment!r})"
