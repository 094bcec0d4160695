"""What the designer asks of a robot: :class:`Target` (validated), the criteria's settings.

Its defaults are the published hand-held instruments' figures: Micron's >= 15 dB over the
tremor band, its 4 mm x 4 mm cylinder of tip positions and its 0.25 N side load (Yang,
MacLachlan and Riviere, IEEE/ASME TMech 2015; Kim, Choi and Yang, ICRA 2021, ask 5 N); the
band and the design load follow Wells 2013 and Riviere 1997 (:mod:`itd_pin.design.load`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from itd_pin.control.controller import ControllerConfig
from itd_pin.design.load import ACTIVITY_RMS_M, DesignLoad, design_load
from itd_pin.design.sensing import Sensing
from itd_pin.exceptions import InvalidInputError

LOAD_RATE_HZ = 250.0
"""[Hz] the design load's sampling for the peaks: the sampled peak of a 12 Hz tone lies at most
``1 - cos(pi 12 / 250)`` = 1.1 % below the continuous one."""


def _positive(name: str, value, allow_none: bool = False, allow_zero: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidInputError(name, f"expected a number, got {value!r}")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(name, f"must be a finite number {bound}, got {value!r}")
    return v


@dataclass(frozen=True)
class Target:
    """What the designer asks of the robot (validated on construction).

    Attributes:
        attenuation_db: [dB] the tremor-band attenuation asked for (Micron's published
            >= 15 dB, TMech 2015).
        band_hz: ``(low, high)`` [Hz] the tremor band (6-12 Hz: Wells 2013's peak;
            Riviere 1997's 8-12 Hz physiological tremor inside it).
        workspace_radius_m: [m] radius of the cylinder of tip positions about the tip's
            home (Micron's 4 mm x 4 mm cylinder: 2 mm).
        workspace_height_m: [m] its height along the root's z-axis (4 mm).
        workspace_box_m: (3,) [m] half-widths of a box of tip positions instead of the
            cylinder (``None``: the cylinder).
        tilt_rad: [rad] tool tilt away from home at the volume's rim (outward, about the
            rim's tangent); must be 0 for a family that controls no tool rotation.
        stroke_margin: fraction of each actuator's stroke kept free at each end.
        min_conditioning: the smallest inverse condition number accepted (0..1).
        max_envelope_m: [m] the largest envelope diameter accepted (``None``: any).
        side_load_N: [N] the side load at the tip the actuators must hold (Micron's
            0.25 N; Kim, Choi and Yang, ICRA 2021: 5 N).
        max_force_N: [N] the largest actuator force accepted (``None``: the actuators'
            own limits).
        max_speed_m_s: [m/s] the largest actuator speed accepted (``None``: the limits).
        min_clearance_m: [m] the smallest strut-strut / strut-housing distance accepted.
        sensing: the base sensing (``None``: ideal, the base measured exactly ``delay_s``
            late; else a :class:`~itd_pin.design.sensing.Sensing`: the shipped estimator on
            an IMU and a tracker, :mod:`itd_pin.design._sensed`).
        omega_rad_s: [rad/s] the servo's bandwidth Ω (the PD gains, ``ControllerConfig``).
        sample_time_s: [s] the controller's sample time.
        delay_s: [s] the base measurement's latency (ideal sensing: one 1 ms sample).
        activity: the design load's (:func:`~itd_pin.design.load.design_load`):
            ``"acting"`` or ``"holding"``.
        load_duration_s: [s] the design load's record (peak forces and speeds).
        load_seed: the design load's seed.
    """

    attenuation_db: float = 15.0
    band_hz: tuple[float, float] = (6.0, 12.0)
    workspace_radius_m: float = 0.002
    workspace_height_m: float = 0.004
    workspace_box_m: tuple[float, float, float] | None = None
    tilt_rad: float = 0.0
    stroke_margin: float = 0.05
    min_conditioning: float = 0.05
    max_envelope_m: float | None = None
    side_load_N: float = 0.25
    max_force_N: float | None = None
    max_speed_m_s: float | None = None
    min_clearance_m: float = 0.0005
    sensing: Sensing | None = None
    omega_rad_s: float = 60.0
    sample_time_s: float = 1e-3
    delay_s: float = 1e-3
    activity: str = "acting"
    load_duration_s: float = 2.0
    load_seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.attenuation_db, bool) or not np.isfinite(
            _number("attenuation_db", self.attenuation_db)
        ):
            raise InvalidInputError(
                "attenuation_db", f"expected a finite number [dB], got {self.attenuation_db!r}"
            )
        try:
            band = tuple(float(b) for b in self.band_hz)
        except (TypeError, ValueError):
            raise InvalidInputError(
                "band_hz", f"expected (low, high) [Hz], got {self.band_hz!r}"
            ) from None
        if len(band) != 2 or not (0 < band[0] < band[1] < np.inf):
            raise InvalidInputError(
                "band_hz", f"expected 0 < low < high [Hz], got {self.band_hz!r}"
            )
        object.__setattr__(self, "band_hz", band)
        for name in ("workspace_radius_m", "workspace_height_m", "tilt_rad", "side_load_N"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), allow_zero=True))
        for name in ("max_envelope_m", "max_force_N", "max_speed_m_s"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), allow_none=True))
        object.__setattr__(
            self, "min_clearance_m", _positive("min_clearance_m", self.min_clearance_m, False, True)
        )
        if self.workspace_box_m is not None:
            box = np.asarray(self.workspace_box_m, dtype=float)
            if box.shape != (3,) or not np.all(np.isfinite(box)) or np.any(box < 0):
                raise InvalidInputError(
                    "workspace_box_m",
                    f"expected 3 finite half-widths >= 0 [m], got {self.workspace_box_m!r}",
                )
            object.__setattr__(self, "workspace_box_m", tuple(map(float, box)))
        if self.tilt_rad > np.pi / 4:
            raise InvalidInputError("tilt_rad", f"must lie in [0, pi/4] rad, got {self.tilt_rad}")
        margin = _positive("stroke_margin", self.stroke_margin, allow_zero=True)
        if margin >= 0.5:
            raise InvalidInputError(
                "stroke_margin", f"must lie in [0, 0.5) (a fraction of the stroke), got {margin}"
            )
        object.__setattr__(self, "stroke_margin", margin)
        cond = _positive("min_conditioning", self.min_conditioning, allow_zero=True)
        if cond > 1:
            raise InvalidInputError(
                "min_conditioning", f"must lie in [0, 1] (an inverse condition number), got {cond}"
            )
        object.__setattr__(self, "min_conditioning", cond)
        for name in ("omega_rad_s", "sample_time_s", "load_duration_s"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        try:
            self.controller()
        except InvalidInputError as exc:  # the sampled servo's own bound (Ω T < 1)
            raise InvalidInputError("omega_rad_s", exc.message) from None
        object.__setattr__(self, "delay_s", _positive("delay_s", self.delay_s, allow_zero=True))
        if self.activity not in ACTIVITY_RMS_M:
            raise InvalidInputError(
                "activity", f"expected one of {tuple(ACTIVITY_RMS_M)}, got {self.activity!r}"
            )
        if self.sensing is not None:
            if not isinstance(self.sensing, Sensing):
                raise InvalidInputError(
                    "sensing",
                    "expected None (ideal) or an itd_pin.design.sensing.Sensing, got "
                    f"{type(self.sensing).__name__}",
                )

    def controller(self) -> ControllerConfig:
        """The controller the criteria analyse: PD at :attr:`omega_rad_s` every
        :attr:`sample_time_s`, the chain's default feed-forward (Pinocchio's closed-loop ID)."""
        return ControllerConfig(omega=self.omega_rad_s, sample_time=self.sample_time_s)

    def load(self) -> DesignLoad:
        """The design load (:func:`~itd_pin.design.load.design_load`) of this target: built
        once per duration, seed and activity and shared (its sample arrays read-only), as
        every criterion of every design reads the same one."""
        try:
            return _shared_load(self.load_duration_s, self.load_seed, self.activity)
        except TypeError:  # an unhashable seed (a sequence numpy takes): not shared
            return design_load(
                self.load_duration_s, self.load_seed, self.activity, sample_rate_hz=LOAD_RATE_HZ
            )


@functools.lru_cache(maxsize=16)
def _shared_load(duration_s: float, seed: int, activity: str) -> DesignLoad:
    """:func:`design_load` at :data:`LOAD_RATE_HZ`, its sample arrays made read-only (the
    one instance is shared by every caller)."""
    load = design_load(duration_s, seed, activity, sample_rate_hz=LOAD_RATE_HZ)
    for arr in (load.times, load.positions, load.velocities, load.accelerations):
        arr.setflags(write=False)
    return load


def _number(name: str, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(name, f"expected a number, got {value!r}") from None


__all__ = ["LOAD_RATE_HZ", "Target"]
