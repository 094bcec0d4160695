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
    """CMake's install rule puts the repository's ``urdf/*.urdf`` into the package at
    ``itd_pin/<SHIPPED_FILES>``, the folder :func:`robot_file` reads first; the wheel's
    packages are the package alone (a data folder mapped there made scikit-build-core's
    editable install put the repository root on ``itd_pin.__path__``)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert config["tool"]["scikit-build"]["wheel"]["packages"] == ["itd_pin"]
    rule = (
        f"install(DIRECTORY urdf/ DESTINATION itd_pin/{SHIPPED_FILES} "
        'FILES_MATCHING PATTERN "*.urdf")'
    )
    assert rule in (ROOT / "CMakeLists.txt").read_text()


def test_the_package_path_holds_no_foreign_modules():
    """``itd_pin``'s submodules are its own: no ``itd_pin.itd_pin`` or ``itd_pin.tests``
    (what a data folder mapped into the package did to the editable install's path)."""
    import pkgutil

    import itd_pin

    names = {m.name for m in pkgutil.iter_modules(itd_pin.__path__)}
    assert not names & {"itd_pin", "tests", "docs", "benchmarks"}, sorted(names)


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
