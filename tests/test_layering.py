"""The layering (docs/LOOPS.md): the generic closed-chain core imports nothing of the ITD II.

Every generic module's imports are read with ``ast`` (module level and inside functions,
``import x`` and ``from x import y``, relative imports resolved), so a lazy import
inside a function counts like any other; and importing every generic module at once (in
a fresh interpreter) loads no module of the ITD layer, so nothing reaches it indirectly.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "itd_pin"

ROBOT_PACKAGE = "itd_pin.robots"
"""The robot-specific layer: ``itd_pin/robots/`` (the ITD II's parameters, URDF generator,
closed forms, its ``Robot`` and its plug-ins into the generic stack)."""

ITD_LAYER = {
    ROBOT_PACKAGE + "." + ".".join(f.relative_to(PACKAGE / "robots").with_suffix("").parts)
    for f in (PACKAGE / "robots").rglob("*.py")
    if f.name != "__init__.py"
} | {ROBOT_PACKAGE, ROBOT_PACKAGE + ".itd2"}
"""Every module of the robot layer (and its packages)."""

TOP_LAYER = ("itd_pin.experiments", "itd_pin.analysis", "itd_pin.identification",
             "itd_pin.cli", "itd_pin.plots", "itd_pin.summary")  # fmt: skip
"""Experiments and presentation: neither the core nor the robot layer imports them."""


GENERIC = (
    "itd_pin/model/",
    "itd_pin/simulation/",
    "itd_pin/description/chain_mjcf.py",
    "itd_pin/description/examples.py",
    "itd_pin/description/urdf_writer.py",
    "itd_pin/viz.py",
    "itd_pin/chain_summary.py",
    "itd_pin/control/",
    "itd_pin/estimation/",
    "itd_pin/dynamics/closed_loop.py",
    "itd_pin/state.py",
    "itd_pin/motion.py",
    "itd_pin/compiled.py",
    "itd_pin/exceptions.py",
    "itd_pin/_validation.py",
    "itd_pin/_io.py",
    "itd_pin/_provenance.py",
)
"""The generic core: the closed chain, its plant (Pinocchio and MuJoCo), controller, loop,
estimator, the MJCF export and the viewer."""


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path) -> set[str]:
    """Every module ``path`` imports, anywhere in it (``from a import b`` gives ``a`` and
    ``a.b``: ``b`` may be a submodule)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = _module_name(path).rsplit(".", 1)[0] if path.name != "__init__.py" else None
    package = package or _module_name(path)
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            out.add(base)
            out.update(f"{base}.{alias.name}" for alias in node.names)
    return out


def _generic_files() -> list[Path]:
    files = []
    for entry in GENERIC:
        target = PACKAGE.parent / entry
        files.extend(sorted(target.rglob("*.py")) if entry.endswith("/") else [target])
    return files


def test_the_generic_list_names_existing_files():
    files = _generic_files()
    assert all(f.is_file() for f in files), [str(f) for f in files if not f.is_file()]
    assert len(files) >= 20


@pytest.mark.parametrize("path", _generic_files(), ids=lambda p: str(p.relative_to(PACKAGE.parent)))
def test_generic_module_imports_nothing_of_the_itd(path):
    found = imports(path)
    bad = sorted(n for n in found if n in ITD_LAYER or n.startswith(ROBOT_PACKAGE + "."))
    assert not bad, f"{path.relative_to(PACKAGE.parent)} imports the ITD layer: {bad}"
    up = _top_imports(path)
    assert not up, f"{path.relative_to(PACKAGE.parent)} imports the top layer: {up}"


def test_importing_the_generic_core_loads_nothing_of_the_itd():
    """Indirect imports too: a generic module importing another generic module that
    imports the ITD layer at module level would load it here."""
    names = [_module_name(f) for f in _generic_files()]
    code = (
        "import importlib, sys\n"
        f"for name in {names!r}:\n"
        "    importlib.import_module(name)\n"
        f"print(sorted(set(sys.modules) & set({sorted(ITD_LAYER)!r})))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]", out.stdout


def test_the_import_reader_sees_lazy_and_relative_imports(tmp_path):
    """The reader catches what the test forbids (an import in a function, ``from .. import``)."""
    pkg = tmp_path / "itd_pin" / "simulation"
    pkg.mkdir(parents=True)
    mod = pkg / "bad.py"
    mod.write_text(
        "def f():\n    from itd_pin.robots.itd2.robot import Robot\n    return Robot\n"
        "from ..robots.itd2 import params\nimport itd_pin.robots.itd2.inverse as inv\n"
    )
    global PACKAGE
    saved, PACKAGE = PACKAGE, tmp_path / "itd_pin"
    try:
        found = imports(mod)
    finally:
        PACKAGE = saved
    assert {
        "itd_pin.robots.itd2.robot",
        "itd_pin.robots.itd2.params",
        "itd_pin.robots.itd2.inverse",
    } <= found


def test_the_robot_layer_is_the_robots_package():
    """The tree shows the layering: the ITD II's modules all live in ``itd_pin/robots/itd2``
    (none left beside the core)."""
    names = {n.rsplit(".", 1)[-1] for n in ITD_LAYER}
    assert {"robot", "models", "params", "urdf", "kinematics", "dynamics", "inverse"} <= names
    stale = (
        "robot.py",
        "itd_models.py",
        "description/params.py",
        "description/urdf.py",
        "kinematics/closed_form.py",
        "dynamics/closed_form.py",
        "dynamics/inverse.py",
    )
    for name in stale:
        assert not (PACKAGE / name).exists(), name


def _top_imports(path: Path) -> list[str]:
    return sorted(
        n for n in imports(path) if any(n == t or n.startswith(t + ".") for t in TOP_LAYER)
    )


@pytest.mark.parametrize(
    "path",
    sorted((PACKAGE / "robots").rglob("*.py")),
    ids=lambda p: str(p.relative_to(PACKAGE.parent)),
)
def test_the_robot_layer_imports_nothing_from_the_top(path):
    """No import runs back up from the ITD II to the experiments and presentation."""
    bad = _top_imports(path)
    assert not bad, f"{path.relative_to(PACKAGE.parent)} imports the top layer: {bad}"
