"""Notebooks run top to bottom without errors (headless; outputs are not committed)."""

from __future__ import annotations

import time
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
@pytest.mark.slow
def test_notebook_executes(path):
    nb = nbformat.read(path, as_version=4)
    assert all(not cell.get("outputs") for cell in nb.cells if cell.cell_type == "code"), (
        f"{path.name} has committed outputs: clear them"
    )
    start = time.perf_counter()
    client = NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    client.execute()
    assert time.perf_counter() - start < 120, "a notebook must run in under 2 minutes"
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = "\n".join(o.get("text", "") for o in outputs)
    if path.name == "kinematics.ipynb":
        assert "largest closure gap" in text
    if path.name == "your_robot.ipynb":
        assert "improved" in text and "round trip" in text
        rich = [o for o in outputs if o.get("output_type") == "display_data"]
        assert any("<iframe" in o["data"].get("text/html", "") for o in rich)  # meshcat
    if path.name == "tour.ipynb":
        assert "transfer factor" in text
        rich = [o for o in outputs if o.get("output_type") == "display_data"]
        assert any("image/png" in o["data"] for o in rich)  # the matplotlib figure
        assert any("<iframe" in o["data"].get("text/html", "") for o in rich)  # meshcat
        assert any("ideal plant" in o["data"].get("text/markdown", "") for o in rich)


def test_there_are_notebooks():
    assert {p.name for p in NOTEBOOKS} >= {"kinematics.ipynb", "tour.ipynb"}
