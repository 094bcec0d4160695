"""The package's public face: ``import itd_pin`` gives the loop and its parts, the ITD II's
own names live under ``itd_pin.robots.itd2``, and the README needs nothing else."""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import itd_pin
import itd_pin.robots.itd2 as itd2

ROOT = Path(__file__).resolve().parents[1]

THE_LOOP = (
    "BodyState",
    "ClosedChain",
    "Controller",
    "ControllerConfig",
    "ItdError",
    "Plant",
    "PlantConfig",
    "SimulationResult",
    "motion",
    "simulate",
)
"""What the issue asks the top level to give at least: the loop, its state and its parts."""


def _isort_style(names: list[str]) -> list[str]:
    """``names`` in ruff's ``__all__`` order (RUF022): CONSTANTS, then Classes, then the rest."""

    def key(name: str):
        group = 0 if name.isupper() else 1 if name[:1].isupper() else 2
        return group, name

    return sorted(set(names), key=key)


def _pyproject_version() -> str:
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    return re.search(r'^version\s*=\s*"([^"]+)"', text, re.M).group(1)


def test_all_is_sorted_unique_and_every_name_resolves():
    names = itd_pin.__all__
    assert names == _isort_style(names)
    assert set(THE_LOOP) <= set(names)
    for name in names:
        assert getattr(itd_pin, name) is not None, name
    assert set(names) <= set(dir(itd_pin))


def _where(name: str) -> tuple[str, str]:
    """``(module, its name there)`` of a public name (``_LAZY`` maps a name to its module,
    or to ``(module, name)`` where the module calls it otherwise)."""
    where = itd_pin._LAZY[name]
    return where if isinstance(where, tuple) else (where, name)


def test_each_name_is_the_object_its_module_defines():
    for name in itd_pin._LAZY:
        module, attribute = _where(name)
        mod = importlib.import_module(module)
        expected = mod if module == f"itd_pin.{name}" else getattr(mod, attribute)
        assert getattr(itd_pin, name) is expected, name


def test_each_family_is_extended_from_the_top_level():
    """A plug-in needs only ``import itd_pin``: every family's registration is there, and
    is that family's own function."""
    from itd_pin.control.feedforward import registry as feedforward
    from itd_pin.control.sensing import registry as sensing
    from itd_pin.model import formats
    from itd_pin.simulation import integrators

    assert itd_pin.register_feedforward is feedforward.register
    assert itd_pin.register_base_sensing is sensing.register_base_sensing
    assert itd_pin.register_format is formats.register_format
    assert itd_pin.register_integrator is integrators.register_integrator
    assert itd_pin.register_robot is itd_pin.registry.register_robot


def test_the_top_level_holds_no_itd_name_but_the_robot_shortcut():
    from_robots = {name for name in itd_pin._LAZY if _where(name)[0].startswith("itd_pin.robots")}
    assert from_robots == {"Robot"}
    assert itd_pin.Robot is itd2.Robot


def test_the_itd_package_exports_its_own_names():
    assert itd2.__all__ == _isort_style(itd2.__all__)
    for name in itd2.__all__:
        obj = getattr(itd2, name)
        module = getattr(obj, "__module__", None) or itd2._LAZY[name]
        assert module.startswith("itd_pin.robots.itd2"), (name, module)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = itd2.nope


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'RobotParams'"):
        _ = itd_pin.RobotParams  # an ITD name: itd_pin.robots.itd2.RobotParams


def test_version_comes_from_the_package_metadata():
    try:
        installed = metadata.version("itd-pin")
    except metadata.PackageNotFoundError:  # a source tree on PYTHONPATH, not installed
        installed = _pyproject_version()
    assert itd_pin.__version__ == installed == _pyproject_version()


def test_import_itd_pin_loads_neither_pinocchio_nor_a_submodule():
    code = (
        "import sys, itd_pin; "
        "print(sorted(m for m in sys.modules if m == 'pinocchio' or m.startswith('itd_pin.')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]"


def _readme_imports() -> list[str]:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    modules = []
    for block in re.findall(r"```python\n(.*?)```", readme, flags=re.S):
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.Import):
                modules += [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                modules.append(node.module or "")
    return modules


def test_the_readme_examples_need_only_import_itd_pin():
    modules = _readme_imports()
    assert "itd_pin" in modules
    ours = [m for m in modules if m == "itd_pin" or m.startswith("itd_pin.")]
    assert ours and all(m == "itd_pin" for m in ours), ours
