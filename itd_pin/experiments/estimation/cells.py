"""The study's cells: its settings, the (sensing, scenario) jobs, one cell's closed-loop run
and the findings drawn from the cells."""

from __future__ import annotations

import math

SINES = {1.0: 20e-3, 5.0: 2e-3, 8.0: 1e-3, 12.0: 1e-3}
"""Stimulus frequency [Hz] -> amplitude [m] (x): Fig. 5's 20 mm at 1 Hz, Fig. 4's 1 mm at 12 Hz."""
LATENCIES = (1e-3, 3e-3, 10e-3, 30e-3)
QUICK_LATENCIES = (10e-3,)
GRADES = ("consumer", "tactical")
TRACKER_RATE = 100.0
DURATIONS = {"sine_1": 2.0, "sine": 1.0, "circle": 1.5}
QUICK_DURATIONS = {"sine_1": 1.5, "sine": 0.5, "circle": 0.8}
SEED = 0
SENSITIVITY_FACTOR = 4.0
"""Factor by which the sensitivity rows worsen each figure that lacks a primary source."""
SENSITIVITY = (
    # (row name, kind, IMU grade, IMU fields multiplied by SENSITIVITY_FACTOR, tracker rate [Hz])
    ("tracker 10 ms at 60 Hz", "tracker", None, (), 60.0),
    ("estimator tactical 10 ms at 60 Hz", "estimator", "tactical", (), 60.0),
    (
        "estimator tactical 10 ms, accel noise ×4",
        "estimator",
        "tactical",
        ("accel_noise_density",),
        None,
    ),
    (
        "estimator consumer 10 ms, accel noise ×4",
        "estimator",
        "consumer",
        ("accel_noise_density",),
        None,
    ),
    (
        "estimator consumer 10 ms, gyro instability ×4",
        "estimator",
        "consumer",
        ("gyro_bias_walk",),
        None,
    ),
)
"""Rows that check the findings do not hinge on a figure we could not confirm from a primary
source (docs/ESTIMATION.md, "Sensitivity"): the tracker's rate, the tactical IMU's velocity random
walk, and the consumer IMU's gyro instability and accelerometer noise, each made 4× worse (sensor
and filter alike: a user would tune the filter to their sensor's datasheet)."""
SENSITIVITY_SCENARIOS = ("sine_1", "sine_12")


def sensings(quick: bool = False) -> list[dict]:
    """The sensing rows: ``{"name", "kind", "latency_s", "imu"}``."""
    rows = [
        {"name": "ideal", "kind": "ideal", "latency_s": 0.0, "imu": None},
        {"name": "measured (1 ms)", "kind": "measured", "latency_s": 1e-3, "imu": None},
    ]
    for lat in QUICK_LATENCIES if quick else LATENCIES:
        ms = f"{lat * 1e3:g} ms"
        rows.append({"name": f"tracker {ms}", "kind": "tracker", "latency_s": lat, "imu": None})
        for grade in GRADES:
            rows.append(
                {
                    "name": f"estimator {grade} {ms}",
                    "kind": "estimator",
                    "latency_s": lat,
                    "imu": grade,
                }
            )
    return rows


def scenarios() -> list[str]:
    """``sine_<f>`` for each stimulus frequency, then ``circle``, then ``still`` (the hand
    at rest: the tool error is then the noise floor the sensing sets)."""
    return [f"sine_{f:g}" for f in SINES] + ["circle", "still"]


def sensitivity_rows() -> list[dict]:
    """The sensitivity rows (:data:`SENSITIVITY`) as sensing rows with their changes."""
    return [
        {
            "name": name,
            "kind": kind,
            "latency_s": 10e-3,
            "imu": grade,
            "imu_scaled": list(fields),
            "tracker_rate_hz": rate,
            "sensitivity": True,
        }
        for name, kind, grade, fields, rate in SENSITIVITY
    ]


def jobs(quick: bool = False, robot: str | dict | None = None) -> list[dict]:
    """Every (sensing, scenario) cell, then the sensitivity cells (``robot``: another
    hand-held robot than the ITD II, a :func:`~itd_pin.experiments.chain_fidelity.load`
    spec, in each job as ``"robot"``)."""
    durations = QUICK_DURATIONS if quick else DURATIONS

    def duration(sc):
        return durations["circle"] if sc == "circle" else durations.get(sc, durations["sine"])

    out = [
        {**r, "scenario": sc, "duration": duration(sc)}
        for r in sensings(quick)
        for sc in scenarios()
    ]
    out += [
        {**r, "scenario": sc, "duration": duration(sc)}
        for r in sensitivity_rows()
        for sc in SENSITIVITY_SCENARIOS
    ]
    if robot is not None:
        out = [{**job, "robot": robot} for job in out]
    return out


def _robot_and_home(spec: str | dict | None):
    """``(system, (4, 4) tool home in the root)``: the ITD II (``spec`` ``None``), else the
    chain of ``spec`` (:func:`~itd_pin.experiments.chain_fidelity.load`) with its tool at
    its reference assembly."""
    if spec is None:
        from itd_pin.robots.itd2.robot import Robot

        robot = Robot.itd2()
        return robot, robot.params.tool_home_in_base
    from itd_pin.experiments.chain_fidelity import load

    chain = load(spec)
    return chain, chain.tool_pose(chain.q_reference)


def run_cell(job: dict) -> dict:
    """One cell: a pure function of ``job`` (picklable)."""
    from itd_pin import motion
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import Imu, OpticalTracker, Sensors
    from itd_pin.estimation import base_sensing
    from itd_pin.exceptions import ItdError
    from itd_pin.numerics.formulations import DOCUMENTS_FORMULATION
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    robot, home = _robot_and_home(job.get("robot"))
    sc = job["scenario"]
    if sc == "circle":
        base = motion.tremor(seed=SEED)
        tool = motion.CirclePath(home, 0.01, 0.1, 0.1)
        settle = 0.2
    elif sc == "still":
        base, tool, settle = motion.StaticPose(), motion.StaticPose(home), None
    else:
        freq = float(sc.split("_")[1])
        base, tool, settle = motion.sine("x", SINES[freq], freq), motion.StaticPose(home), None
    tracker = OpticalTracker(
        rate=job.get("tracker_rate_hz") or TRACKER_RATE, latency=job["latency_s"]
    )
    imu = Imu.grade(job["imu"]) if job["imu"] else None
    if imu is not None and job.get("imu_scaled"):
        imu = Imu.grade(
            job["imu"],
            **{k: SENSITIVITY_FACTOR * getattr(imu, k) for k in job["imu_scaled"]},
        )
    sensing = base_sensing(job["kind"], imu=imu, tracker=tracker)
    cell = {k: job[k] for k in ("name", "kind", "latency_s", "imu", "scenario", "duration")}
    for k in ("imu_scaled", "tracker_rate_hz", "sensitivity"):
        if k in job:
            cell[k] = job[k]
    cell["status"] = "ok"
    try:
        res = simulate(
            robot,
            base,
            tool,
            ControllerConfig(ff_lead=0.5e-3),
            Sensors(sensing),
            PlantConfig(step=1e-3, formulation=DOCUMENTS_FORMULATION),
            job["duration"],
            seed=SEED,
            settle=settle,
            progress=False,
        )
    except ItdError as exc:
        cell["status"] = f"{type(exc).__name__}: {exc}"
        return cell
    if sc == "circle":
        cell["circle_mean_m"], cell["circle_std_m"] = res.circle_error()
    elif sc == "still":
        pass
    else:
        cell["transfer"] = res.transfer_factor()
        cell["transfer_db"] = 20.0 * math.log10(cell["transfer"])
        cell["error_amplitude_m"] = cell["transfer"] * SINES[float(sc.split("_")[1])]
    cell["rms_m"] = res.rms_m()  # broadband, after the settling (the run's first third)
    return cell


def _cell(res: dict, name: str, scenario: str) -> dict | None:
    for c in res["cells"]:
        if c["name"] == name and c["scenario"] == scenario and c["status"] == "ok":
            return c
    return None


def findings(res: dict) -> dict:
    """The numbers the issue asks about, from the cells."""
    out = {}
    ms = "10 ms"
    est, trk = (
        _cell(res, f"estimator tactical {ms}", "sine_12"),
        _cell(res, f"tracker {ms}", "sine_12"),
    )
    if est and trk:
        out["gain_over_tracker_12hz_db"] = trk["transfer_db"] - est["transfer_db"]
        out["rms_gain_over_tracker_12hz_db"] = 20.0 * math.log10(trk["rms_m"] / est["rms_m"])
    e1 = _cell(res, f"estimator tactical {ms}", "sine_1")
    if e1:
        floor = SINES[1.0] * 2 * math.pi * 1.0 * 10e-3
        out["error_1hz_m"] = e1["error_amplitude_m"]
        out["latency_floor_1hz_m"] = floor
    lats = res["settings"]["latencies_s"]
    for grade in GRADES:
        vals = [_cell(res, f"estimator {grade} {x * 1e3:g} ms", "sine_12") for x in lats]
        tr = [_cell(res, f"tracker {x * 1e3:g} ms", "sine_12") for x in lats]
        if len(lats) > 1 and all(vals) and all(tr):
            out[f"latency_spread_12hz_db_{grade}"] = [
                min(v["transfer_db"] for v in vals),
                max(v["transfer_db"] for v in vals),
            ]
            out["latency_spread_12hz_db_tracker"] = [
                min(v["transfer_db"] for v in tr),
                max(v["transfer_db"] for v in tr),
            ]
    circ = {
        n: _cell(res, n, "circle")
        for n in ("measured (1 ms)", f"tracker {ms}", f"estimator tactical {ms}")
    }
    if all(circ.values()):
        out["circle_mean_m"] = {n: c["circle_mean_m"] for n, c in circ.items()}
    out.update(_broadband_findings(res, ms))
    sens = []
    for row in sensitivity_rows():
        if row["kind"] != "estimator":
            continue
        alone = "tracker 10 ms at 60 Hz" if row["tracker_rate_hz"] else f"tracker {ms}"
        e12, t12 = _cell(res, row["name"], "sine_12"), _cell(res, alone, "sine_12")
        e1 = _cell(res, row["name"], "sine_1")
        if e12 and t12 and e1:
            sens.append(
                {
                    "name": row["name"],
                    "versus": alone,
                    "gain_over_tracker_12hz_db": t12["transfer_db"] - e12["transfer_db"],
                    "error_1hz_m": e1["error_amplitude_m"],
                }
            )
    if sens:
        out["sensitivity"] = sens
    return out


def _broadband_findings(res: dict, ms: str) -> dict:
    """The noise floors (hand at rest) and, per stimulus and grade, the estimator's gain over
    the tracker alone at the stimulus frequency beside its gain in broadband RMS (``ms``: the
    tracker latency's label)."""
    out = {}
    still = {
        n: _cell(res, n, "still")
        for n in (
            "ideal",
            "measured (1 ms)",
            f"tracker {ms}",
            *(f"estimator {g} {ms}" for g in GRADES),
        )
    }
    if all(still.values()):
        out["noise_floor_rms_m"] = {n: c["rms_m"] for n, c in still.items()}
    gains = []
    for f in SINES:
        trk, ideal = _cell(res, f"tracker {ms}", f"sine_{f:g}"), _cell(res, "ideal", f"sine_{f:g}")
        for grade in GRADES:
            est = _cell(res, f"estimator {grade} {ms}", f"sine_{f:g}")
            if est and trk and ideal:
                gains.append(
                    {
                        "frequency_hz": f,
                        "imu": grade,
                        "transfer_gain_over_tracker_db": trk["transfer_db"] - est["transfer_db"],
                        "rms_gain_over_tracker_db": 20.0 * math.log10(trk["rms_m"] / est["rms_m"]),
                        "rms_m": est["rms_m"],
                        "rms_over_ideal_db": 20.0 * math.log10(est["rms_m"] / ideal["rms_m"]),
                    }
                )
    if gains:
        out["gains_10ms"] = gains
    return out
