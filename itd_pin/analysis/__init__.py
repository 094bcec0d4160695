"""Analysis of the closed loop: linearisation and frequency response (above control/simulation).

:func:`frequency_response` gives the complex transfer matrix from base motion
to tool deviation of the sampled-data loop about a pose at rest, for any closed chain
with a hand-held root; see ``docs/FREQUENCY.md``. It imports nothing of the robot layer:
what it asks of the robot beyond its chain is :class:`LinearisationHooks` (a
:class:`~itd_pin.model.chain.ClosedChain`'s own, or what a robot's
``linearisation_hooks()`` hands over: the ITD II's closed forms).
"""

from itd_pin.analysis.frequency import (
    TREMOR_BAND_HZ,
    FrequencyResponse,
    UnstableLoopError,
    check_pose,
    frequency_response,
    frequency_responses,
    output_points,
    stable_omega_range,
)
from itd_pin.analysis.hooks import LinearisableRobot, LinearisationHooks, linearisation_hooks
from itd_pin.analysis.linearise import (
    ControllerLinearisation,
    PlantLinearisation,
    equilibrium,
    linearise_controller,
    linearise_plant,
)

__all__ = [
    "TREMOR_BAND_HZ",
    "ControllerLinearisation",
    "FrequencyResponse",
    "LinearisableRobot",
    "LinearisationHooks",
    "PlantLinearisation",
    "UnstableLoopError",
    "check_pose",
    "equilibrium",
    "frequency_response",
    "frequency_responses",
    "linearisation_hooks",
    "linearise_controller",
    "linearise_plant",
    "output_points",
    "stable_omega_range",
]


def __getattr__(name: str) -> object:
    if name == "POINTS":  # deprecated (a DeprecationWarning from hooks)
        from itd_pin.analysis import hooks

        return hooks.POINTS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
