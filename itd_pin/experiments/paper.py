"""The paper's six experiments (Figs. 4–9), their sweeps, and the side-by-side report.

Settings common to every run (the paper's, where it gives them): controller
sample 1 ms, servo frequency Ω = 60 1/s, critically damped PD on the
closed-form actuator mass matrix, gravity compensated in both PD-only and
PD+FF runs, feed-forward = the closed form (eqs. 1–19), base-sensor delay one
sample (1 ms: "at least 1 ms of delay"), an ideal plant (the controller's own
lumped model: no geometric or parametric error, no friction), plant step
0.5 ms. Choices the paper does not publish are in :data:`CHOICES`. The results read into
the ``--json`` structure (:func:`collect`) are :mod:`itd_pin.experiments.paper_results`'s.
(Over 500 lines: the paper's settings, the timing profiles they run under and the cases
of its six experiments are one specification; the reading of the results is apart.)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.experiments.paper_results import collect, max_delay_for
from itd_pin.experiments.timing import RATES
from itd_pin.numerics.formulations import DOCUMENTS_FORMULATION
from itd_pin.robots.itd2.params import RobotParams

if TYPE_CHECKING:
    from collections.abc import Sequence

    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensing.measured import BaseSensor
    from itd_pin.control.sensing.protocol import BaseSensing
    from itd_pin.experiments.executor import DaskClient
    from itd_pin.motion import CirclePath
    from itd_pin.simulation.result import SimulationResult

PAPER = {
    "fig4": {"pd": {"transfer": 0.3}, "ff": {"transfer": 0.06}},
    "fig5": {"pd": {"transfer": 6e-3}, "ff": {"transfer": 6.5e-5}},
    "fig6": {"coriolis_centripetal_over_inertial": "of the order of 1 (same range)"},
    "fig7": {"trend": "error falls as Omega rises; FF below PD throughout"},
    "fig8": {"max_delay_for_0p3mm_s": 3e-3},
    "fig9": {
        "pd": {"mean_m": 0.35e-3, "std_m": 0.051e-3},
        "ff": {"mean_m": 0.10e-3, "std_m": 0.052e-3},
    },
}
"""The published numbers (``../shared/paper/RESULTS.md``)."""

COMMON = {
    "omega": 60.0,
    "delay": 1e-3,
    "sample_time": 1e-3,
    "plant_step": 1e-3,
    "plant_struts": "lumped",
    "gravity_compensation": True,
}

STIMULI = {
    "fig4": ("x", 1e-3, 12.0),
    "fig5": ("x", 20e-3, 1.0),
    "fig6": ("rx", float(np.deg2rad(2.0)), 1.0),
    "fig7": ("x", 20e-3, 1.0),
    "fig8": ("x", 20e-3, 1.0),
}

CHOICES = {
    "fig8_stimulus": "1 Hz, 20 mm (the captions of Figs. 7 and 8; the text says 1 mm)",
    "fig9_radius_m": 0.01,
    "fig9_speed_m_s": 0.1,
    "fig9_ramp_s": 0.1,
    "fig9_base_motion": "physiological tremor (itd_pin.motion.tremor, seed 0, default RMS)",
    "fig9_sensor_noise": "white, sigma 0.17 mm/s^2 on acceleration and 0.17 rad/s on angular rate",
}
"""Choices where the paper is silent, fixed once."""


@dataclass(frozen=True)
class Profile:
    """A timing structure of the loop and the slider mass calibrated to Fig. 4 under it.

    Attributes:
        name: ``"paper"``, ``"device"`` or a fit's label.
        sensor_delay: [s] the base sensor's latency (Fig. 8 sweeps it).
        reference_delay, feedforward_delay: [s] the paths' own latencies
            (:class:`~itd_pin.control.controller.ControllerConfig`).
        gravity_path, hold: as in ``ControllerConfig``.
        slider_mass: [kg] every slider's mass (the one calibrated number).
        computation_delay: [s] from the measurements to the force they give
            (``ControllerConfig.computation_delay``; a whole number of samples).
        rates: where the controller's base rates come from
            (:data:`itd_pin.experiments.timing.RATES`: the sensor's, or backward
            differences of the measured pose).
    """

    name: str
    sensor_delay: float = 1e-3
    reference_delay: float = 0.0
    feedforward_delay: float = 0.0
    gravity_path: str = "feedforward"
    hold: str = "zoh"
    slider_mass: float = 0.25
    computation_delay: float = 0.0
    rates: str = "sensed"

    def __post_init__(self) -> None:
        self.controller("none")  # validates the timing fields
        if self.rates not in RATES:
            raise InvalidInputError("rates", f"expected one of {RATES}, got {self.rates!r}")
        if not (np.isfinite(self.slider_mass) and self.slider_mass > 0):
            raise InvalidInputError("slider_mass", f"must be > 0 kg, got {self.slider_mass}")
        if not (np.isfinite(self.sensor_delay) and self.sensor_delay >= 0):
            raise InvalidInputError("sensor_delay", f"must be >= 0 s, got {self.sensor_delay}")

    def controller(self, feedforward: str, omega: float = 60.0) -> ControllerConfig:
        """The :class:`ControllerConfig` of this profile."""
        from itd_pin.control.controller import ControllerConfig

        return ControllerConfig(
            omega=omega,
            feedforward=feedforward,
            gravity_compensation=COMMON["gravity_compensation"],
            sample_time=COMMON["sample_time"],
            reference_delay=self.reference_delay,
            feedforward_delay=self.feedforward_delay,
            gravity_path=self.gravity_path,
            hold=self.hold,
            computation_delay=self.computation_delay,
        )

    @property
    def realisable(self) -> bool:
        """Whether a 1 kHz device could run this loop: no path reads a measurement younger
        than the sensor's latency of at least one sample (the paper's "at least 1 ms"; every
        path goes through the sensor, so the sensor's delay is that bound), and the rates are
        ones a device computes (backward differences of the measured pose, not the exact
        twist and acceleration)."""
        ts = COMMON["sample_time"]
        return self.sensor_delay >= ts * (1 - 1e-9) and self.rates == "differenced"

    def params(self) -> RobotParams:
        """``RobotParams.itd2()`` with this profile's slider mass."""
        base = RobotParams.itd2()
        if np.all(base.slider_masses == self.slider_mass):
            return base
        return base.with_slider_mass(self.slider_mass)

    def with_mass(self, slider_mass: float) -> Profile:
        """This profile with another slider mass [kg]."""
        return dataclasses.replace(self, slider_mass=float(slider_mass))

    def as_dict(self) -> dict:
        """The profile's fields as a plain dict (``computation_delay`` and ``rates`` only
        where they are not their defaults, so a record of a profile without them reads as
        before; :func:`profile` takes either)."""
        out = dataclasses.asdict(self)
        for name in ("computation_delay", "rates"):
            if out[name] == _DEFAULTS[name]:
                del out[name]
        return out

    def describe(self) -> str:
        """One line: every path's delay in samples, the hold and the gravity path (and the
        computation delay and differenced rates where there are)."""
        ts = COMMON["sample_time"]
        text = (
            f"sensor {self.sensor_delay / ts:g} + reference {self.reference_delay / ts:g}"
            f" / feed-forward {self.feedforward_delay / ts:g} samples, hold {self.hold},"
            f" gravity from the {self.gravity_path} path"
        )
        if self.computation_delay:
            text += f", computation {self.computation_delay / ts:g} sample(s)"
        if self.rates == "differenced":
            text += ", rates by backward differences"
        return text

    def base_sensing(self, sensor: BaseSensor) -> BaseSensing:
        """The base sensing of this profile around ``sensor``: the sensor itself, or
        (``rates="differenced"``) its pose differenced
        (:class:`~itd_pin.experiments.timing_sensing.DifferencedBase`)."""
        if self.rates == "differenced":
            from itd_pin.experiments.timing_sensing import DifferencedBase

            return DifferencedBase(sensor)
        return sensor


_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Profile)}


DEVICE = Profile("device", sensor_delay=1e-3)
"""Every measurement of the base one sample late (the sensor's latency), forces held, and
the slider mass calibrated under it (250 g). Its rates are the sensor's exact twist and
acceleration, so it is not :attr:`Profile.realisable`; the fit's best realisable structure
(``docs/reproduction/fit.json``) differences the pose instead."""

PAPER_PROFILE = Profile(
    "paper",
    sensor_delay=0.0,
    reference_delay=0.0,
    feedforward_delay=2e-3,
    gravity_path="reference",
    hold="compensated",
    slider_mass=0.415,
)
"""The timing structure that fits the paper best (``itd-pin reproduce --fit-timing``,
``docs/reproduction/fit.json``) with its recalibrated slider mass."""

PROFILES = {"paper": PAPER_PROFILE, "device": DEVICE}


def profile(name_or_dict: str | dict | Profile) -> Profile:
    """A :class:`Profile` from its name (``"paper"``, ``"device"``) or its ``as_dict()``."""
    if isinstance(name_or_dict, Profile):
        return name_or_dict
    if isinstance(name_or_dict, dict):
        return Profile(**name_or_dict)
    if name_or_dict not in PROFILES:
        raise InvalidInputError(
            "profile", f"expected one of {tuple(PROFILES)}, got {name_or_dict!r}"
        )
    return PROFILES[name_or_dict]


DURATIONS = {"fig4": 1.0, "fig5": 3.0, "fig6": 3.0, "fig7": 3.0, "fig8": 3.0, "fig9": 1.5}
QUICK_DURATIONS = {"fig4": 0.5, "fig5": 1.5, "fig6": 1.5, "fig7": 1.5, "fig8": 1.5, "fig9": 0.8}
OMEGAS = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
QUICK_OMEGAS = (20.0, 40.0, 60.0)
DELAYS = tuple(k * 1e-3 for k in range(11))
QUICK_DELAYS = (0.0, 2e-3, 4e-3, 6e-3)


def _scenario(case: dict, robot, prof, exp: str, duration: float) -> tuple:
    """One case's base motion, tool path, sensors and settling time [s] (``run_case``'s set-up)."""
    from itd_pin import motion
    from itd_pin.control.sensors import BaseSensor, Sensors

    home = robot.params.tool_home_in_base
    delay = case.get("delay", prof.sensor_delay)
    if exp == "fig9":
        base = motion.tremor(seed=0)
        tool = motion.CirclePath(
            home, CHOICES["fig9_radius_m"], CHOICES["fig9_speed_m_s"], CHOICES["fig9_ramp_s"]
        )
        sensor = BaseSensor.paper(delay)
        if "gyro_noise" in case:  # another reading of the paper's rotational sigma
            sensor = BaseSensor(delay, sensor.accel_noise, float(case["gyro_noise"]))
        sensors = Sensors(prof.base_sensing(sensor))
        settle = 2.0 * CHOICES["fig9_ramp_s"]
    else:
        axis, amp, freq = STIMULI[exp]
        amp = case.get("amplitude", amp)
        base = motion.sine(axis, amp, freq)
        if case.get("pivot_height") is not None:  # rotate about a pivot above the sliders
            from itd_pin.experiments.rotation import pivot_point

            base = motion.Pivoted(base, pivot_point(robot, case["pivot_height"]))
        tool = motion.StaticPose(home)
        sensors = Sensors(prof.base_sensing(BaseSensor(delay=delay)))
        settle = max(duration / 3.0, min(0.5, duration / 2.0))
    return base, tool, sensors, settle


def _measure(out: dict, res, case: dict, tool, robot) -> None:
    """Add one run's measurements to ``out`` (``run_case``'s result; keys as documented there)."""
    from itd_pin.motion import AXES

    exp = case["experiment"]
    if exp == "fig9":
        out["mean_m"], out["std_m"] = res.circle_error()
        out["circle"] = circle_errors(res, tool, robot.params.drill_length)
    else:
        axis, amp, freq = STIMULI[exp]
        amp = case.get("amplitude", amp)
        out["amplitude"] = res.error_amplitude(axis, freq)
        out["transfer"] = out["amplitude"] / abs(amp)
        k = AXES.index(axis)
        err = res.tool_error[res.steady(), k]
        out["rms"] = float(np.sqrt(np.mean(err**2)))
        out["peak"] = float(np.abs(err).max())
    mask = res.steady()
    comps = res.ff_components
    out["components_rms"] = {k: float(np.sqrt(np.mean(v[mask, 0] ** 2))) for k, v in comps.items()}
    zero = np.zeros(mask.sum())

    def rms_of_sum(names):
        total = sum((comps[k][mask, 0] for k in names if k in comps), zero)
        return float(np.sqrt(np.mean(total**2)))

    out["velocity_rms"] = rms_of_sum(("coriolis", "centripetal"))  # actuator 1
    out["velocity_normal_rms"] = rms_of_sum(("coriolis", "centripetal", "normal"))
    out["inertial_rms"] = rms_of_sum(("tool_inertial", "slider_inertial"))


def run_case(case: dict, params: RobotParams | None = None, keep_series: bool = False) -> dict:
    """Run one closed-loop case; a pure function of its arguments (picklable, for executors).

    ``case`` keys: ``experiment`` (fig4..fig9), ``ff`` (feed-forward model),
    optional ``omega``, ``delay`` (the sensor's), ``duration``, ``seed``, ``amplitude``,
    ``pivot_height`` (fig6: [m] of the rotation axis above the slider joints; default the
    base origin), ``gyro_noise`` (fig9), ``profile``
    (a :class:`Profile`'s name or ``as_dict()``; default ``"device"``, whose slider
    mass is used unless ``params`` is given).

    Returns:
        ``{"case", "transfer" (stimulus axis; None for fig9), "amplitude" (error
        amplitude on the stimulus axis [m or rad]), "status", "mean_m", "std_m"
        (fig9), "components_rms" (actuator 1, steady state), "result" (the
        SimulationResult when ``keep_series``)}``.
    """
    from itd_pin.exceptions import ItdError
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    exp = case["experiment"]
    prof = profile(case.get("profile", "device"))
    robot = Robot(params or prof.params())
    ctrl = prof.controller(case["ff"], case.get("omega", COMMON["omega"]))
    plant = PlantConfig(
        chain_options={"strut_model": COMMON["plant_struts"]},
        step=COMMON["plant_step"],
        formulation=DOCUMENTS_FORMULATION,
    )
    duration = case.get("duration", DURATIONS[exp])
    base, tool, sensors, settle = _scenario(case, robot, prof, exp, duration)
    out = {"case": dict(case), "transfer": None, "amplitude": None, "status": "ok"}
    try:
        res = simulate(
            robot, base, tool, ctrl, sensors, plant, duration, seed=case.get("seed", 0),
            settle=settle, progress=False,
        )  # fmt: skip
    except ItdError as exc:
        out["status"] = f"{type(exc).__name__}: {exc}"
        return out
    _measure(out, res, case, tool, robot)
    if keep_series:
        out["result"] = res
    return out


def circle_errors(res: SimulationResult, path: CirclePath, drill_length: float) -> dict:
    """Fig. 9's readings of the circle test, at the tool centre and at the drill tip.

    ``unsigned``: mean and std of the distance from the circle (the paper's "mean
    pose error", as :meth:`SimulationResult.circle_error`); ``signed``: of the
    in-plane radius error (outside > 0). The drill tip's circle is the tool's,
    moved by the drill along the tool's fixed desired axis.
    """
    mask = res.steady()
    rot = res.tool_in_world[mask, :3, :3]
    centre = res.tool_in_world[mask, :3, 3]
    offset = path.start[:3, 2] * drill_length  # desired tip - desired centre (fixed axes)
    tip = centre + rot[:, :, 2] * drill_length - offset
    normal = path.start[:3, 2]
    out = {}
    for name, pts in (("centre", centre), ("tip", tip)):
        d = pts - path.center_point
        axial = d @ normal
        radial = np.linalg.norm(d - np.outer(axial, normal), axis=1) - path.radius
        dist = np.hypot(radial, axial)
        out[name] = {
            "unsigned_mean_m": float(dist.mean()),
            "unsigned_std_m": float(dist.std()),
            "signed_mean_m": float(radial.mean()),
            "signed_std_m": float(radial.std()),
        }
    return out


def _run_one(args):
    case, params, keep = args
    return run_case(case, params, keep)


def run_cases(
    cases: list[dict],
    params: RobotParams | None = None,
    executor: str | DaskClient = "process",
    keep_series: bool = False,
) -> list:
    """Run cases in order through an executor; results are identical whichever ran them.

    Args:
        cases: list of ``run_case`` arguments.
        params: robot parameters (default :meth:`RobotParams.itd2`).
        executor: ``"serial"``, ``"process"`` (a local pool on every core) or a
            ``dask.distributed.Client``.
        keep_series: also return the time series.
    """
    from itd_pin.experiments.executor import map_jobs

    return map_jobs(_run_one, [(c, params, keep_series) for c in cases], executor)


PIVOT_HEIGHTS = (-0.5, -0.1, -0.044, 0.03, 0.15, 0.5)
"""[m] Fig. 6 rotation axes above the slider joints simulated for the ratio plot (−0.044:
the base origin, the default; ±0.5 m: where the ratio with the struts' normal term nears 1)."""
QUICK_PIVOT_HEIGHTS = (-0.1, 0.03)

FIG9_SEEDS = 5
"""Noise seeds of the circle test (mean ± std over them); seed 0 is the headline run."""
QUICK_FIG9_SEEDS = 2


def experiment_cases(
    quick: bool = False, prof: Profile | str = "device", pivot_height: float | None = None
) -> dict[str, list[dict]]:
    """Every case of the six experiments under a profile, keyed by experiment.

    ``pivot_height`` [m]: Fig. 6's rotation axis above the slider joints (default: the
    base origin)."""
    durations = QUICK_DURATIONS if quick else DURATIONS
    omegas = QUICK_OMEGAS if quick else OMEGAS
    delays = QUICK_DELAYS if quick else DELAYS
    pdict = profile(prof).as_dict()
    cases: dict[str, list[dict]] = {}
    for exp in ("fig4", "fig5", "fig6", "fig9"):
        cases[exp] = [
            {"experiment": exp, "ff": ff, "duration": durations[exp]}
            for ff in ("none", "closed_form")
        ]
    for c in cases["fig6"]:
        c["pivot_height"] = pivot_height
    cases["fig6_pivot"] = [
        {
            "experiment": "fig6",
            "ff": "closed_form",
            "duration": durations["fig6"],
            "pivot_height": h,
        }
        for h in (QUICK_PIVOT_HEIGHTS if quick else PIVOT_HEIGHTS)
    ]
    cases["fig9_seeds"] = [
        {"experiment": "fig9", "ff": ff, "duration": durations["fig9"], "seed": seed}
        for ff in ("none", "closed_form")
        for seed in range(1, QUICK_FIG9_SEEDS if quick else FIG9_SEEDS)
    ]
    cases["fig7"] = [
        {"experiment": "fig7", "ff": ff, "omega": w, "duration": durations["fig7"]}
        for w in omegas
        for ff in ("none", "closed_form")
    ]
    cases["fig8"] = [
        {"experiment": "fig8", "ff": ff, "delay": d, "duration": durations["fig8"]}
        for d in delays
        for ff in ("none", "closed_form")
    ]
    cases["fig9_mrad"] = [  # the σ_rot = 0.17 mrad/s reading, seed 0
        {"experiment": "fig9", "ff": ff, "duration": durations["fig9"], "gyro_noise": 0.17e-3}
        for ff in ("none", "closed_form")
    ]
    for cs in cases.values():
        for c in cs:
            c["profile"] = pdict
    return cases


def fig7_model(prof: Profile | str, omegas: Sequence[float]) -> dict:
    """The timing model's Fig. 7 (error amplitude [m] against Ω) for a profile."""
    from itd_pin.experiments import timing
    from itd_pin.robots.itd2.robot import Robot

    prof = profile(prof)
    robot = Robot(prof.params())
    share, gamma = timing.slider_share(robot), timing.gravity_stiffness(robot)
    _, amp, freq = STIMULI["fig7"]
    out: dict = {"pd_model": [], "ff_model": []}
    for w in omegas:
        for key, ff in (("pd_model", "none"), ("ff_model", "closed_form")):
            lags = timing.path_lags(prof.controller(ff, float(w)), prof.sensor_delay, prof.rates)
            out[key].append(abs(timing.transfer_estimate(freq, w, share, gamma, lags)) * amp)
    return out


def settings_record(quick: bool, prof: Profile | str = "device") -> dict:
    """The settings written next to the results."""
    prof = profile(prof)
    p = prof.params()
    return {
        **COMMON,
        "delay": prof.sensor_delay,
        "profile": prof.as_dict(),
        "quick": quick,
        "durations_s": QUICK_DURATIONS if quick else DURATIONS,
        "stimuli": {
            k: {"axis": a, "amplitude": amp, "frequency_hz": f}
            for k, (a, amp, f) in STIMULI.items()
        },
        "choices": CHOICES,
        "feedforward": "closed_form",
        "slider_mass_kg": float(p.slider_masses[0]),
        "tool_mass_kg": p.tool_mass,
    }


__all__ = [
    "CHOICES",
    "COMMON",
    "DEVICE",
    "PAPER",
    "PAPER_PROFILE",
    "PROFILES",
    "Profile",
    "circle_errors",
    "collect",
    "experiment_cases",
    "fig7_model",
    "max_delay_for",
    "profile",
    "run_case",
    "run_cases",
    "settings_record",
]
