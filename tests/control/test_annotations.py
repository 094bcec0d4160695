"""Every public parameter of the control layer and the estimator is annotated (the API
reference shows the types: ``autodoc_typehints = "signature"``)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import itd_pin.control
import itd_pin.estimation


def _public_modules() -> list[str]:
    names = []
    for package in (itd_pin.control, itd_pin.estimation):
        names.append(package.__name__)
        found = pkgutil.walk_packages(package.__path__, package.__name__ + ".")
        names += [m.name for m in found if not any(p.startswith("_") for p in m.name.split("."))]
    return sorted(names)


def _callables(mod):
    """``(qualified name, function)`` of the module's public functions and its public
    classes' public methods (``__init__`` included; a protocol's is typing's, not ours)."""
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
            continue
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            for attr, value in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                func = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
                func = func.fget if isinstance(func, property) else func
                if inspect.isfunction(func) and func.__module__ == mod.__name__:
                    yield f"{name}.{attr}", func


@pytest.mark.parametrize("module", _public_modules())
def test_every_public_parameter_is_annotated(module):
    mod = importlib.import_module(module)
    bare = [
        f"{qual}({p.name})"
        for qual, func in _callables(mod)
        for p in inspect.signature(func).parameters.values()
        if p.name not in ("self", "cls") and p.annotation is inspect.Parameter.empty
    ]
    assert not bare, f"{module}: unannotated parameters {bare}"
