"""The linear prediction against the nonlinear closed-loop simulation, case by case.

One case: a small sinusoid of the base on one axis, the loop run by
:func:`~itd_pin.simulation.loop.simulate` long enough to settle plus whole
periods, the transfer factor fitted, compared with :func:`frequency_response`.
Used by ``tests/analysis/test_frequency.py`` (a subset) and ``benchmarks/verify_frequency.py``
(the whole grid, JSON in ``benchmarks/results/verify_frequency.json``).
"""

from __future__ import annotations

import numpy as np

from itd_pin import motion
from itd_pin.analysis.frequency import frequency_response
from itd_pin.analysis.hooks import LinearisableRobot
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.feedforward import FeedForward, as_chain
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.numerics.formulations import DOCUMENTS_FORMULATION
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig

SMALL_AMPLITUDE = {"x": 1e-4, "y": 1e-4, "z": 1e-4, "rx": np.deg2rad(0.1)}
"""The small amplitudes of the check: 0.1 mm, 0.1°."""
for _axis in ("ry", "rz"):
    SMALL_AMPLITUDE[_axis] = SMALL_AMPLITUDE["rx"]

SETTLE_S = 0.3
"""[s] transient discarded (the loop's time constant is 1/Ω ≈ 17 ms at Ω = 60 1/s)."""


def home_pose(robot: ClosedChain | LinearisableRobot) -> np.ndarray:
    """(4, 4) the tool's home pose in the root: the centre of the chain's workspace (the
    ITD II's ``RobotParams.tool_home_in_base``), where the cases are run.

    Raises:
        InvalidInputError: The chain has no workspace.
    """
    workspace = as_chain(robot).workspace
    if workspace is None:
        raise InvalidInputError("robot", "the chain has no workspace: no home pose to hold")
    return workspace.home


def simulated_transfer(
    robot: ClosedChain | LinearisableRobot,
    axis: str,
    amplitude: float,
    frequency_hz: float,
    controller: ControllerConfig,
    delay: float,
    plant: PlantConfig,
    min_duration: float = 0.2,
) -> float:
    """Transfer factor of ``simulate()`` at the home pose (:func:`home_pose`): settle, then
    whole periods.

    Args:
        robot: the controller's model (a chain with a hand-held root, or the ITD II).
        axis: the base axis moved (``x`` ... ``rz``).
        amplitude: [m] or [rad] of the base sinusoid.
        frequency_hz: [Hz] its frequency.
        controller: the controller's settings.
        delay: [s] the base sensor's latency (a multiple of the plant step).
        plant: the plant's settings.
        min_duration: [s] the least time simulated after the transient.
    """
    periods = max(1, int(np.ceil(min_duration * frequency_hz)))
    duration = SETTLE_S + periods / frequency_hz
    # a whole number of controller samples keeps the fit on whole periods
    duration = np.ceil(duration / controller.sample_time) * controller.sample_time
    res = simulate(
        robot,
        motion.sine(axis, amplitude, frequency_hz),
        motion.StaticPose(home_pose(robot)),
        controller,
        Sensors(BaseSensor(delay=delay)),
        plant,
        duration=float(duration),
        settle=SETTLE_S,
        progress=False,
    )
    return res.transfer_factor()


def compare(
    robot: ClosedChain | LinearisableRobot,
    axis: str,
    frequency_hz: float,
    feedforward: str | FeedForward,
    delay: float,
    plant: PlantConfig | None = None,
    amplitude: float | None = None,
    omega: float = 60.0,
) -> dict:
    """One case: linear and simulated transfer factor and their difference [dB].

    Args:
        robot: as in :func:`simulated_transfer`.
        axis: the base axis moved.
        frequency_hz: [Hz] the base sinusoid's frequency.
        feedforward: the controller's feed-forward (a registered name or a member).
        delay: [s] the base sensor's latency.
        plant: the plant's settings (default: a 1 ms step).
        amplitude: [m] or [rad] (default :data:`SMALL_AMPLITUDE` of the axis).
        omega: [rad/s] the servo frequency.
    """
    plant = plant or PlantConfig(step=1e-3, formulation=DOCUMENTS_FORMULATION)
    amp = SMALL_AMPLITUDE[axis] if amplitude is None else amplitude
    cfg = ControllerConfig(feedforward=feedforward, omega=omega)
    lin = frequency_response(
        robot, home_pose(robot), cfg, [frequency_hz], delay=delay, plant=plant
    ).transfer(axis)[0]
    sim = simulated_transfer(robot, axis, amp, frequency_hz, cfg, delay, plant)
    return {
        "axis": axis,
        "frequency_hz": frequency_hz,
        "feedforward": getattr(feedforward, "name", feedforward),
        "delay_s": delay,
        "amplitude": amp,
        "linear": float(lin),
        "simulated": float(sim),
        "difference_db": float(20.0 * np.log10(lin / sim)),
    }


__all__ = ["SETTLE_S", "SMALL_AMPLITUDE", "compare", "home_pose", "simulated_transfer"]
