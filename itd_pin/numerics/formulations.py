"""The forward-dynamics formulations a plant's Runge–Kutta stage can use: one list for the
Python plant (:class:`~itd_pin.simulation.plant_config.PlantConfig`), the compiled plant
(``itd_pin.compiled.plant``, whose core numbers them in this order:
``ClosedLoopCore::set_formulation``) and the command line (``itd-pin simulate
--formulation``), in a module light enough for the CLI's parser (no Pinocchio import)."""

from __future__ import annotations

FORMULATIONS = ("constraint_dynamics", "reduced")
"""The stage's forward dynamics. ``"constraint_dynamics"`` (the oracle):
Pinocchio's ``constraintDynamics`` on the KKT system of the tree and its closures.
``"reduced"``: Maggi's (Kane's) form on the closures' null space: ``crba``, ``rnea``, the
closure Jacobian and drift, a QR of the closure Jacobian and a dof x dof Cholesky
(``src/plant_dynamics.cpp``); equal to the oracle to 1e-10 relative in acceleration
(``tests/simulation/test_plant_reduced.py``; docs/PLANT.md has its cost)."""

DEFAULT_FORMULATION = {"compiled": "reduced", "python": "constraint_dynamics"}
"""The member ``PlantConfig(formulation=None)`` (the default) runs, by where the steps run
(``Plant.backend``), chosen by accuracy per cost (issue 24): the compiled plant steps
Maggi's ``"reduced"`` form, whose error is constraintDynamics' (RK4 at 1 ms: 2.9e-11 m on
the tool over the CLI's default run, both, ``benchmarks/results/bench_core.json``'s
``integrator_error``) for about half of its cost; the Python steps (a fixed root,
redundant closures, ``backend="python"``) and ``Plant.acceleration`` run
``"constraint_dynamics"``, the oracle, where the reduced form costs ~30x more (numpy's QR
and SVD per stage: 0.52 ms against 14 us on the five-bar)."""

DOCUMENTS_FORMULATION = "constraint_dynamics"
"""The formulation every committed document's runs name (the reproduction, fidelity,
estimation and identification experiments and the frequency verification), as they name
their step: they were computed with ``constraintDynamics`` before the library's default
became the reduced form on the compiled plant (issue 24), which moves their last bits (97
of the device reproduction's 1438 numbers, by at most 2e-10 relative, none printed; with
this name all 1438 are the committed ones)."""

__all__ = ["DEFAULT_FORMULATION", "DOCUMENTS_FORMULATION", "FORMULATIONS"]
