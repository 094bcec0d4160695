"""Sphinx configuration: the API reference and the docs, built by ``tests/test_docs.py``.

``sphinx-build -nW docs OUT`` (nitpicky, warnings as errors) runs offline: no intersphinx;
third-party and standard-library names in signatures are ignored by name below (never our
own). The notebooks (``docs/notebooks`` links to ``notebooks/``) are rendered by myst-nb from
their committed outputs, never executed here (``tests/test_notebooks.py`` executes them and
compares the outputs with the committed ones). The API pages use two directives defined here:

* ``itd-modules PACKAGE``: the package's docstring, then every public module under it (found
  by walking the package, so a module that moves or appears is documented where it lands),
  each with its public members;
* ``itd-public``: the table of ``itd_pin.__all__``, each name linked to where it is defined.

Both warn on a public module, class, function, method or property without a docstring, so
that ``-W`` fails the build on it (autodoc alone skips such members silently), and a public
module of ``itd_pin`` that no page reaches warns too (:data:`NOT_IN_REFERENCE` says why the
few left out are).
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

import numpy as np
from docutils import nodes
from sphinx.ext import napoleon
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.parsing import nested_parse_to_nodes

import itd_pin  # the package as installed (its compiled core included)

project = "itd-pin"
author = "itd-pin developers"
copyright = "itd-pin developers"
release = version = itd_pin.__version__

extensions = [
    "sphinx.ext.autodoc",
    "myst_nb",
]
exclude_patterns = [
    "_build",
    # the generated tables beside the documents (results.md, fit.md) stay files, not pages
    "*/*.md",
    "*/*/*.md",
    "notebooks/.ipynb_checkpoints",
]
html_theme = "alabaster"
html_title = "itd-pin"

# MyST for docs/*.md; the notebooks from their committed outputs (the suite runs them once,
# in tests/test_notebooks.py, not here)
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
nb_execution_mode = "off"
# FIDELITY.md (generated, byte-for-byte tested) goes from its title to level-3 headings
suppress_warnings = ["myst.header"]

# autodoc: members in source order, each family's protocol shown as a base
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
python_use_unqualified_type_names = True
autoclass_content = "class"
napoleon_google_docstring = True
napoleon_numpy_docstring = False

nitpicky = True
# Names from outside the package that no offline inventory resolves. Never one of ours:
# a broken reference to itd_pin fails the build.
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(numpy|np|numpy\.typing|npt|pinocchio|pin|scipy|matplotlib|mujoco|control)(\..*)?",
    ),
    (r"py:.*", r"(collections\.abc|typing|pathlib|dataclasses|enum|io|os|argparse)\..*"),
    (r"py:.*", r"(NDArray|ArrayLike|Callable|Iterable|Iterator|Mapping|Sequence|Path)"),
]

_log = logging.getLogger(__name__)

# public modules deliberately outside the API reference, and why
NOT_IN_REFERENCE = {
    "itd_pin.cli": "the command line: each command's --help is its reference",
}


def _public_modules(package: str) -> list[str]:
    """``package`` and its public submodules (no ``_`` component), sorted by name."""
    mod = importlib.import_module(package)
    names = [package]
    if hasattr(mod, "__path__"):
        found = pkgutil.walk_packages(mod.__path__, package + ".")
        names += sorted(
            i.name for i in found if not any(p.startswith("_") for p in i.name.split("."))
        )
    return names


def _defined_here(mod, obj: object) -> bool:
    """Whether a class or function ``obj`` is defined in ``mod`` (not imported into it)."""
    return getattr(obj, "__module__", None) == mod.__name__


def _own_members(mod) -> dict[str, object]:
    """The public classes and functions that autodoc documents for ``mod``."""
    if hasattr(mod, "__all__"):
        names = [n for n in mod.__all__ if not n.startswith("__")]
    else:
        names = [n for n in vars(mod) if not n.startswith("_")]
    members = {n: getattr(mod, n) for n in names}
    return {
        n: obj
        for n, obj in members.items()
        if (inspect.isclass(obj) or inspect.isfunction(obj)) and _defined_here(mod, obj)
    }


def _reexports(mod) -> list[str]:
    """Names in ``mod.__all__`` defined elsewhere: documented where they are defined."""
    return [
        n
        for n in getattr(mod, "__all__", ())
        if (inspect.isclass(getattr(mod, n)) or inspect.isfunction(getattr(mod, n)))
        and not _defined_here(mod, getattr(mod, n))
    ]


def _undocumented(mod) -> list[str]:
    """Public objects of ``mod`` (the module, its classes, functions, methods, properties)
    without a docstring; an inherited one counts (autodoc shows it)."""
    missing = [] if inspect.getdoc(mod) else [mod.__name__]
    for name, obj in _own_members(mod).items():
        if not inspect.getdoc(obj):
            missing.append(f"{mod.__name__}.{name}")
        if not inspect.isclass(obj):
            continue
        for attr, value in vars(obj).items():
            func = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
            if attr.startswith("_") or not (isinstance(func, property) or inspect.isfunction(func)):
                continue
            if not inspect.getdoc(func) and not _base_documents(obj, attr):
                missing.append(f"{mod.__name__}.{name}.{attr}")
    return missing


def _base_documents(cls: type, attr: str) -> bool:
    """Whether a base class documents ``attr`` (an override keeps its base's docstring)."""
    return any(inspect.getdoc(getattr(b, attr)) for b in cls.__mro__[1:] if attr in vars(b))


class ItdModules(SphinxDirective):
    """``.. itd-modules:: PACKAGE``: the package's docstring and each public module under it
    (or one module), each under its own heading."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        package = self.arguments[0]
        lines = []
        for name in _public_modules(package):
            mod = importlib.import_module(name)
            for what in _undocumented(mod):
                _log.warning("undocumented public object: %s", what, location=self.get_location())
            if name != package or not hasattr(mod, "__path__"):
                lines += [f"``{name}``", "-" * (len(name) + 4), ""]
            lines += [f".. automodule:: {name}"]
            if _reexports(mod):  # documented where they are defined
                lines += [f"   :exclude-members: {', '.join(_reexports(mod))}"]
            lines += [""]
        return nested_parse_to_nodes(self.state, "\n".join(lines), source=self.get_location())


def _assigned_in(name: str, obj: object) -> str | None:
    """The itd_pin module that binds the constant ``obj`` to ``name`` at its top level."""
    for modname, mod in sorted(sys.modules.items()):
        if not modname.startswith("itd_pin") or getattr(mod, name, None) is not obj:
            continue
        try:
            tree = ast.parse(inspect.getsource(mod))
        except (OSError, TypeError):
            continue
        for node in tree.body:
            targets = getattr(node, "targets", None) or [getattr(node, "target", None)]
            if any(isinstance(t, ast.Name) and t.id == name for t in targets):
                return modname
    return None


def _home(obj: object, owner: str | None, name: str) -> str | None:
    """Where ``obj`` (found as ``name`` in ``owner``: a module's or a class's full name) is
    documented: a module by its name, a class or function where it is defined, a constant
    in the module that assigns it, an attribute under its owner."""
    if inspect.ismodule(obj):
        return obj.__name__
    func = obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj)
    if inspect.isclass(func) or inspect.isfunction(func):
        return f"{func.__module__}.{func.__qualname__}"
    if owner is not None and inspect.ismodule(sys.modules.get(owner)):
        modname = _assigned_in(name, obj)
        return None if modname is None else f"{modname}.{name}"
    return None if owner is None else f"{owner}.{name}"


def _lookup(path: str, scopes: list[object]) -> str | None:
    """The documented full name of the dotted ``path`` as Python resolves it: an attribute
    chain from the first scope (a class, a module) that binds its head, else from the
    longest importable module that starts it."""
    parts = path.split(".")
    starts = [(scope, 0) for scope in scopes if hasattr(scope, parts[0])]
    for k in range(len(parts), 0, -1):
        try:
            starts.append((importlib.import_module(".".join(parts[:k])), k))
            break
        except ImportError:
            continue
    for scope, k in starts:
        obj, home = scope, _home(scope, None, "")
        for i, part in enumerate(parts[k:], start=k):
            if hasattr(obj, part):
                obj, home = getattr(obj, part), _home(getattr(obj, part), home, part)
            elif inspect.isclass(obj) and part in getattr(obj, "__annotations__", {}):
                # a field without a class default (a dataclass's): the last part only
                obj, home = None, f"{home}.{part}" if i == len(parts) - 1 else None
            else:
                home = None
            if home is None:
                break
        if home is not None:
            return home
    return None


def _not_public(home: str) -> bool:
    """Whether ``home`` is private by name, or left out of its module's ``__all__``."""
    if any(p.startswith("_") for p in home.split(".")):
        return True
    modname, _, name = home.rpartition(".")
    mod = sys.modules.get(modname)
    return mod is not None and hasattr(mod, "__all__") and name not in mod.__all__


def _resolve(app, env, node, contnode):
    """A ``missing-reference`` hook: a short name in a docstring means what the docstring's
    module binds it to (``ClosedChain`` imported in ``plant.py``), a re-export means its
    definition (``itd_pin.Robot``), and a name imported only for type checking the one
    documented object whose full name ends with it. Resolved to where that object is
    documented; one that exists but is not public (``itd_pin._core``, a name outside its
    module's ``__all__``) is shown as text. Anything else stays broken."""
    if node.get("refdomain") != "py":
        return None
    scopes = []
    modname, clsname = node.get("py:module"), node.get("py:class")
    mod = sys.modules.get(modname) if modname else None
    if mod is not None and clsname:
        cls = mod
        for part in clsname.split("."):
            cls = getattr(cls, part, None)
        if cls is not None:
            scopes.append(cls)
    if mod is not None:
        scopes.append(mod)
    target = node["reftarget"].lstrip(".~")
    domain = env.get_domain("py")
    home = _lookup(target, scopes)
    if home is None:
        matches = domain.find_obj(env, modname, clsname, target, None, 1)
        if len(matches) != 1 or not matches[0][0].startswith("itd_pin."):
            return None
        home = matches[0][0]
    found = domain.resolve_xref(env, node["refdoc"], app.builder, "obj", home, node, contnode)
    if found is None and _not_public(home):
        return contnode  # exists, deliberately not in the reference
    return found


def _skip_member(app, what, name, obj, skip, options) -> bool | None:
    """Napoleon's rule, and a class attribute whose value is a NumPy number or array (a
    ``np.radians(30.0)`` default): autodoc would show NumPy's docstring of the type, and the
    class docstring's Attributes section already documents the field."""
    decided = napoleon._skip_member(app, what, name, obj, skip, options)
    if decided is not None:
        return decided
    if what == "class" and isinstance(obj, (np.generic, np.ndarray)):
        return True
    return None


def _home_of_public(name: str) -> tuple[str, str]:
    """The role and full name under which ``itd_pin.<name>`` is documented."""
    obj = getattr(itd_pin, name)
    if inspect.ismodule(obj):
        return "py:mod", obj.__name__
    home = _home(obj, "itd_pin", name)
    return ("py:data" if home is None or not callable(obj) else "py:obj"), home or name


def _summary(name: str) -> str:
    """The first paragraph of ``itd_pin.<name>``'s docstring (a constant's: its comment)."""
    obj = getattr(itd_pin, name)
    if inspect.ismodule(obj) or inspect.isclass(obj) or callable(obj):
        doc = inspect.getdoc(obj) or ""
    else:
        modname, _, attr = _home_of_public(name)[1].rpartition(".")
        doc = "\n".join(ModuleAnalyzer.for_module(modname).find_attr_docs().get(("", attr), []))
    return doc.strip().split("\n\n")[0].replace("\n", " ")


class ItdPublic(SphinxDirective):
    """``.. itd-public::``: ``itd_pin.__all__`` as a table, each name linked to its home."""

    def run(self) -> list[nodes.Node]:
        lines = [".. list-table::", "   :widths: 30 70", ""]
        for name in sorted(n for n in itd_pin.__all__ if not n.startswith("__")):
            role, home = _home_of_public(name)
            doc = _summary(name)
            if not doc:
                _log.warning("undocumented public object: itd_pin.%s", name)
            lines += [f"   * - :{role}:`{name} <{home}>`", f"     - {doc}"]
        return nested_parse_to_nodes(self.state, "\n".join(lines), source=self.get_location())


def _napoleon_except_constants(app, what, name, obj, options, lines) -> None:
    """Napoleon's Google-style parsing, except for a constant's or an attribute's docstring:
    ours open with a unit (``"[s] largest step: ..."``), which napoleon would read as an
    inline type (``"int: description"``). (A property's docstring is one such paragraph.)"""
    if what not in ("data", "attribute", "property"):
        napoleon._process_docstring(app, what, name, obj, options, lines)


def _check_coverage(app) -> None:
    """Warn on a public module of ``itd_pin`` that no ``itd-modules`` directive of
    ``docs/api/`` reaches (a new module or subpackage gets a page, or a reason above)."""
    roots = set()
    for page in sorted((Path(app.srcdir) / "api").glob("*.rst")):
        roots.update(re.findall(r"^\.\. itd-modules:: (\S+)$", page.read_text(), re.MULTILINE))
    skipped = set(NOT_IN_REFERENCE) | roots
    for name in _public_modules("itd_pin")[1:]:
        if not any(name == r or name.startswith(r + ".") for r in skipped):
            _log.warning("public module in no API page (docs/api/): %s", name)


def _drop_object_base(app, name, obj, options, bases: list) -> None:
    """``show-inheritance`` without ``Bases: object`` on every plain class."""
    if object in bases:
        bases.remove(object)


def setup(app) -> dict[str, object]:
    """Napoleon without its inline attribute types, the resolver and the API directives."""
    napoleon._patch_python_domain()
    for name, default, rebuild, types in napoleon.Config._config_values:
        app.add_config_value(name, default, rebuild, types=types)
    app.connect("autodoc-process-docstring", _napoleon_except_constants)
    app.connect("autodoc-skip-member", _skip_member)
    app.connect("builder-inited", _check_coverage)
    app.connect("autodoc-process-bases", _drop_object_base)
    app.connect("missing-reference", _resolve)
    app.add_directive("itd-modules", ItdModules)
    app.add_directive("itd-public", ItdPublic)
    return {"parallel_read_safe": True}
