"""What a closed-loop run records of its settings (``SimulationResult.settings``): the
controller's, the plant's, the sensing's, the robot's own entries, the stimulus and the
circle (:func:`run_settings`, for :func:`~itd_pin.simulation.loop.simulate`)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from itd_pin.motion import AXES, CirclePath, MultiSine
from itd_pin.simulation.plant import Plant, PlantConfig, plant_chain
from itd_pin.simulation.result import actuator_units, limit_settings


def _stimulus(base) -> dict | None:
    """Axis, amplitude and frequency of a single-sinusoid base motion (else ``None``)."""
    if not isinstance(base, MultiSine):
        return None
    active = np.argwhere(base.amplitudes != 0)
    if active.shape[0] != 1:
        return None
    j, k = active[0]
    return {
        "axis": AXES[k],
        "amplitude": float(base.amplitudes[j, k]),
        "frequency": float(base.frequencies[j, k]),
    }


def run_settings(run) -> dict:
    """What was simulated (JSON-serialisable)."""
    ctrl, pl, sens, n = run.ctrl.config, run.plant, run.sens, run.n
    ts = ctrl.sample_time
    chain = pl.chain
    settings = {
        "duration_s": float(n * ts),
        "sample_time_s": ts,
        "plant_step_s": pl.config.step,
        "plant_method": pl.config.method,
        "omega_rad_s": ctrl.omega,
        "feedforward": ctrl.feedforward,
        "ff_lead_s": ctrl.ff_lead,
        "delay_compensation_s": ctrl.delay_compensation,
        "reference_delay_s": ctrl.reference_delay,
        "feedforward_delay_s": ctrl.feedforward_delay,
        "computation_delay_s": ctrl.computation_delay,
        "gravity_path": ctrl.gravity_path,
        "hold": ctrl.hold,
        "gravity_compensation": ctrl.gravity_compensation,
        "delay_s": run.base_delay,
        **sens.base.noise(),
        "base_sensing": sens.base.settings() if pl.hand_held else None,
        "plant_chain_options": _jsonable(pl.config.chain_options),
        **_robot_settings(pl),  # the robot's own entries (the ITD II's plant_strut_model)
        "plant_friction": pl.config.friction is not None,
        "plant_params_differ": _plant_differs(run.robot, pl),
        "seed": run.seed,
        "stimulus": _stimulus(run.base),
        "settle_s": float(n * ts / 3.0) if run.settle is None else float(run.settle),
        "saturate": run.saturate,
        "actuator_limits": limit_settings(chain.limits),
    }
    if chain.owner is None:  # a chain from a file: say which, and what the metrics cover
        settings["robot"] = chain.source
        settings["task_axes"] = [AXES[i] for i in chain.task_axes]
        settings["actuator_units"] = actuator_units(chain)
    if isinstance(run.tool, CirclePath):
        settings["circle"] = {
            "start": run.tool.start.tolist(),
            "radius": run.tool.radius,
            "speed": run.tool.speed,
            "ramp": run.tool.ramp,
        }
    return settings


def _plant_differs(robot, pl: Plant) -> bool:
    """Whether the plant's mechanism is not the controller's model: the plant was built
    from another robot (``Plant.robot``: its chain's owner, else the chain) than the one
    ``robot``'s own chain belongs to (its chain at the default options). The robot decides
    what its chain options make (the ITD II: a new robot for other ``params``, the same for
    a strut model)."""
    own = plant_chain(robot, PlantConfig())
    return pl.robot is not (own if own.owner is None else own.owner)


def _jsonable(options: Mapping) -> dict:
    """``{name: value}`` of chain options, a value that is no JSON scalar by its type's name."""
    scalar = (str, int, float, bool, type(None))
    return {k: v if isinstance(v, scalar) else type(v).__name__ for k, v in options.items()}


def _robot_settings(pl: Plant) -> dict:
    """The plant's robot's own settings entries (its optional ``plant_settings(chain)``:
    the ITD II's ``plant_strut_model``); none for a chain without an owner."""
    hook = getattr(pl.robot, "plant_settings", None)
    return dict(hook(pl.chain)) if callable(hook) else {}
