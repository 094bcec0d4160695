"""Every repository path the text names exists (files move; their mentions must follow).

What counts as a path: a token that starts with one of the repository's folders
(``src/``, ``tests/``, ``docs/``, ``itd_pin/``, ``benchmarks/``, ``notebooks/``), not
preceded by a letter, digit, ``.``, ``/`` or ``-`` (so ``my_tests/x`` and
``../docs/x`` are not), and runs on over letters, digits, ``_``, ``.``, ``/`` and ``-``
to a letter, digit, ``_`` or ``/`` (a sentence's full stop is not part of it). Not paths:
a pattern (the token followed by ``<``, ``*``, ``{`` or ``[``: ``tests/cli/test_<command>.py``,
``docs/*.md``) and a placeholder (a part in capitals: ``docs/fidelity/NAME/results.json``).
A path exists when it is a file or folder of the repository, or a document Sphinx names
without its suffix (``notebooks/tour`` for ``notebooks/tour.ipynb``).

Where it is read: every tracked ``.py``, ``.md``, ``.rst``, ``.txt``, ``.cpp`` and
``.hpp`` file under ``itd_pin/``, ``tests/``, ``benchmarks/``, ``docs/`` and ``src/``, and
the README (code, comments and docstrings alike). The generated documents
(docs/ESTIMATION.md, docs/REPRODUCTION.md) are read too: their generators name the
same paths, and the reproduce tests hold the two byte for byte.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FOLDERS = ("src", "tests", "docs", "itd_pin", "benchmarks", "notebooks")
SUFFIXES = {".py", ".md", ".rst", ".txt", ".cpp", ".hpp"}
SPHINX_SUFFIXES = (".md", ".ipynb")

PATH = re.compile(
    r"(?<![\w./-])((?:" + "|".join(FOLDERS) + r")/(?:[\w./-]*[\w/])?)(?![\w<*{\[/-]|\.[\w<*{])"
)
PLACEHOLDER = re.compile(r"(?:^|/)[A-Z][A-Z0-9_]*(?:/|\.|$)")

KNOWN = {
    ("tests/test_benchmarks.py", "benchmarks/results/x.json"): (
        "test data: a parser default the test makes up, never written"
    ),
    ("docs/conf.py", "notebooks/.ipynb_checkpoints"): (
        "a Sphinx exclude pattern: the folder Jupyter makes beside a notebook it opens"
    ),
}
"""``(file, path)`` -> why the path named there need not exist."""


def paths_named(text: str) -> list[tuple[int, str]]:
    """``(line, path)`` for every path the text names (see the module docstring)."""
    return [
        (text.count("\n", 0, m.start()) + 1, m.group(1))
        for m in PATH.finditer(text)
        if not PLACEHOLDER.search(m.group(1))
    ]


def exists(path: str) -> bool:
    target = ROOT / path.rstrip("/")
    return target.exists() or any(
        target.with_name(target.name + s).is_file() for s in SPHINX_SUFFIXES
    )


def _texts() -> list[str]:
    listed = subprocess.run(
        ["git", "ls-files", "README.md", "itd_pin", "tests", "benchmarks", "docs", "src"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    here = str(Path(__file__).resolve().relative_to(ROOT))  # its KNOWN names them
    return [f for f in listed if Path(f).suffix in SUFFIXES and f != here and (ROOT / f).is_file()]


def _missing(named: list | None = None) -> dict[tuple[str, str], list[int]]:
    found: dict[tuple[str, str], list[int]] = {}
    for name in _texts():
        for line, path in paths_named((ROOT / name).read_text(encoding="utf-8")):
            if named is not None:
                named.append(path)
            if not exists(path):
                found.setdefault((name, path), []).append(line)
    return found


def test_every_path_named_exists():
    named: list[str] = []
    missing = _missing(named)
    assert len(named) >= 200  # the reader finds the paths the text names (296 today)
    missing = {key: lines for key, lines in missing.items() if key not in KNOWN}
    assert not missing, "paths that do not exist: " + "; ".join(
        f"{name}:{lines[0]} names {path}" for (name, path), lines in sorted(missing.items())
    )


def test_the_known_exceptions_still_apply():
    """An exception goes once its path is fixed (or exists): the list cannot go stale."""
    missing = _missing()
    fixed = [key for key in KNOWN if key not in missing]
    assert not fixed, f"fixed (strike them from KNOWN in tests/test_paths.py): {fixed}"


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("see ``tests/test_plant.py``.", ["tests/test_plant.py"]),
        ("(src/itd2/closed_form.cpp), docs/.", ["src/itd2/closed_form.cpp", "docs/"]),
        ("`tests/cli/test_<command>.py` and docs/*.md", []),
        ("docs/fidelity/NAME/results.json", []),
        ("my_tests/a.py, ../docs/b.md, x/itd_pin/c.py", []),
        ("line one\nnotebooks/tour", ["notebooks/tour"]),
    ],
)
def test_what_counts_as_a_path(text, named):
    assert [path for _, path in paths_named(text)] == named


def test_a_moved_file_is_caught():
    assert exists("tests/test_paths.py") and exists("notebooks/tour") and exists("docs/")
    assert not exists("tests/test_plant.py") and not exists("src/closed_form.cpp")
