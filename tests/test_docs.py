"""The docs: numbers they quote equal what the code measures now, and the Sphinx site
(docs/conf.py) builds without a warning and shows the notebooks' committed outputs."""

from __future__ import annotations

import re
import subprocess
import sys
from html import escape
from pathlib import Path

import nbformat
import numpy as np
import pytest

import itd_pin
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


def _build_site(out: Path, *extra: str) -> subprocess.CompletedProcess:
    """``sphinx-build -nW`` of ``docs/`` into ``out`` (nitpicky, warnings as errors)."""
    cmd = [sys.executable, "-m", "sphinx", "-nW", "--keep-going", "-q", "-b", "html", *extra]
    cmd += [str(ROOT / "docs"), str(out / "html"), "-d", str(out / "doctrees")]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)


@pytest.mark.slow
def test_docs_site_builds_without_a_warning(tmp_path):
    """The Sphinx site (docs/*.md, the API reference, the notebooks) builds with ``-nW``: a
    broken cross-reference, an undocumented public object or a malformed docstring fails."""
    run = _build_site(tmp_path)
    assert run.returncode == 0, f"sphinx-build -nW failed:\n{run.stderr[-6000:]}"
    html = tmp_path / "html"
    for page in ["index", "PLANT", "REPRODUCTION", "api/itd_pin", "api/simulation"]:
        assert (html / f"{page}.html").is_file(), page
    simulation = (html / "api" / "simulation.html").read_text(encoding="utf-8")
    # a short name in a docstring links to where the object is documented
    assert 'href="model.html#itd_pin.model.chain.ClosedChain"' in simulation
    assert 'id="itd_pin.simulation.plant.Plant"' in simulation
    top = (html / "api" / "itd_pin.html").read_text(encoding="utf-8")
    for name in (n for n in itd_pin.__all__ if not n.startswith("__")):
        assert f'<span class="pre">{name}</span></code></a>' in top, f"itd_pin.{name} is not linked"
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        page = (html / "notebooks" / f"{path.stem}.html").read_text(encoding="utf-8")
        _assert_shows_committed_outputs(nbformat.read(path, as_version=4), page, path.name)
    kinematics = (html / "notebooks" / "kinematics.html").read_text(encoding="utf-8")
    assert "<pre><span></span>reachable: True, stroke margin " in kinematics


def _assert_shows_committed_outputs(nb, page: str, name: str) -> None:
    """A notebook's page shows its committed outputs (never executed by the build: conf.py's
    ``nb_execution_mode = "off"``): every printed text verbatim, every figure as an image,
    and no loopback URL (the meshcat viewer is committed as its text note only)."""
    assert "cell_input" in page, name
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    texts = [o.text for o in outputs if o.output_type == "stream"]
    texts += [o.data["text/plain"] for o in outputs if set(o.get("data", {})) == {"text/plain"}]
    assert texts, f"{name} has no committed output"
    for text in texts:
        assert f"<pre><span></span>{escape(text, quote=False)}" in page, (name, text)
    figures = sum("image/png" in o.get("data", {}) for o in outputs)
    assert (
        len(re.findall(r'<img alt="[^"]*" src="\.\./_images/[0-9a-f]{64}\.png"', page)) == figures
    )
    assert "127.0.0.1" not in page and "localhost" not in page, name


def test_loops_doc_example_runs(monkeypatch):
    """The example runs, keeps its own two checks (forward dynamics undoes the inverse, IK
    undoes FK), and what its comments claim holds: closures within 1e-12 m, the completed
    velocity and acceleration on the constraints, one force per actuated joint."""
    text = (ROOT / "docs" / "LOOPS.md").read_text(encoding="utf-8")
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert code.count("assert ") >= 2, "the LOOPS.md example lost its checks"
    monkeypatch.chdir(ROOT)
    ns: dict = {}
    exec(compile(code, "docs/LOOPS.md", "exec"), ns)
    chain, q, v = ns["chain"], ns["q"], ns["v"]
    assert np.abs(chain.closure_residual(q)).max() <= 1e-12
    assert np.abs(chain.closure_jacobian(q) @ v).max() <= 1e-12
    assert np.asarray(ns["f"].actuator).shape == (chain.n_actuated,) == (2,)
    np.testing.assert_allclose(chain.actuator_positions(q), [0.1, -0.05], atol=1e-12)
