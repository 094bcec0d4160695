"""Every public function's parameters and return are annotated, package-wide (the API
reference shows the types: ``autodoc_typehints = "signature"``; issue 22).

Each public module of ``itd_pin`` (no ``_`` in its dotted name) is read with ``ast``: its
public functions (listed in ``__all__`` where the module has one, else not ``_``-named) and
its public classes' public methods (``__init__``, properties, class and static methods
included), also under a module-level ``if``/``try``. Every parameter but ``self``/``cls``,
``*args`` and ``**kwargs`` included, and every return (``-> None`` too) must carry an
annotation. Reading the source, not ``inspect``, leaves out what Python generates: a
dataclass's ``__init__`` (its fields are annotated) and typing's ``__init__`` of a Protocol.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "itd_pin"


def _public_files() -> list[str]:
    """The package's public modules, as paths relative to the repository root."""
    files = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if not any(p.startswith("_") for p in parts if p != "__init__"):
            files.append(path.relative_to(PACKAGE.parent).as_posix())
    return files


def _top(body: list[ast.stmt]):
    """The statements of a module or class body, those under an ``if`` or ``try`` too."""
    for node in body:
        if isinstance(node, ast.If):
            yield from _top(node.body)
            yield from _top(node.orelse)
        elif isinstance(node, ast.Try):
            for block in (node.body, *(h.body for h in node.handlers), node.orelse):
                yield from _top(block)
        else:
            yield node


def _public_names(tree: ast.Module) -> set[str] | None:
    """The module's ``__all__`` (a literal list or tuple of names), or None without one."""
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return set(ast.literal_eval(node.value))
    return None


def _callables(tree: ast.Module):
    """``(qualified name, definition)`` of the module's public functions and its public
    classes' public methods (``__init__`` included)."""
    listed = _public_names(tree)

    def public(name: str) -> bool:
        return name in listed if listed is not None else not name.startswith("_")

    functions = (ast.FunctionDef, ast.AsyncFunctionDef)
    for node in _top(tree.body):
        if isinstance(node, functions) and public(node.name):
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and public(node.name):
            for method in _top(node.body):
                if isinstance(method, functions) and (
                    not method.name.startswith("_") or method.name == "__init__"
                ):
                    yield f"{node.name}.{method.name}", method


def unannotated(source: str) -> list[str]:
    """``name(parameter)`` for each public parameter without an annotation and ``name ->``
    for each public function or method without a return annotation, in ``source``."""
    bare = []
    for qual, func in _callables(ast.parse(source)):
        a = func.args
        params = [*a.posonlyargs, *a.args, *a.kwonlyargs, a.vararg, a.kwarg]
        bare += [
            f"{qual}({p.arg})"
            for p in params
            if p is not None and p.arg not in ("self", "cls") and p.annotation is None
        ]
        if func.returns is None:
            bare.append(f"{qual} ->")
    return bare


@pytest.mark.parametrize("path", _public_files())
def test_every_public_parameter_and_return_is_annotated(path):
    bare = unannotated((PACKAGE.parent / path).read_text(encoding="utf-8"))
    assert not bare, f"{path}: unannotated {bare}"


def test_the_files_walked_are_the_public_modules():
    """The parametrised test above runs over the package's public modules (a wrong
    ``PACKAGE`` would leave it an empty, skipped set): private ones are left out."""
    files = _public_files()
    assert {"itd_pin/__init__.py", "itd_pin/state.py", "itd_pin/simulation/engine.py"} <= set(files)
    assert not any("/_" in f.replace("/__init__.py", "") for f in files)


def test_the_walk_finds_what_is_bare():
    """The walk sees a bare parameter, ``*args``/``**kwargs``, a missing return, a method,
    a property, ``__init__``, a function under ``if``; it skips private names and names
    outside ``__all__``."""
    source = """
__all__ = ["f", "C", "g"]
def f(a: int, b, *args, **kw) -> None: ...
def hidden(a): ...
def _private(a): ...
class C:
    def __init__(self, x: int): ...
    @property
    def p(self): ...
    @classmethod
    def make(cls, y) -> C: ...
    def _inner(self, z): ...
if True:
    def g(c: int): ...
"""
    assert unannotated(source) == [
        "f(b)",
        "f(args)",
        "f(kw)",
        "C.__init__ ->",
        "C.p ->",
        "C.make(y)",
        "g ->",
    ]
