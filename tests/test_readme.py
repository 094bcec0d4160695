"""The README's quick start and example stay true."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert blocks, "README has no python example"
    namespace: dict = {}
    for block in blocks:  # the blocks build on each other
        exec(compile(block, "README.md", "exec"), namespace)
    kin = namespace["kin"]
    forces = namespace["forces"]
    assert abs(kin.qdd_parts["coriolis"]).max() > 0  # the example's base rotates about x
    assert forces.total.shape == (6,)
    assert namespace["reference"].hand_wrench_base.shape == (6,)
    assert 0 < namespace["result"].transfer_factor() < 1


def test_quick_start_has_exactly_the_two_commands():
    quick = README.split("## Quick start", 1)[1].split("##", 1)[0]
    block = re.findall(r"```sh\n(.*?)```", quick, flags=re.S)[0]
    commands = [line.split("#")[0].strip() for line in block.splitlines() if line.strip()]
    assert commands == ["make demo", "make test"]
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^demo: ", makefile, flags=re.M) and re.search(
        r"^test: ", makefile, flags=re.M
    )
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "make test" in ci
