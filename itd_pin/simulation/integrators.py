"""The plant's integrators, by name: the explicit Runge–Kutta tableaux of
:mod:`itd_pin.numerics.runge_kutta`, under the names they have had here.

``PlantConfig(method=name)`` picks one (``--integrator`` on the command line);
:func:`~itd_pin.numerics.runge_kutta.register_integrator` adds one, on both backends. The
tableaux are defined below both the plant and the compiled core, which takes their
coefficients (:class:`~itd_pin.compiled.plant.CompiledPlantCore`): the plant imports the
compiled core, so the core cannot import this folder (tests/test_layering.py: no folder
circle).
"""

from __future__ import annotations

from itd_pin.numerics.runge_kutta import (
    INTEGRATORS,
    METHODS,
    Tableau,
    combine,
    integrator,
    integrator_names,
    register_integrator,
)
from itd_pin.simulation.adaptive import AdaptiveScheme, register_adaptive

register_adaptive(AdaptiveScheme("dop853"))

__all__ = [
    "INTEGRATORS",
    "METHODS",
    "Tableau",
    "combine",
    "integrator",
    "integrator_names",
    "register_integrator",
]
