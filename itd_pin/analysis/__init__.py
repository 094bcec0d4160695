"""Analysis of the closed loop: linearisation and frequency response (above control/simulation).

:func:`frequency_response` gives the complex transfer matrix from base motion
to tool deviation of the sampled-data loop about a pose at rest; see
``docs/FREQUENCY.md``. It imports nothing of the robot layer: what it asks of the robot
is :class:`LinearisableRobot` (the ITD II's ``Robot`` provides it).
"""

from itd_pin.analysis.frequency import (
    POINTS,
    TREMOR_BAND_HZ,
    FrequencyResponse,
    UnstableLoopError,
    check_pose,
    frequency_response,
    frequency_responses,
    stable_omega_range,
)
from itd_pin.analysis.linearise import (
    ControllerLinearisation,
    LinearisableRobot,
    PlantLinearisation,
    equilibrium,
    linearise_controller,
    linearise_plant,
)

__all__ = [
    "POINTS",
    "TREMOR_BAND_HZ",
    "ControllerLinearisation",
    "FrequencyResponse",
    "LinearisableRobot",
    "PlantLinearisation",
    "UnstableLoopError",
    "check_pose",
    "equilibrium",
    "frequency_response",
    "frequency_responses",
    "linearise_controller",
    "linearise_plant",
    "stable_omega_range",
]
