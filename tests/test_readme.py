"""The README's quick start and example stay true."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


@pytest.mark.slow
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


def _command_line_section() -> str:
    return README.split("## Command line", 1)[1].split("\n## ", 1)[0]


def test_the_cli_example_prints_what_the_readme_quotes_and_the_table_says(capsys):
    """The quoted `simulate` output is what the command prints now, and its transfer factor is
    the reproduction table's Fig. 4 PD+FF value."""
    from itd_pin.cli import main

    section = _command_line_section()
    example = re.search(r"\$ itd-pin (simulate[^\n]*)\n(.*?)```", section, flags=re.S)
    assert main(example.group(1).split()) == 0
    assert capsys.readouterr().out == example.group(2)
    quoted = re.search(r"transfer factor on x: ([0-9.]+)", example.group(2)).group(1)
    # the example runs the device timing (one sample on every path): the table's device
    # column (its last but one; the last is that number's role)
    row = re.search(
        r"\| Fig\. 4 [^|]*\| transfer factor, PD\+FF \|.*\| ([0-9.]+) [^|]*\| [a-z ]+ \|\n", README
    )
    assert f"{float(quoted):.3g}" == row.group(1)


def test_every_listed_command_and_option_exists(capsys):
    from itd_pin.cli import main

    listing = _command_line_section().split("```", 2)[1]
    commands = {}
    current = None
    for line in listing.strip().splitlines():
        words = line.split()
        if words[0] == "itd-pin":  # a new command ("" for the top-level options)
            current = "" if words[1].startswith("-") else words[1]
            commands.setdefault(current, [])
        commands[current] += re.findall(r"--[a-z][a-z-]*", line)
    assert set(commands) >= {"reproduce", "fidelity", "simulate", "summary", "calibrate", "urdf"}
    for command, flags in commands.items():
        assert main([command, "--help"] if command else ["--help"]) == 0
        help_text = capsys.readouterr().out
        for flag in flags:
            assert flag in help_text, (command, flag)
