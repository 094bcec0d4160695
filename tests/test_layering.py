"""The layering (docs/LOOPS.md): the generic closed-chain core imports nothing of the ITD II,
and the package's import graph has no cycle.

Every module's imports are read with ``ast`` (module level and inside functions,
``import x`` and ``from x import y``, relative imports resolved), so a lazy import
inside a function counts like any other; and importing every generic module at once (in
a fresh interpreter) loads no module of the ITD layer, so nothing reaches it indirectly.
The whole package's graph (an edge per import of a package module, ``from a import b``
pointing at ``a.b`` when that is a module, else at ``a``) is searched for strongly
connected components (Tarjan): a cycle hidden behind a function-level import is still a
cycle.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import sysconfig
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

TOP_LAYER = ("itd_pin.experiments", "itd_pin.cli", "itd_pin.plots", "itd_pin.summary")
"""Experiments and presentation: neither the core nor the robot layer imports them."""


GENERIC = (
    "itd_pin/model/",
    "itd_pin/simulation/",
    "itd_pin/description/chain_mjcf.py",
    "itd_pin/description/examples/",
    "itd_pin/description/urdf_writer.py",
    "itd_pin/viz.py",
    "itd_pin/chain_summary.py",
    "itd_pin/control/",
    "itd_pin/estimation/",
    "itd_pin/identification/",
    "itd_pin/analysis/",
    "itd_pin/dynamics/closed_loop.py",
    "itd_pin/state.py",
    "itd_pin/motion/",
    "itd_pin/compiled.py",
    "itd_pin/exceptions.py",
    "itd_pin/_validation.py",
    "itd_pin/_io.py",
    "itd_pin/_provenance.py",
    "itd_pin/registry.py",
)
"""The generic core: the closed chain, its plant (Pinocchio and MuJoCo), controller, loop,
estimator, identification (the robot layer registers its hooks), the loop's linearisation
(its robot a protocol), the robot registry, the MJCF export and the viewer."""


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


@pytest.mark.slow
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


def _package_modules(package: Path) -> dict[str, Path]:
    """Module name -> file for every ``.py`` under ``package`` (and the names of its
    compiled extensions, ``_core.cpython-*.so`` as ``itd_pin._core``, mapped to ``None``:
    in the tree, or where an editable install keeps them, the interpreter's site-packages)."""

    def name(path: Path, root: Path) -> str:
        parts = list(path.relative_to(root).parts)
        parts[-1] = parts[-1].split(".", 1)[0]
        if parts[-1] == "__init__":
            parts.pop()
        return ".".join(parts)

    installed = Path(sysconfig.get_paths()["platlib"]) / package.name
    modules: dict[str, Path | None] = {
        name(f, where.parent): None for where in (package, installed) for f in where.rglob("*.so")
    }
    modules.update(dict.fromkeys(_declared_extensions(package.parent / "CMakeLists.txt")))
    modules.update({name(f, package.parent): f for f in package.rglob("*.py")})
    return modules


def _declared_extensions(cmake: Path) -> list[str]:
    """The extension modules CMakeLists.txt builds (``itd_pin_module(_kernels
    itd_pin/robots/itd2)`` is ``itd_pin.robots.itd2._kernels``): modules whether built
    here or not (an unbuilt one would otherwise read as a name of its package)."""
    if not cmake.is_file():
        return []
    found = re.findall(r"^\s*itd_pin_module\((\w+)\s+([\w/]+)\)", cmake.read_text(), re.M)
    return [f"{dest.replace('/', '.')}.{target}" for target, dest in found]


def import_graph(package: Path = PACKAGE) -> dict[str, dict[str, int]]:
    """``{module: {imported package module: line}}`` over every module of ``package``.

    ``from a import b`` is an edge to ``a.b`` when that is a module (or a compiled
    extension), else to ``a`` (``b`` is a name defined there); ``import a.b.c`` is an
    edge to ``a.b.c``. The parent packages that Python imports on the way are not
    edges (else every package ``__init__`` that re-exports would close a cycle).
    """
    modules = _package_modules(package)
    graph: dict[str, dict[str, int]] = {}
    for module, path in modules.items():
        if path is None:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        anchor = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        targets: dict[str, int] = {}
        for node in ast.walk(tree):
            found = []
            if isinstance(node, ast.Import):
                found = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = anchor.split(".")
                    parts = parts[: len(parts) - (node.level - 1)]
                    base = ".".join([*parts, base] if base else parts)
                found = [
                    f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                    for alias in node.names
                ]
            for name in found:
                while name and name not in modules:  # ``import a.b`` of a name: ``a``
                    name = name.rpartition(".")[0]
                if name and name != module and modules.get(name) is not None:
                    targets.setdefault(name, node.lineno)
        graph[module] = targets
    return graph


def cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative),
    each sorted, the list sorted: every import cycle lies within one of them."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, edges = work[-1]
            for nxt in edges:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph.get(nxt, ())))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return sorted(found)


def _describe(graph, component) -> str:
    members = set(component)
    return "; ".join(
        f"{a} -> {b} (line {line})"
        for a in component
        for b, line in sorted(graph[a].items())
        if b in members
    )


def test_the_package_has_no_import_cycle():
    """No two modules import each other, directly or through others, anywhere in them
    (a function-level import that hides a cycle from the interpreter still counts)."""
    graph = import_graph()
    assert len(graph) >= 60
    found = cycles(graph)
    assert not found, "import cycles: " + " | ".join(_describe(graph, c) for c in found)


def test_the_cycle_finder_sees_a_planted_cycle(tmp_path):
    """A cycle through a function-level, relative import and a three-module ring are
    found; a diamond and an import of a name from a package are not cycles."""
    pkg = tmp_path / "itd_pin"
    (pkg / "core").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from itd_pin.core.a import A\n")
    (pkg / "core" / "__init__.py").write_text("")
    (pkg / "core" / "a.py").write_text("from itd_pin.core import b\nA = 1\n")
    (pkg / "core" / "b.py").write_text("def f():\n    from .a import A\n    return A\n")
    (pkg / "core" / "d.py").write_text("import itd_pin.core.e\nfrom itd_pin.core import a, b\n")
    (pkg / "core" / "e.py").write_text("from itd_pin.core.f import g\n")
    (pkg / "core" / "f.py").write_text("def g():\n    from itd_pin.core.d import x\n")
    (pkg / "top.py").write_text("from itd_pin.core import a\nfrom itd_pin.core.d import x\n")
    graph = import_graph(pkg)
    assert graph["itd_pin.core.b"] == {"itd_pin.core.a": 2}
    assert cycles(graph) == [
        ["itd_pin.core.a", "itd_pin.core.b"],
        ["itd_pin.core.d", "itd_pin.core.e", "itd_pin.core.f"],
    ]
    (pkg / "core" / "b.py").write_text("X = 2\n")
    (pkg / "core" / "f.py").write_text("def g():\n    from itd_pin import core\n")
    assert cycles(import_graph(pkg)) == []
