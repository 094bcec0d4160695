"""pytest plugin for ``make mutants`` (loaded there through ``PYTEST_ADDOPTS``):
the tests must import the mutated copy of the package that mutmut lays out in ``mutants/``,
not the editable install, whose import hook (scikit-build-core's redirecting finder, first on
``sys.meta_path``) would send ``import itd_pin`` back to the work tree."""

from __future__ import annotations

import sys

sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__name__.startswith("ScikitBuild")]
