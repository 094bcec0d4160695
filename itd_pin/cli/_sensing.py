"""``simulate``'s base sensing: ``--base-sensing`` and the IMU / tracker options
(docs/ESTIMATION.md)."""

from __future__ import annotations

import argparse

from itd_pin.cli._common import number
from itd_pin.control.sensing.grades import IMU_GRADES
from itd_pin.estimation.sensing import base_sensing_names
from itd_pin.exceptions import InvalidInputError

MAX_RATE = 1e5
"""[Hz] the highest --imu-rate and --tracker-rate (a run holds every sample: 1e20 Hz
cannot be allocated)."""

SENSING_FLAGS = {"tracker_position_noise": "--tracker-noise"}
"""The sensing's API arguments whose flag is not ``--`` + their name (the others, such as
``tracker_rate`` -> ``--tracker-rate``, :func:`~itd_pin.cli._common.in_cli_words` finds)."""


SENSING_OPTIONS = {  # dest: (flag, default)
    "delay": ("--delay", 1e-3),
    "noise": ("--noise", "none"),
    "tracker_rate": ("--tracker-rate", 100.0),
    "tracker_latency": ("--tracker-latency", 10e-3),
    "tracker_noise": ("--tracker-noise", 0.05e-3),
    "tracker_orientation_noise": ("--tracker-orientation-noise", 0.5e-3),
    "tracker_dropout": ("--tracker-dropout", 0.01),
    "imu": ("--imu", "tactical"),
    "imu_rate": ("--imu-rate", 1000.0),
}
"""The sensors' options and their defaults (``None`` in the parser: given or not)."""


def _build(args: argparse.Namespace, values: dict):
    """The ``--base-sensing`` member built from the sensor options ``values``."""
    from itd_pin.control.sensors import BaseSensor, Imu, OpticalTracker
    from itd_pin.estimation import base_sensing

    delay = values["delay"]
    measured = BaseSensor.paper(delay) if values["noise"] == "paper" else BaseSensor(delay)
    tracker = OpticalTracker(
        rate=values["tracker_rate"],
        latency=values["tracker_latency"],
        position_noise=values["tracker_noise"],
        orientation_noise=values["tracker_orientation_noise"],
        dropout=values["tracker_dropout"],
    )
    imu = Imu.grade(values["imu"], rate=values["imu_rate"])
    return base_sensing(args.base_sensing, measured, imu, tracker)


def _described(member) -> str:
    import json

    return json.dumps(member.settings(), sort_keys=True, default=repr)


def base_sensing(args: argparse.Namespace):
    """The ``--base-sensing`` choice with its sensor options; an option the chosen member
    ignores is refused: one whose value, set back to its default, leaves the member's own
    :meth:`~itd_pin.control.sensing.protocol.BaseSensing.settings` unchanged (no member
    named here: ``--tracker-rate`` with ``measured``, ``--delay`` with ``tracker``).

    Raises:
        InvalidInputError: About the option the chosen member ignores.
    """
    given = {d: getattr(args, d) for d in SENSING_OPTIONS if getattr(args, d) is not None}
    values = {d: default for d, (_, default) in SENSING_OPTIONS.items()} | given
    member = _build(args, values)
    described = _described(member)
    for dest, value in given.items():
        flag, default = SENSING_OPTIONS[dest]
        if value != default and _described(_build(args, {**values, dest: default})) == described:
            raise InvalidInputError(
                flag, f"has no effect on --base-sensing {args.base_sensing}: drop it"
            )
    for dest, value in values.items():
        setattr(args, dest, value)
    return member


def sensing_options(p: argparse.ArgumentParser) -> None:
    """``--base-sensing`` and the IMU / tracker options (docs/ESTIMATION.md)."""
    p.add_argument(
        "--base-sensing",
        choices=base_sensing_names(),
        default="measured",
        help="base state for the controller: true (ideal), delayed true with --delay/--noise "
        "(measured, the default), optical tracker alone, or IMU + tracker Kalman filter",
    )
    p.add_argument(
        "--tracker-rate",
        type=number(lo=1, hi=MAX_RATE, unit="Hz"),
        default=None,
        help="[Hz] frame rate (default 100)",
    )
    p.add_argument(
        "--tracker-latency",
        type=number(lo=0, hi=1, unit="s"),
        default=None,
        help="[s] tracker latency (below the run's duration; default 0.01)",
    )
    p.add_argument(
        "--tracker-noise",
        type=number(lo=0, hi=1, unit="m"),
        default=None,
        help="[m] position σ (default 5e-5)",
    )
    p.add_argument(
        "--tracker-orientation-noise",
        type=number(lo=0, hi=1, unit="rad"),
        default=None,
        help="[rad] orientation σ (default 5e-4)",
    )
    p.add_argument(
        "--tracker-dropout",
        type=number(lo=0, hi=1, hi_open=True),
        default=None,
        help="dropped-frame probability (default 0.01)",
    )
    p.add_argument("--imu", choices=IMU_GRADES, default=None, help="IMU grade (default tactical)")
    p.add_argument(
        "--imu-rate",
        type=number(lo=1, hi=MAX_RATE, unit="Hz"),
        default=None,
        help="[Hz] IMU sample rate (its period divides the controller sample; default 1000)",
    )
