"""The robots' files ship with the package and are found by name
(:func:`itd_pin.registry.robot_file`), so the docs' snippets run from any folder."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

from itd_pin.registry import SHIPPED_FILES, robot_entry, robot_file, robot_names

ROOT = Path(__file__).resolve().parents[2]


def test_every_registered_robots_file_is_found_by_name():
    """Each registered robot with a generated URDF has its shipped file, equal to what its
    entry generates; an unknown name is refused with the list."""
    import itd_pin.robots  # noqa: F401  (registers the ITD II)

    for name in robot_names():
        entry = robot_entry(name)
        if entry.urdf is not None:
            assert robot_file(name).read_text() == entry.urdf_text(), name
    with pytest.raises(Exception, match="no shipped robot file 'nosuch'; shipped: delta"):
        robot_file("nosuch")


def test_the_wheel_ships_the_files_where_they_are_looked_for():
    """``pyproject.toml`` maps the repository's ``urdf/`` into the package at
    ``itd_pin/<SHIPPED_FILES>``, the folder :func:`robot_file` reads first."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    packages = config["tool"]["scikit-build"]["wheel"]["packages"]
    assert packages["itd_pin"] == "itd_pin"
    assert packages[f"itd_pin/{SHIPPED_FILES}"] == "urdf"


def _python_blocks(doc: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / "docs" / doc).read_text(), flags=re.S)


def test_a_doc_snippet_runs_from_any_folder(tmp_path):
    """``docs/LOOPS.md``'s first snippet (the five-bar read from its URDF) runs in an empty
    folder: the file is found by name, not by a path relative to the repository."""
    snippet = _python_blocks("LOOPS.md")[0]
    assert "robot_file(" in snippet
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", snippet], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
