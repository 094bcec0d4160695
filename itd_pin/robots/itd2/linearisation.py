"""The ITD II's hooks into the linearisation (:mod:`itd_pin.analysis.hooks`): its assembly
from the closed form (``Robot.configuration``), its holding force from the Pinocchio model
of the plant's struts (``Robot.actuator_forces``), and its two output points, the tool
frame's origin and the drill tip (``"drill_tip"``), and its settings entry
(``plant_strut_model``). The robot hands them over:
:meth:`Robot.linearisation_hooks <itd_pin.robots.itd2.robot.Robot.linearisation_hooks>`."""

from __future__ import annotations

import numpy as np

from itd_pin.analysis.hooks import LinearisationHooks
from itd_pin.simulation.plant import Plant
from itd_pin.state import BodyState


def configuration(plant: Plant, tool_in_world: np.ndarray, base_in_world: np.ndarray) -> np.ndarray:
    """(nq,) the closed-form assembly of the plant's robot, polished onto the closures."""
    return plant.robot.configuration(tool_in_world, base_in_world, plant.chain.strut_model)


def holding_force(plant: Plant, q: np.ndarray) -> np.ndarray:
    """(6,) [N] the sliders' forces that hold the plant at rest in ``q``: the inverse
    dynamics ``"pinocchio_" + strut model`` of the plant's robot, stroke not checked."""
    tool, base = plant.poses(q)
    forces = plant.robot.actuator_forces(
        BodyState.at_rest(tool),
        BodyState.at_rest(base),
        "pinocchio_" + plant.chain.strut_model,
        check_limits=False,
    )
    return np.asarray(forces.total, dtype=float)


def points(plant: Plant) -> dict:
    """``{"tool": frame, "drill_tip": frame}``: the tool frame's origin and the drill tip."""
    idx = plant.robot.indices
    return {"tool": idx.tool_frame, "drill_tip": idx.drill_tip_frame}


def settings(plant: Plant) -> dict:
    """``{"plant_strut_model": ...}``: the plant's strut model (the bode document's key)."""
    return {"plant_strut_model": plant.chain.strut_model}


HOOKS = LinearisationHooks(configuration, holding_force, points, settings)
"""The ITD II's :class:`~itd_pin.analysis.hooks.LinearisationHooks`."""

__all__ = ["HOOKS", "configuration", "holding_force", "points", "settings"]
