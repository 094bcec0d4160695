"""The notebooks: committed with their outputs, and those outputs are what a fresh run gives.

The docs site renders the notebooks from their committed outputs (docs/conf.py never executes
them); the slow test here executes each one (the only place the suite runs them) and compares.
Regenerate the committed outputs after changing a notebook or the code it shows:

    python -m tests.test_notebooks          # executes notebooks/*.ipynb, writes them back

What is committed is the executed notebook in :func:`committed_form`: no execution timestamps,
no interpreter metadata, consecutive stream chunks merged (where the kernel splits a print is
timing), and the meshcat viewer's outputs (marked ``metadata["viewer"]`` by the notebook) kept as
their text note only: its HTML page is ~1 MB of three.js whose object ids (``uuid1``: the time and
the machine's address) change on every run.

Comparison (:func:`differences`), cell by cell in the committed form: the same outputs, the same
kinds and the same text around the numbers. The numbers come from the same double-precision
computations on the same inputs, so a fresh run may differ from the committed one by round-off
only: each number to 1e-12 absolute below 1 and 1e-12 relative above (SI units; the bound the
project holds its backends to), which lets through the quantities printed at the round-off
floor (closure gaps, round trips: 1e-17 ... 1e-13) and nothing a rounded print would show; a
rounded value that lands on the other side of a rounding boundary fails, and is regenerated.
Images are compared by kind only: matplotlib's PNG bytes depend on its version and fonts, and
every number a figure shows is printed beside it.
"""

from __future__ import annotations

import copy
import json
import re
import sys
import time
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
ROUND_OFF = 1e-12  # round-off of the printed numbers: absolute below 1, relative above
TEXT_KINDS = ("text/plain", "text/markdown")


def execute(path: Path, timeout: float = 120.0) -> nbformat.NotebookNode:
    """``path`` executed top to bottom in a fresh ``python3`` kernel, run from its folder."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        timeout=timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()
    return nb


def committed_form(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """``nb`` as it is committed: see the module docstring (a copy; ``nb`` is left alone)."""
    nb = copy.deepcopy(nb)
    nb.metadata = nbformat.from_dict({"kernelspec": nb.metadata["kernelspec"]})
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        if cell.cell_type != "code":
            continue
        outputs = []
        for out in cell.outputs:
            if out.output_type == "display_data" and out.metadata.get("viewer"):
                out.data = {k: v for k, v in out.data.items() if k == "text/plain"}
            last = outputs[-1] if outputs else None
            if out.output_type == "stream" and last and last.output_type == "stream":
                if last.name == out.name:
                    last.text += out.text
                    continue
            outputs.append(out)
        cell.outputs = outputs
    return nb


def _numbers_differ(ours: str, theirs: str) -> bool:
    """Whether two printed numbers differ by more than round-off (module docstring)."""
    a, b = float(ours), float(theirs)
    return abs(a - b) > ROUND_OFF * max(1.0, abs(a), abs(b))


def _text_differs(ours: str, theirs: str) -> bool:
    """Whether two outputs differ in their words or by more than round-off in a number."""
    if NUMBER.split(ours) != NUMBER.split(theirs):
        return True
    pairs = zip(NUMBER.findall(ours), NUMBER.findall(theirs), strict=True)
    return any(_numbers_differ(a, b) for a, b in pairs)


def differences(committed: nbformat.NotebookNode, fresh: nbformat.NotebookNode) -> list[str]:
    """Where the committed outputs and a fresh run's (both in committed form) disagree."""
    found = []
    cells = zip(committed.cells, fresh.cells, strict=True)
    for i, (ours, theirs) in enumerate(cells):
        if ours.cell_type != "code":
            continue
        if ours.get("execution_count") != theirs.get("execution_count"):
            found.append(f"cell {i}: execution count")
        if len(ours.outputs) != len(theirs.outputs):
            found.append(
                f"cell {i}: {len(ours.outputs)} outputs, a fresh run {len(theirs.outputs)}"
            )
            continue
        for j, (a, b) in enumerate(zip(ours.outputs, theirs.outputs, strict=True)):
            where = f"cell {i} output {j}"
            if (a.output_type, a.get("name")) != (b.output_type, b.get("name")):
                found.append(f"{where}: {a.output_type} vs {b.output_type}")
            elif a.output_type == "stream":
                if _text_differs(a.text, b.text):
                    found.append(f"{where}:\n{a.text}\nfresh:\n{b.text}")
            elif set(a.get("data", {})) != set(b.get("data", {})):
                found.append(f"{where}: kinds {sorted(a.data)} vs {sorted(b.data)}")
            else:
                for kind in (k for k in TEXT_KINDS if k in a.get("data", {})):
                    if _text_differs(a.data[kind], b.data[kind]):
                        found.append(f"{where} ({kind}):\n{a.data[kind]}\nfresh:\n{b.data[kind]}")
    return found


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_committed_with_its_outputs(path):
    """Every code cell was executed, in order, and the file is in its committed form: nothing
    of this machine (its paths, a loopback URL, timestamps) and no error."""
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert [c.execution_count for c in code] == list(range(1, len(code) + 1)), (
        f"{path.name} is not executed top to bottom: python -m tests.test_notebooks"
    )
    assert any(c.outputs for c in code)
    assert nb == committed_form(nb), f"{path.name} is not in committed form"
    text = json.dumps(nb)
    for trace in (str(ROOT), str(Path.home()), "127.0.0.1", "localhost", "iopub", "Traceback"):
        assert trace not in text, f"{path.name} carries {trace!r}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
@pytest.mark.slow
def test_notebook_reproduces_its_committed_outputs(path):
    """A fresh run: no error, under 2 minutes, the outputs the notebook is about, and the
    committed outputs equal to the fresh ones (module docstring)."""
    start = time.perf_counter()
    nb = execute(path)
    assert time.perf_counter() - start < 120, "a notebook must run in under 2 minutes"
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert not [o for o in outputs if o.get("name") == "stderr"]
    text = "\n".join(o.get("text", "") for o in outputs)
    rich = [o for o in outputs if o.get("output_type") == "display_data"]
    viewer = [o for o in rich if o.metadata.get("viewer") == "meshcat"]
    if path.name == "kinematics.ipynb":
        assert "largest closure gap" in text
    if path.name == "your_robot.ipynb":
        assert "improved" in text and "round trip" in text
        assert len(viewer) == 2
    if path.name == "tour.ipynb":
        assert "transfer factor" in text
        assert any("image/png" in o["data"] for o in rich)  # the matplotlib figure
        assert any("ideal plant" in o["data"].get("text/markdown", "") for o in rich)
        assert len(viewer) == 1
    if path.name == "design.ipynb":
        assert "meet every constraint" in text and "on the Pareto front" in text
        assert "beats the default on two criteria with every constraint met: True" in text
        assert "re-simulated" in text
        assert any("image/png" in o["data"] for o in rich)  # the Pareto front
        assert len(viewer) == 1
    for out in viewer:  # the self-contained page while the notebook runs; the note beside it
        assert out.data["text/html"].startswith("<iframe srcdoc=")
        assert out.data["text/plain"].startswith("[meshcat: ")
    committed = nbformat.read(path, as_version=4)
    found = differences(committed, committed_form(nb))
    assert not found, (
        f"{path.name}: committed outputs stale (python -m tests.test_notebooks):\n"
        + ("\n".join(found))
    )


def test_the_comparison_sees_a_changed_number_and_forgives_round_off():
    """:func:`differences` on hand-made outputs: round-off at 1e-17 passes; a changed last
    digit, a changed integer and a changed word do not."""

    def notebook(*texts: str) -> nbformat.NotebookNode:
        cells = []
        for n, t in enumerate(texts, start=1):
            cell = nbformat.v4.new_code_cell("print()", execution_count=n)
            cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=t)]
            cells.append(cell)
        return nbformat.v4.new_notebook(cells=cells)

    same = ("transfer factor 0.2982", "gap 2.7e-17 m", "nq = 32", "reachable: True")
    base = notebook(*same)
    assert not differences(base, notebook(*same))
    assert not differences(base, notebook(same[0], "gap 5.5e-17 m", *same[2:]))
    for changed in (
        ("transfer factor 0.2981", *same[1:]),
        (same[0], "gap 2.7e-11 m", *same[2:]),
        (*same[:2], "nq = 33", same[3]),
        (*same[:3], "reachable: False"),
    ):
        assert differences(base, notebook(*changed)), changed


def test_there_are_notebooks():
    assert {p.name for p in NOTEBOOKS} >= {
        "design.ipynb",
        "kinematics.ipynb",
        "tour.ipynb",
        "your_robot.ipynb",
    }


if __name__ == "__main__":  # python -m tests.test_notebooks [NOTEBOOK ...]
    for name in sys.argv[1:] or [str(p) for p in NOTEBOOKS]:
        nbformat.write(committed_form(execute(Path(name).resolve())), name)
        print("executed and written:", name)
