"""``simulate``'s base sensing: ``--base-sensing`` and the IMU / tracker options
(docs/ESTIMATION.md)."""

from __future__ import annotations

import argparse

from itd_pin.cli._common import number
from itd_pin.control.sensing.grades import IMU_GRADES
from itd_pin.estimation.sensing import base_sensing_names

MAX_RATE = 1e5
"""[Hz] the highest --imu-rate and --tracker-rate (a run holds every sample: 1e20 Hz
cannot be allocated)."""

SENSING_FLAGS = {"tracker_position_noise": "--tracker-noise"}
"""The sensing's API arguments whose flag is not ``--`` + their name (the others, such as
``tracker_rate`` -> ``--tracker-rate``, :func:`~itd_pin.cli._common.in_cli_words` finds)."""


def base_sensing(args: argparse.Namespace, measured):
    """The ``--base-sensing`` choice with its sensor options."""
    from itd_pin.control.sensors import Imu, OpticalTracker
    from itd_pin.estimation import base_sensing

    tracker = OpticalTracker(
        rate=args.tracker_rate,
        latency=args.tracker_latency,
        position_noise=args.tracker_noise,
        orientation_noise=args.tracker_orientation_noise,
        dropout=args.tracker_dropout,
    )
    imu = Imu.grade(args.imu, rate=args.imu_rate)
    return base_sensing(args.base_sensing, measured, imu, tracker)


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
        default=100.0,
        help="[Hz] frame rate",
    )
    p.add_argument(
        "--tracker-latency",
        type=number(lo=0, hi=1, unit="s"),
        default=10e-3,
        help="[s] tracker latency (below the run's duration)",
    )
    p.add_argument(
        "--tracker-noise",
        type=number(lo=0, hi=1, unit="m"),
        default=0.05e-3,
        help="[m] position σ",
    )
    p.add_argument(
        "--tracker-orientation-noise",
        type=number(lo=0, hi=1, unit="rad"),
        default=0.5e-3,
        help="[rad] orientation σ",
    )
    p.add_argument(
        "--tracker-dropout",
        type=number(lo=0, hi=1, hi_open=True),
        default=0.01,
        help="dropped-frame probability",
    )
    p.add_argument("--imu", choices=IMU_GRADES, default="tactical", help="IMU grade")
    p.add_argument(
        "--imu-rate",
        type=number(lo=1, hi=MAX_RATE, unit="Hz"),
        default=1000.0,
        help="[Hz] IMU sample rate (its period divides the controller sample)",
    )
