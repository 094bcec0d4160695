"""The linear prediction against the nonlinear closed-loop simulation, case by case.

One case: a small sinusoid of the base on one axis, the loop run by
:func:`~itd_pin.simulation.loop.simulate` long enough to settle plus whole
periods, the transfer factor fitted, compared with :func:`frequency_response`.
Used by ``tests/test_frequency.py`` (a subset) and ``benchmarks/verify_frequency.py``
(the whole grid, JSON in ``benchmarks/results/verify_frequency.json``).
"""

from __future__ import annotations

import numpy as np

from itd_pin import motion
from itd_pin.analysis.frequency import frequency_response
from itd_pin.analysis.linearise import LinearisableRobot
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig

SMALL_AMPLITUDE = {"x": 1e-4, "y": 1e-4, "z": 1e-4, "rx": np.deg2rad(0.1)}
"""The small amplitudes of the check: 0.1 mm, 0.1°."""
for _axis in ("ry", "rz"):
    SMALL_AMPLITUDE[_axis] = SMALL_AMPLITUDE["rx"]

SETTLE_S = 0.3
"""[s] transient discarded (the loop's time constant is 1/Ω ≈ 17 ms at Ω = 60 1/s)."""


def simulated_transfer(
    robot: LinearisableRobot,
    axis: str,
    amplitude: float,
    frequency_hz: float,
    controller: ControllerConfig,
    delay: float,
    plant: PlantConfig,
    min_duration: float = 0.2,
) -> float:
    """Transfer factor of ``simulate()`` at the home pose: settle, then whole periods."""
    periods = max(1, int(np.ceil(min_duration * frequency_hz)))
    duration = SETTLE_S + periods / frequency_hz
    # a whole number of controller samples keeps the fit on whole periods
    duration = np.ceil(duration / controller.sample_time) * controller.sample_time
    res = simulate(
        robot,
        motion.sine(axis, amplitude, frequency_hz),
        motion.StaticPose(robot.params.tool_home_in_base),
        controller,
        Sensors(BaseSensor(delay=delay)),
        plant,
        duration=float(duration),
        settle=SETTLE_S,
        progress=False,
    )
    return res.transfer_factor()


def compare(
    robot: LinearisableRobot,
    axis: str,
    frequency_hz: float,
    feedforward: str,
    delay: float,
    plant: PlantConfig | None = None,
    amplitude: float | None = None,
    omega: float = 60.0,
) -> dict:
    """One case: linear and simulated transfer factor and their difference [dB]."""
    plant = plant or PlantConfig(step=1e-3)
    amp = SMALL_AMPLITUDE[axis] if amplitude is None else amplitude
    cfg = ControllerConfig(feedforward=feedforward, omega=omega)
    lin = frequency_response(
        robot, robot.params.tool_home_in_base, cfg, [frequency_hz], delay=delay, plant=plant
    ).transfer(axis)[0]
    sim = simulated_transfer(robot, axis, amp, frequency_hz, cfg, delay, plant)
    return {
        "axis": axis,
        "frequency_hz": frequency_hz,
        "feedforward": feedforward,
        "delay_s": delay,
        "amplitude": amp,
        "linear": float(lin),
        "simulated": float(sim),
        "difference_db": float(20.0 * np.log10(lin / sim)),
    }


__all__ = ["SETTLE_S", "SMALL_AMPLITUDE", "compare", "simulated_transfer"]
