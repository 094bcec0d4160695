"""The paper's six experiments (Figs. 4–9), their sweeps, and the side-by-side report.

Settings common to every run (the paper's, where it gives them): controller
sample 1 ms, servo frequency Ω = 60 1/s, critically damped PD on the
closed-form actuator mass matrix, gravity compensated in both PD-only and
PD+FF runs, feed-forward = the closed form (eqs. 1–19), base-sensor delay one
sample (1 ms: "at least 1 ms of delay"), an ideal plant (the controller's own
lumped model: no geometric or parametric error, no friction), plant step
0.5 ms. Choices the paper does not publish are in :data:`CHOICES`.
"""

from __future__ import annotations

import numpy as np

from itd_pin.description.params import RobotParams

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
    "plant_step": 5e-4,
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

DURATIONS = {"fig4": 1.0, "fig5": 3.0, "fig6": 3.0, "fig7": 3.0, "fig8": 3.0, "fig9": 1.5}
QUICK_DURATIONS = {"fig4": 0.5, "fig5": 1.5, "fig6": 1.5, "fig7": 1.5, "fig8": 1.5, "fig9": 0.8}
OMEGAS = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
QUICK_OMEGAS = (20.0, 40.0, 60.0)
DELAYS = tuple(k * 1e-3 for k in range(11))
QUICK_DELAYS = (0.0, 2e-3, 4e-3, 6e-3)


def run_case(case: dict, params: RobotParams | None = None, keep_series: bool = False) -> dict:
    """Run one closed-loop case; a pure function of its arguments (picklable, for executors).

    ``case`` keys: ``experiment`` (fig4..fig9), ``ff`` (feed-forward model),
    optional ``omega``, ``delay``, ``duration``, ``seed``.

    Returns:
        ``{"case", "transfer" (stimulus axis; None for fig9), "amplitude" (error
        amplitude on the stimulus axis [m or rad]), "status", "mean_m", "std_m"
        (fig9), "components_rms" (actuator 1, steady state), "result" (the
        SimulationResult when ``keep_series``)}``.
    """
    from itd_pin import motion
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.exceptions import ItdError
    from itd_pin.robot import Robot
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    exp = case["experiment"]
    robot = Robot(params or RobotParams.itd2())
    home = robot.params.tool_home_in_base
    delay = case.get("delay", COMMON["delay"])
    ctrl = ControllerConfig(
        omega=case.get("omega", COMMON["omega"]),
        feedforward=case["ff"],
        gravity_compensation=COMMON["gravity_compensation"],
        sample_time=COMMON["sample_time"],
    )
    plant = PlantConfig(strut_model=COMMON["plant_struts"], step=COMMON["plant_step"])
    duration = case.get("duration", DURATIONS[exp])
    if exp == "fig9":
        base = motion.tremor(seed=0)
        tool = motion.CirclePath(
            home, CHOICES["fig9_radius_m"], CHOICES["fig9_speed_m_s"], CHOICES["fig9_ramp_s"]
        )
        sensors = Sensors(BaseSensor.paper(delay))
        settle = 2.0 * CHOICES["fig9_ramp_s"]
    else:
        axis, amp, freq = STIMULI[exp]
        base = motion.sine(axis, amp, freq)
        tool = motion.StaticPose(home)
        sensors = Sensors(BaseSensor(delay=delay))
        settle = max(duration / 3.0, min(0.5, duration / 2.0))
    out = {"case": dict(case), "transfer": None, "amplitude": None, "status": "ok"}
    try:
        res = simulate(
            robot, base, tool, ctrl, sensors, plant, duration, seed=case.get("seed", 0),
            settle=settle, progress=False,
        )  # fmt: skip
    except ItdError as exc:
        out["status"] = f"{type(exc).__name__}: {exc}"
        return out
    if exp == "fig9":
        out["mean_m"], out["std_m"] = res.circle_error()
    else:
        axis, amp, freq = STIMULI[exp]
        out["amplitude"] = res.error_amplitude(axis, freq)
        out["transfer"] = out["amplitude"] / abs(amp)
    mask = res.steady()
    comps = res.ff_components
    out["components_rms"] = {k: float(np.sqrt(np.mean(v[mask, 0] ** 2))) for k, v in comps.items()}
    zero = np.zeros(mask.sum())

    def rms_of_sum(names):
        total = sum((comps[k][mask, 0] for k in names if k in comps), zero)
        return float(np.sqrt(np.mean(total**2)))

    out["velocity_rms"] = rms_of_sum(("coriolis", "centripetal"))  # actuator 1
    out["inertial_rms"] = rms_of_sum(("tool_inertial", "slider_inertial"))
    if keep_series:
        out["result"] = res
    return out


def _run_one(args):
    case, params, keep = args
    return run_case(case, params, keep)


def run_cases(cases: list[dict], params=None, executor="process", keep_series=False) -> list:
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


def experiment_cases(quick: bool = False) -> dict[str, list[dict]]:
    """Every case of the six experiments, keyed by experiment."""
    durations = QUICK_DURATIONS if quick else DURATIONS
    omegas = QUICK_OMEGAS if quick else OMEGAS
    delays = QUICK_DELAYS if quick else DELAYS
    cases: dict[str, list[dict]] = {}
    for exp in ("fig4", "fig5", "fig6", "fig9"):
        cases[exp] = [
            {"experiment": exp, "ff": ff, "duration": durations[exp]}
            for ff in ("none", "closed_form")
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
    return cases


def max_delay_for(errors: list[float | None], delays: list[float], limit: float) -> float | None:
    """Largest delay [s] whose error stays within ``limit`` (linear interpolation)."""
    best = None
    for k, (d, e) in enumerate(zip(delays, errors, strict=True)):
        if e is None:
            break
        if e <= limit:
            best = d
            continue
        if k > 0 and errors[k - 1] is not None and errors[k - 1] <= limit:
            e0, d0 = errors[k - 1], delays[k - 1]
            best = d0 + (limit - e0) / (e - e0) * (d - d0)
        break
    return None if best is None else float(best)


def collect(cases: dict[str, list[dict]], results: list) -> dict:
    """Turn the ordered results of :func:`experiment_cases` into the ``--json`` structure."""
    by_exp: dict[str, list] = {}
    k = 0
    for exp, cs in cases.items():
        by_exp[exp] = results[k : k + len(cs)]
        k += len(cs)
    ex: dict = {}
    for exp in ("fig4", "fig5", "fig6"):
        pd, ff = by_exp[exp]
        ex[exp] = {"pd": {"transfer": pd["transfer"]}, "ff": {"transfer": ff["transfer"]}}
    ff6 = by_exp["fig6"][1]  # RMS of (Coriolis + centripetal) over RMS of (tool + slider inertial)
    inertial, velocity = ff6.get("inertial_rms"), ff6.get("velocity_rms")
    ex["fig6"]["coriolis_centripetal_over_inertial"] = velocity / inertial if inertial else None
    r7 = by_exp["fig7"]
    ex["fig7"] = {
        "omega": [r["case"]["omega"] for r in r7[::2]],
        "pd": [r["amplitude"] for r in r7[::2]],
        "ff": [r["amplitude"] for r in r7[1::2]],
        "status": [r["status"] for r in r7],
    }
    r8 = by_exp["fig8"]
    delays = [r["case"]["delay"] for r in r8[::2]]
    ff8 = [r["amplitude"] for r in r8[1::2]]
    ex["fig8"] = {
        "delay_s": delays,
        "pd": [r["amplitude"] for r in r8[::2]],
        "ff": ff8,
        "max_delay_for_0p3mm_s": max_delay_for(ff8, delays, 0.3e-3),
    }
    pd9, ff9 = by_exp["fig9"]
    ex["fig9"] = {
        "pd": {"mean_m": pd9.get("mean_m"), "std_m": pd9.get("std_m")},
        "ff": {"mean_m": ff9.get("mean_m"), "std_m": ff9.get("std_m")},
    }
    return ex


def settings_record(quick: bool) -> dict:
    """The settings written next to the results."""
    p = RobotParams.itd2()
    return {
        **COMMON,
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
    "PAPER",
    "collect",
    "experiment_cases",
    "max_delay_for",
    "run_case",
    "run_cases",
    "settings_record",
]
