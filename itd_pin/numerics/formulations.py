"""The forward-dynamics formulations a plant's Runge–Kutta stage can use: one list for the
Python plant (:class:`~itd_pin.simulation.plant_config.PlantConfig`), the compiled plant
(``itd_pin.compiled.plant``, whose core numbers them in this order:
``ClosedLoopCore::set_formulation``) and the command line (``itd-pin simulate
--formulation``), in a module light enough for the CLI's parser (no Pinocchio import)."""

from __future__ import annotations

FORMULATIONS = ("constraint_dynamics", "reduced")
"""The stage's forward dynamics. ``"constraint_dynamics"`` (the default, and the oracle):
Pinocchio's ``constraintDynamics`` on the KKT system of the tree and its closures.
``"reduced"``: Maggi's (Kane's) form on the closures' null space: ``crba``, ``rnea``, the
closure Jacobian and drift, a QR of the closure Jacobian and a dof x dof Cholesky
(``src/plant_dynamics.cpp``); equal to the oracle to 1e-10 relative in acceleration
(``tests/simulation/test_plant_reduced.py``; docs/PLANT.md has its cost)."""

__all__ = ["FORMULATIONS"]
