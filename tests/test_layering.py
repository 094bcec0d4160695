"""The layering (docs/LOOPS.md): every module of the package sits in one of four layers,
no import runs up the order, and the package's import graph has no cycle.

The layers, by rule (:func:`layer`), so that no module escapes:

* ``face`` — the package root ``itd_pin/__init__.py``: the public face, which imports
  lazily (PEP 562) from every layer below it;
* ``top`` — experiments and presentation: ``experiments/``, ``cli/``, ``plots.py``,
  ``summary.py``;
* ``robot`` — ``itd_pin/robots/`` (the ITD II, its plug-ins into the generic stack);
* ``core`` — every other module, whatever its name (``model/``, ``dynamics/``,
  ``simulation/``, ``control/``, ``estimation/``, ``description/``, ``motion/``,
  ``analysis/`` and ``identification/`` — the robot layer hands them its hooks, so they
  sit below it —, ``state.py``, ``compiled/``, ``viz.py``, ``registry.py``, the private
  helpers, and any module added later).

Every module's imports are read with ``ast`` (module level, inside functions and under
``if TYPE_CHECKING:``; ``import x`` and ``from x import y``; relative imports resolved),
and a lazy import written as a string (a ``_LAZY`` map's ``"itd_pin.x.y"``, an
``importlib.import_module("itd_pin.x")``: any string constant that is not a docstring and
names a module below the root) is an edge like any other. A name taken from a package
with a ``_LAZY`` map (``from itd_pin import Robot``) is an edge to the module defining it;
the face's ``__version__`` reads the package metadata and is no edge.

Which edges count for what:

* the layer order counts every edge, ``if TYPE_CHECKING:`` ones included: a type-only
  import upward is still a layering breach (the core must not name the robot's types);
* the cycle search counts the edges that run (module level, in functions, lazy strings),
  not the ``if TYPE_CHECKING:`` ones: those create no import cycle, and within a layer a
  module may name the type of a module that imports it (``robots/itd2/inverse.py``
  annotating ``robot: Robot``). Across layers such a cycle needs an upward edge, which
  the layer order refuses.

The whole graph (an edge per import of a package module, ``from a import b`` pointing at
``a.b`` when that is a module, else at ``a``) is searched for strongly connected
components (Tarjan): a cycle hidden behind a function-level import is still a cycle.

Within the core, the folders (and top-level modules) run in one direction too, the data's
(:data:`CORE_ORDER`, bottom up; every edge counted, ``if TYPE_CHECKING:`` ones included,
as for the layer order), so that the folder graph has no circle either:

1. the foundations: ``exceptions``, the private helpers (``_validation``, ``_registry``,
   ``_io``, ``_provenance``, ``_meshcat_server``), ``state`` (body states);
2. ``numerics`` — what the compiled core and the Python reference share (the closed
   chain's force system and its solution ``ClosedLoopForces``, the plant's Runge–Kutta
   tableaux), NumPy only; ``description`` — parameters to URDF, the example robots;
   ``motion`` — hand motions and tool paths;
3. ``compiled`` — the compiled closed-chain core, on Pinocchio objects alone (it names no
   type of ``model``: a model with closures is a protocol to it);
4. ``model`` — loaders, closures and ``ClosedChain`` (its inverse dynamics run on the
   compiled core; its MJCF export, ``chain_mjcf``, sits with it);
5. ``dynamics`` — closed-loop inverse dynamics on any closed-loop model, either backend
   (it reads the model's loader and closures);
6. ``control`` — the controller, its feed-forward models and the sensors (the base
   sensings' registry with its own members);
7. ``estimation`` — the base-state filter, which reads the sensors; it registers its
   ``estimator`` sensing itself, from above them (``estimation/sensing.py``, the
   registry's entry point with every member);
8. ``simulation`` — the plants and the closed loop;
9. what composes them: ``chain_summary``, ``registry`` (the robots by name),
   ``analysis``, ``identification``, ``viz``.

A module that two folders both need goes below both (``ClosedLoopForces`` and the
tableaux into ``numerics``, ``chain_mjcf`` into ``model``), and an old import path is kept
only where its re-export runs downward (``dynamics/forces.py``, ``simulation/integrators.py``
re-export ``numerics``; ``description/chain_mjcf.py`` could not be kept: description below
model is the order itself).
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

FACE = "itd_pin"
"""The public face: the package root."""

ROBOT_PACKAGE = "itd_pin.robots"
"""The robot-specific layer: ``itd_pin/robots/`` (the ITD II's parameters, URDF generator,
closed forms, its ``Robot`` and its plug-ins into the generic stack)."""

TOP_LAYER = (
    "itd_pin.experiments",
    "itd_pin.design",
    "itd_pin.cli",
    "itd_pin.plots",
    "itd_pin.summary",
)
"""Experiments and presentation: neither the core nor the robot layer imports them."""

LAYERS = ("core", "robot", "top", "face")
"""The layers from the bottom up: a module imports only from its own layer or below."""


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def layer(module: str) -> str:
    """The layer of a module of the package, by its name alone (see the module docstring).

    Raises:
        ValueError: ``module`` is not a module of ``itd_pin``.
    """
    if module == FACE:
        return "face"
    if not module.startswith(FACE + "."):
        raise ValueError(f"{module!r} is not a module of {FACE}: no layer")
    if _within(module, ROBOT_PACKAGE):
        return "robot"
    if any(_within(module, top) for top in TOP_LAYER):
        return "top"
    return "core"


ITD_LAYER = {
    ROBOT_PACKAGE + "." + ".".join(f.relative_to(PACKAGE / "robots").with_suffix("").parts)
    for f in (PACKAGE / "robots").rglob("*.py")
    if f.name != "__init__.py"
} | {ROBOT_PACKAGE, ROBOT_PACKAGE + ".itd2"}
"""Every module of the robot layer (and its packages)."""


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


def _package_files() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _core_files() -> list[Path]:
    return [f for f in _package_files() if layer(_module_name(f)) == "core"]


def test_every_module_has_a_layer():
    """The rule places every module: each ``.py`` file lies in a package (every folder
    down to it has an ``__init__.py``, so it has a dotted name), and :func:`layer` places
    that name; the rule refuses a name outside the package."""
    files = _package_files()
    unplaced = [
        str(f.relative_to(PACKAGE.parent))
        for f in files
        if not all(
            (d / "__init__.py").is_file()
            for d in [f.parent, *f.parent.parents][: len(f.relative_to(PACKAGE).parts)]
        )
    ]
    assert not unplaced, f"modules in a folder without __init__.py (no layer): {unplaced}"
    placed = {_module_name(f): layer(_module_name(f)) for f in files}
    assert set(placed.values()) == set(LAYERS)
    assert placed["itd_pin"] == "face"
    for name in ("itd_pin.dynamics.forces", "itd_pin._meshcat_server", "itd_pin.description"):
        assert placed[name] == "core", name
    assert placed["itd_pin.robots.itd2.robot"] == "robot"
    assert placed["itd_pin.experiments.paper"] == placed["itd_pin.cli.simulate"] == "top"
    assert len([n for n, where in placed.items() if where == "core"]) >= 80
    with pytest.raises(ValueError, match="no layer"):
        layer("itd_pinx.model")


@pytest.mark.parametrize("path", _core_files(), ids=lambda p: str(p.relative_to(PACKAGE.parent)))
def test_core_module_imports_nothing_of_the_itd(path):
    found = imports(path)
    bad = sorted(n for n in found if n in ITD_LAYER or n.startswith(ROBOT_PACKAGE + "."))
    assert not bad, f"{path.relative_to(PACKAGE.parent)} imports the ITD layer: {bad}"
    up = _top_imports(path)
    assert not up, f"{path.relative_to(PACKAGE.parent)} imports the top layer: {up}"


@pytest.mark.slow
def test_importing_the_generic_core_loads_nothing_of_the_itd():
    """Indirect imports too: a generic module importing another generic module that
    imports the ITD layer at module level would load it here."""
    names = [_module_name(f) for f in _core_files()]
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


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _walk(tree: ast.AST):
    """``(node, type_only)`` for every node: ``type_only`` inside an ``if TYPE_CHECKING:``
    body (not its ``else``)."""
    todo = [(tree, False)]
    while todo:
        node, type_only = todo.pop()
        yield node, type_only
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            todo += [(c, True) for c in node.body]
            todo += [(c, type_only) for c in node.orelse]
        else:
            todo += [(c, type_only) for c in ast.iter_child_nodes(node)]


def _lazy_map(path: Path | None) -> dict[str, str]:
    """A package's ``_LAZY = {"Name": "itd_pin.module", ...}`` (PEP 562), if it has one."""
    if path is None or path.name != "__init__.py":
        return {}
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if (
            isinstance(node, ast.Assign)
            and any(isinstance(t, ast.Name) and t.id == "_LAZY" for t in node.targets)
            and isinstance(node.value, ast.Dict)
        ):
            return {
                k.value: v.value
                for k, v in zip(node.value.keys, node.value.values, strict=True)
                if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)
            }
    return {}


def _edges(module: str, path: Path, modules: dict) -> dict[str, tuple[int, bool]]:
    """``{imported package module: (line, type_only)}`` of one module (an edge found both
    under ``if TYPE_CHECKING:`` and elsewhere runs: not type only)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    anchor = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    docstrings = {
        id(node.value)
        for node, _ in _walk(tree)
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
    }
    attributes: dict[str, set[str]] = {}
    for node, _ in _walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            attributes.setdefault(node.value.id, set()).add(node.attr)

    def resolve(base: str, name: str) -> str | None:
        """What ``from base import name`` (or ``base.name``) reaches."""
        if f"{base}.{name}" in modules:
            return f"{base}.{name}"
        lazy = _lazy_map(modules.get(base))
        if name in lazy:
            return lazy[name]
        if base == FACE and name == "__version__":
            return None  # read from the package metadata: imports nothing
        return base

    targets: dict[str, tuple[int, bool]] = {}
    for node, type_only in _walk(tree):
        found: list[str | None] = []
        if isinstance(node, ast.Import):
            for alias in node.names:
                used = (
                    attributes.get(alias.asname or alias.name, set())
                    if (alias.asname or "." not in alias.name)
                    else set()
                )
                lazy = _lazy_map(modules.get(alias.name))
                if lazy and used:
                    found += [resolve(alias.name, attr) for attr in sorted(used)]
                else:
                    found.append(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = anchor.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, base] if base else parts)
            found = [resolve(base, alias.name) for alias in node.names]
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and id(node) not in docstrings
            and node.value in modules
            and "." in node.value  # a module's dotted name, not the word itd_pin
        ):
            found = [node.value]  # a lazy import by name
        for name in found:
            while name and name not in modules:  # ``import a.b`` of a name: ``a``
                name = name.rpartition(".")[0]
            if name and name != module and modules.get(name) is not None:
                line, was_type_only = targets.get(name, (node.lineno, True))
                targets[name] = (min(line, node.lineno), was_type_only and type_only)
    return targets


def import_graph(package: Path = PACKAGE, type_checking: bool = False) -> dict[str, dict[str, int]]:
    """``{module: {imported package module: line}}`` over every module of ``package``.

    ``from a import b`` is an edge to ``a.b`` when that is a module (or a compiled
    extension), else to the module ``a``'s ``_LAZY`` map names for ``b``, else to ``a``
    (``b`` is a name defined there); ``import a.b.c`` is an edge to ``a.b.c``; a string
    naming a module is an edge to it. The parent packages that Python imports on the way
    are not edges (else every package ``__init__`` that re-exports would close a cycle).
    The edges under ``if TYPE_CHECKING:`` are in the graph only with ``type_checking``.
    """
    modules = _package_modules(package)
    return {
        module: {
            name: line
            for name, (line, type_only) in _edges(module, path, modules).items()
            if type_checking or not type_only
        }
        for module, path in modules.items()
        if path is not None
    }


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


def upward(graph: dict[str, dict[str, int]]) -> list[str]:
    """Every edge that runs up the layers (``a -> b (line)``, ``a`` below ``b``)."""
    rank = {name: LAYERS.index(name) for name in LAYERS}
    return [
        f"{a} ({layer(a)}) -> {b} ({layer(b)}) (line {line})"
        for a in sorted(graph)
        for b, line in sorted(graph[a].items())
        if rank[layer(b)] > rank[layer(a)]
    ]


def test_no_import_runs_up_the_layers():
    """Core < robot < top < face, every edge counted (in functions, lazy by name, under
    ``if TYPE_CHECKING:``): nothing imports the face, the top layer takes the ITD's
    ``Robot`` from the module that defines it (the face's shortcut resolved)."""
    graph = import_graph(type_checking=True)
    assert not upward(graph), "imports up the layers: " + " | ".join(upward(graph))
    assert not [a for a, targets in graph.items() if FACE in targets]
    assert "itd_pin.robots.itd2.robot" in graph["itd_pin.experiments.identification"]
    assert "itd_pin.simulation.loop" in graph[FACE]  # its _LAZY map, read


def test_the_layer_rules_see_planted_breaches(tmp_path):
    """A module in no listed place is core; a type-only import upward is a breach; a
    type-only cycle within a layer is not an import cycle (a running one is); a lazy map,
    a name taken through it and ``__version__`` resolve as documented."""
    pkg = tmp_path / "itd_pin"
    for folder in ("", "robots", "experiments"):
        (pkg / folder).mkdir(parents=True, exist_ok=True)
        (pkg / folder / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text('_LAZY = {"Robot": "itd_pin.robots.r"}\n')
    (pkg / "new_module.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from itd_pin.robots.r import R\n"
    )
    (pkg / "robots" / "r.py").write_text("from itd_pin.robots import s\n")
    (pkg / "robots" / "s.py").write_text(
        "import typing\nif typing.TYPE_CHECKING:\n    from itd_pin.robots.r import R\n"
    )
    (pkg / "experiments" / "e.py").write_text(
        "import itd_pin\nfrom itd_pin import Robot\nV = itd_pin.__version__\n"
    )
    (pkg / "_lazy.py").write_text('"""itd_pin.experiments.e"""\nM = {"x": "itd_pin.new_module"}\n')
    graph = import_graph(pkg, type_checking=True)
    assert upward(graph) == ["itd_pin.new_module (core) -> itd_pin.robots.r (robot) (line 3)"]
    assert graph["itd_pin.experiments.e"] == {"itd_pin.robots.r": 2}
    assert graph["itd_pin._lazy"] == {"itd_pin.new_module": 2}  # the docstring is no edge
    assert graph[FACE] == {"itd_pin.robots.r": 1}
    assert cycles(graph) == [["itd_pin.robots.r", "itd_pin.robots.s"]]
    assert cycles(import_graph(pkg)) == []
    (pkg / "robots" / "s.py").write_text("def f():\n    from itd_pin.robots.r import R\n")
    assert cycles(import_graph(pkg)) == [["itd_pin.robots.r", "itd_pin.robots.s"]]


CORE_ORDER = (
    "exceptions",
    "_validation",
    "_registry",
    "_io",
    "_provenance",
    "_meshcat_server",
    "state",
    "numerics",
    "description",
    "motion",
    "compiled",
    "model",
    "dynamics",
    "control",
    "estimation",
    "simulation",
    "chain_summary",
    "registry",
    "analysis",
    "identification",
    "viz",
)
"""The core's folders and top-level modules, bottom up (the module docstring says why): each
imports only those before it. A new one is placed here, where its imports put it."""


def _folder(module: str) -> str:
    """``itd_pin.model.chain`` is ``model``, ``itd_pin.state`` is ``state``, the root is
    ``itd_pin``."""
    return module.split(".")[1] if "." in module else module


def folder_graph(graph: dict[str, dict[str, int]]) -> dict[str, set[str]]:
    """The import graph between the package's top-level folders and modules
    (``itd_pin.model.chain`` is ``model``, ``itd_pin.state`` is ``state``)."""
    folders: dict[str, set[str]] = {}
    for a, targets in graph.items():
        folders.setdefault(_folder(a), set()).update(
            _folder(b) for b in targets if _folder(b) != _folder(a)
        )
    return folders


def folder_cycles(graph: dict[str, dict[str, int]]) -> list[str]:
    """Every folder-level circle of ``graph`` (a strongly connected component of the folder
    graph), each with the module edges between its folders that close it."""
    folders = folder_graph(graph)
    found = []
    for component in cycles({a: dict.fromkeys(b, 0) for a, b in folders.items()}):
        members = set(component)
        edges = [
            f"{a} -> {b} (line {line})"
            for a in sorted(graph)
            for b, line in sorted(graph[a].items())
            if _folder(a) in members and _folder(b) in members and _folder(a) != _folder(b)
        ]
        found.append(f"{' <-> '.join(component)}: {'; '.join(edges)}")
    return found


def test_the_folders_form_no_circle():
    """No two folders of the package import each other, directly or through others (every
    edge counted, as for the layer order: a type-only import still ties two folders), so
    that the tree reads bottom up; a module both need goes below both."""
    graph = import_graph(type_checking=True)
    assert len(folder_graph(graph)) >= 25
    found = folder_cycles(graph)
    assert not found, "folder circles: " + " | ".join(found)


def against_order(graph: dict[str, dict[str, int]], order: tuple[str, ...]) -> list[str]:
    """Every edge between two folders of ``order`` that runs to one placed after its own."""
    rank = {name: i for i, name in enumerate(order)}
    return [
        f"{a} -> {b} (line {line})"
        for a in sorted(graph)
        for b, line in sorted(graph[a].items())
        if _folder(a) in rank and _folder(b) in rank and rank[_folder(b)] > rank[_folder(a)]
    ]


def test_the_core_folders_run_in_order():
    """Every folder and top-level module of the core is placed in :data:`CORE_ORDER`, and
    each imports only those placed before it (the docstring's order, the data's)."""
    graph = import_graph(type_checking=True)
    core = {_folder(m) for m in graph if layer(m) == "core"}
    assert not core - set(CORE_ORDER), f"place in CORE_ORDER: {sorted(core - set(CORE_ORDER))}"
    assert not set(CORE_ORDER) - core, f"gone (strike them): {sorted(set(CORE_ORDER) - core)}"
    up = against_order(graph, CORE_ORDER)
    assert not up, "imports against CORE_ORDER (move a module below both): " + " | ".join(up)


def test_the_folder_rules_see_a_planted_circle(tmp_path):
    """Two folders that import each other through different modules (no module cycle: a
    function-level import one way, a type-only one the other) are a folder circle; a
    diamond of folders is not; an import against an order is found, and only that one."""
    pkg = tmp_path / "itd_pin"
    for folder in ("", "low", "high", "side"):
        (pkg / folder).mkdir(parents=True, exist_ok=True)
        (pkg / folder / "__init__.py").write_text("")
    (pkg / "low" / "a.py").write_text("X = 1\n")
    (pkg / "low" / "b.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from itd_pin.high.c import C\n"
    )
    (pkg / "high" / "c.py").write_text("def f():\n    from itd_pin.low.a import X\n\nC = 1\n")
    (pkg / "side" / "d.py").write_text("from itd_pin.low import a\nfrom itd_pin.high import c\n")
    graph = import_graph(pkg, type_checking=True)
    assert cycles(graph) == []  # no module cycle
    assert folder_graph(graph) == {"itd_pin": set(), "low": {"high"}, "high": {"low"},
                                   "side": {"low", "high"}}  # fmt: skip
    assert folder_cycles(graph) == [
        "high <-> low: itd_pin.high.c -> itd_pin.low.a (line 2); "
        "itd_pin.low.b -> itd_pin.high.c (line 3)"
    ]
    assert against_order(graph, ("low", "high", "side")) == [
        "itd_pin.low.b -> itd_pin.high.c (line 3)"
    ]
    (pkg / "low" / "b.py").write_text("from itd_pin.low.a import X\n")
    graph = import_graph(pkg, type_checking=True)
    assert folder_cycles(graph) == []  # a diamond
    assert against_order(graph, ("low", "high", "side")) == []
