"""The argument checks of :func:`~itd_pin.simulation.loop.simulate` (each refused by name,
before any work) and the loop's translations of a plant's failure into the user's words."""

from __future__ import annotations

import numpy as np

from itd_pin.control.controller import MAX_OMEGA_T, Controller, ControllerConfig
from itd_pin.control.sensors import Sensors
from itd_pin.exceptions import (
    AssemblyError,
    InvalidInputError,
    ItdError,
    StrokeLimitError,
)
from itd_pin.model.chain import ClosedChain
from itd_pin.simulation.plant import Plant, PlantConfig

TOL = 1e-9
"""Relative tolerance of "a whole multiple" (:func:`is_multiple`)."""


def is_multiple(value: float, unit: float) -> bool:
    ratio = value / unit
    return abs(ratio - round(ratio)) <= TOL * max(1.0, abs(ratio))


def check_simulate_arguments(robot, tool, controller, sensors, plant, duration, seed):
    """Types of :func:`simulate`'s arguments, each refused by name (before any work)."""
    if not isinstance(robot, ClosedChain) and not callable(getattr(robot, "closed_chain", None)):
        raise InvalidInputError(
            "robot",
            "expected a ClosedChain or a robot that provides one through closed_chain(config) "
            f"(the ITD II's Robot), got {type(robot).__name__}",
        )
    if not callable(getattr(tool, "state", None)):
        raise InvalidInputError(
            "tool",
            "expected a motion with state(t) -> BodyState (itd_pin.motion), "
            f"got {type(tool).__name__}",
        )
    for name, value, kinds in (
        ("controller", controller, (Controller, ControllerConfig)),
        ("sensors", sensors, (Sensors,)),
        ("plant", plant, (Plant, PlantConfig)),
    ):
        if value is not None and not isinstance(value, kinds):
            want = " or ".join(k.__name__ for k in kinds)
            raise InvalidInputError(
                name, f"expected a {want} (or None), got {type(value).__name__}"
            )
    if isinstance(duration, bool) or not isinstance(
        duration, (int, float, np.integer, np.floating)
    ):
        raise InvalidInputError("duration", f"expected a number of seconds, got {duration!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError("seed", f"expected an integer >= 0, got {seed!r}")


def check_base(base, hand_held: bool) -> None:
    """A hand-held root needs the hand's motion; a fixed root takes none."""
    if hand_held and not callable(getattr(base, "state", None)):
        raise InvalidInputError(
            "base",
            "expected a motion with state(t) -> BodyState (itd_pin.motion), "
            f"got {type(base).__name__}",
        )
    if not hand_held and base is not None:
        raise InvalidInputError(
            "base", "the robot's root is fixed in the world: the hand cannot move it (pass None)"
        )


def check_base_timing(base, duration: float, ts: float, delay: float) -> None:
    """The base motion against the controller: Nyquist, the run's length, a recording's end."""
    fmax = float(getattr(base, "max_frequency", 0.0) or 0.0)
    nyquist = 0.5 / ts
    if fmax >= nyquist:
        raise InvalidInputError(
            "base",
            f"the base motion's {fmax:g} Hz lies at or beyond the controller's Nyquist frequency "
            f"{nyquist:g} Hz (sample time {ts:g} s): the sampled controller cannot follow it; "
            f"use a base motion below {nyquist:g} Hz",
            aspect="frequency",
        )
    if delay >= duration:
        raise InvalidInputError(
            "delay",
            f"the sensor delay {delay:g} s is not shorter than the run ({duration:g} s): "
            "the controller would see no base motion; lengthen the run or shorten the delay",
        )
    times = getattr(base, "times", None)
    if times is not None and len(times) and float(times[-1]) < duration - 1e-12:
        raise InvalidInputError(
            "duration",
            f"the recorded base motion ends at {float(times[-1]):g} s, before the run's "
            f"{duration:g} s; run at most {float(times[-1]):g} s",
        )


def outside_workspace(exc: ItdError, times: np.ndarray, hand_held: bool) -> InvalidInputError:
    """The references left the workspace: say so about the motions, not about a tool pose
    (why in the error's own words: its ``reason``, the chain's)."""
    sample = getattr(exc, "sample", None)
    when = f" at t = {times[sample]:.4g} s" if sample is not None and sample < len(times) else ""
    if isinstance(exc, StrokeLimitError):
        lo, hi = exc.stroke
        scale, unit = (1e3, "mm") if exc.unit == "m" else (1.0, exc.unit)
        why = (
            f"{exc.part} would need q = {exc.position * scale:.4g} {unit}, "
            f"{exc.limit_words} [{lo * scale:.4g}, {hi * scale:.4g}] {unit}"
        )
    elif isinstance(exc, AssemblyError):
        why = f"inverse kinematics stopped at a residual of {exc.residual:.3g}"
    else:  # the chain's own words (UnreachablePoseError, SingularityError)
        why = getattr(exc, "reason", None) or str(exc)
    if not hand_held:
        return InvalidInputError(
            "tool",
            f"the tool path leaves the robot's workspace{when} ({why}); reduce its extent",
        )
    return InvalidInputError(
        "base",
        f"the base motion takes the tool out of the robot's workspace{when} ({why}); "
        "reduce the base motion's amplitude (or the tool path's extent)",
    )


def diverged(exc: ItdError, config: ControllerConfig) -> ItdError:
    """The plant blew up in closed loop: name the likely cause. Near the sampled servo's
    stability limit (Ω·T -> 1) that is the gain, not the plant step."""
    x = config.omega * config.sample_time
    if x < 0.5 * MAX_OMEGA_T:
        return exc
    return InvalidInputError(
        "omega",
        f"the closed loop diverged at t = {getattr(exc, 'time', 0.0):.4g} s; Ω·T = {x:.3g} is "
        f"near the sampled servo's stability limit {MAX_OMEGA_T:g} (the plant's inertia is not "
        "the model's): lower omega",
    )


def check_timing(ts: float, h: float, base_delay: float, duration, settle) -> None:
    """The controller sample ``ts`` and the sensing's delay against the plant step ``h``
    [s], the run's ``duration`` and ``settle`` [s] against the sample."""
    if not is_multiple(ts, h):
        raise InvalidInputError(
            "sample_time",
            f"controller sample {ts:g} s must be a multiple of the plant step {h:g} s",
        )
    if not is_multiple(base_delay, h):
        raise InvalidInputError(
            "delay",
            f"sensor delay {base_delay:g} s must be a multiple of the plant step {h:g} s",
        )
    if not (np.isfinite(duration) and duration >= ts):
        raise InvalidInputError(
            "duration", f"must be at least one controller sample ({ts:g} s), got {duration}"
        )
    if settle is not None and not (
        isinstance(settle, (int, float)) and np.isfinite(settle) and 0 <= settle < duration
    ):
        raise InvalidInputError(
            "settle", f"must lie in [0, duration = {duration:g}) s, got {settle!r}"
        )
