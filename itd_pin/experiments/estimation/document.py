"""The study's presentation: the results table, the figures and ``docs/ESTIMATION.md``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from itd_pin.experiments.estimation.cells import GRADES, SENSITIVITY_FACTOR, SINES, _cell


def sensor_table() -> dict:
    """The grades' figures as the code uses them (SI), for the report."""
    from itd_pin.control.sensors import Imu, OpticalTracker

    return {
        "imu": {g: Imu.grade(g).settings() for g in GRADES},
        "tracker": {
            "default": OpticalTracker().settings(),
            "polaris_vega": OpticalTracker.polaris_vega().settings(),
            "qualisys": OpticalTracker.qualisys().settings(),
        },
    }


def _db(x) -> str:
    return "—" if x is None else f"{x:.1f}"


def table(res: dict) -> str:
    """Markdown: transfer factor [dB] per frequency and the circle's radial error per sensing."""
    freqs = list(SINES)
    head = "| sensing | " + " | ".join(f"{f:g} Hz [dB]" for f in freqs)
    head += " | circle mean [µm] | circle std [µm] |\n"
    head += "|---" * (len(freqs) + 3) + "|\n"
    rows = []
    seen = []
    for c in res["cells"]:
        if c["name"] not in seen and not c.get("sensitivity"):
            seen.append(c["name"])
    for name in seen:
        vals = []
        for f in freqs:
            c = _cell(res, name, f"sine_{f:g}")
            vals.append(_db(c["transfer_db"]) if c else "failed")
        c = _cell(res, name, "circle")
        circ = (
            [f"{c['circle_mean_m'] * 1e6:.1f}", f"{c['circle_std_m'] * 1e6:.1f}"]
            if c
            else ["failed"] * 2
        )
        rows.append(f"| {name} | " + " | ".join(vals + circ) + " |")
    return head + "\n".join(rows) + "\n"


def figures(res: dict, out: Path) -> list[Path]:
    """Transfer factor vs frequency, and at 1 and 12 Hz vs the tracker's latency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from itd_pin.plots import save_figure_atomic

    freqs = list(SINES)
    lat = res["settings"]["latencies_s"]
    mid = "10 ms" if 10e-3 in lat else f"{lat[0] * 1e3:g} ms"
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name in (
        "ideal",
        "measured (1 ms)",
        f"tracker {mid}",
        f"estimator consumer {mid}",
        f"estimator tactical {mid}",
    ):
        ys = [(_cell(res, name, f"sine_{f:g}") or {}).get("transfer_db") for f in freqs]
        ax.plot(freqs, [np.nan if y is None else y for y in ys], "o-", label=name)
    ax.set_xlabel("stimulus frequency [Hz]")
    ax.set_ylabel("transfer factor [dB]")
    ax.set_title("Disturbance rejection by base sensing (PD + closed-form FF)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    paths = [save_figure_atomic(fig, out / "transfer.png")]
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8))
    for ax, f in zip(axes, (1.0, 12.0), strict=True):
        for prefix in ("tracker", "estimator consumer", "estimator tactical"):
            ys = [
                (_cell(res, f"{prefix} {x * 1e3:g} ms", f"sine_{f:g}") or {}).get("transfer_db")
                for x in lat
            ]
            ax.plot(
                np.array(lat) * 1e3, [np.nan if y is None else y for y in ys], "o-", label=prefix
            )
        ax.set_xscale("log")
        ax.set_xlabel("tracker latency [ms]")
        ax.set_ylabel("transfer factor [dB]")
        ax.set_title(f"{f:g} Hz, {SINES[f] * 1e3:g} mm")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    paths.append(save_figure_atomic(fig, out / "latency.png"))
    plt.close(fig)
    return paths


def sensitivity_section(res: dict) -> list[str]:
    """The "Sensitivity" section: the findings with each unconfirmed figure made worse."""
    rows = res["findings"].get("sensitivity")
    if not rows:
        return []
    floor = SINES[1.0] * 2 * math.pi * 1.0 * 10e-3
    factor = res["settings"].get("sensitivity_factor", SENSITIVITY_FACTOR)
    held = [r for r in rows if r["gain_over_tracker_12hz_db"] >= 10.0 and r["error_1hz_m"] < floor]
    lines = [
        "## Sensitivity",
        "",
        f"The figures without a primary source (above), each made {factor:g}× worse in the",
        "sensor and in the filter's model alike (a user tunes the filter to their sensor's",
        "datasheet), and the tracker at 60 Hz instead of 100 Hz: the two findings the issue",
        "asks for, recomputed (10 ms tracker latency):",
        "",
        "| row | compared with | gain over the tracker alone at 12 Hz [dB] "
        f"| error at 1 Hz / 20 mm [mm] (floor {floor * 1e3:.3g}) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['versus']} | {r['gain_over_tracker_12hz_db']:.1f} "
            f"| {r['error_1hz_m'] * 1e3:.3g} |"
        )
    lines += [
        "",
        f"{len(held)} of {len(rows)} rows keep both findings (≥ 10 dB, below the A·ω·τ floor)"
        + (
            "; the conclusions do not hinge on the unconfirmed figures."
            if len(held) == len(rows)
            else ": "
            + ", ".join(r["name"] for r in rows if r not in held)
            + " do not, so those conclusions depend on the unconfirmed figures."
        ),
        "",
    ]
    return lines


def doc(res: dict) -> str:
    """``docs/ESTIMATION.md``, every number from ``res`` (and the sensor grades in the code)."""
    return "\n".join(
        [
            *_doc_introduction(),
            *_doc_sensors(res["sensors"]),
            *_doc_filter(),
            *_doc_results(res),
            *sensitivity_section(res),
            f"Versions: {', '.join(f'{k} {v}' for k, v in res['versions'].items())}.",
            "",
        ]
    )


def _doc_introduction() -> list[str]:
    """The title, the generator's note and what the document covers."""
    return [
        "# Sensing the hand: IMU + optical tracker base-state estimation",
        "",
        "<!-- generated by `itd-pin estimation-study --out docs/estimation --report "
        "docs/ESTIMATION.md`; do not edit "
        "(tests/experiments/test_estimation_study.py checks it) -->",
        "",
        "The paper's open problem: the feed-forward needs the base's pose, velocity and",
        "acceleration in the inertial frame, and a real sensor is late, noisy, biased and",
        "drifting. Code: `itd_pin/control/sensors.py` (`Imu`, `OpticalTracker`, `TrackerBase`),",
        "`itd_pin/estimation/` (`BaseStateFilter`, `EstimatedBase`, `base_sensing`); equations",
        "in the module doc of `itd_pin/estimation/eskf.py`. Command line:",
        "`itd-pin simulate --base-sensing ideal|measured|tracker|estimator --imu consumer|tactical",
        "--tracker-rate 100 --tracker-latency 0.01 …`; the JSON records the sensing under",
        "`settings.base_sensing`.",
        "",
    ]


def _sensor_rows(s: dict) -> tuple[list[str], list[str]]:
    """The IMU grades' and the trackers' table rows from ``res["sensors"]``."""
    deg = 180.0 / math.pi
    g0 = 9.81
    imu_rows = []
    for g in GRADES:
        d = s["imu"][g]
        imu_rows.append(
            f"| {g} | {d['rate']:g} | {d['latency'] * 1e3:g} | "
            f"{d['accel_noise_density'] / g0 * 1e6:.3g} | {d['gyro_noise_density'] * deg:.3g} | "
            f"{d['accel_bias_turn_on'] / g0 * 1e3:.3g} | {d['gyro_bias_turn_on'] * deg:.3g} | "
            f"{d['accel_bias_walk'] * math.sqrt(100.0) / g0 * 1e6:.3g} | "
            f"{d['gyro_bias_walk'] * math.sqrt(100.0) * deg * 3600:.3g} | "
            f"{max(abs(x) for x in d['accel_scale']) * 100:.2g} | "
            f"{max(abs(x) for x in d['misalignment']) * deg:.2g} | "
            f"{', '.join(f'{x * 1e3:g}' for x in d['lever_arm'])} |"
        )
    trk_rows = []
    for name, d in s["tracker"].items():
        trk_rows.append(
            f"| {name} | {d['rate']:g} | {d['latency'] * 1e3:g} | {d['position_noise'] * 1e3:g} | "
            f"{d['orientation_noise'] * 1e3:g} | {d['dropout']:g} |"
        )
    return imu_rows, trk_rows


def _doc_sensors(s: dict) -> list[str]:
    """Sensor models and grades: both tables and their sources."""
    imu_rows, trk_rows = _sensor_rows(s)
    return [
        "## Sensor models and grades",
        "",
        "IMU (per axis; accelerometer: specific force, so it reads +1 g upwards at rest;",
        "bias = turn-on value + random walk whose 1σ drift over 100 s equals the in-run",
        "instability; scale factor, misalignment and lever arm are those of one example unit",
        "within the datasheet's tolerance; the filter models noise and biases, not scale or",
        "misalignment, which therefore show up as estimation error):",
        "",
        "| grade | rate [Hz] | latency [ms] | accel noise [µg/√Hz] | gyro noise [°/s/√Hz] "
        "| accel turn-on [mg] | gyro turn-on [°/s] | accel instability [µg] "
        "| gyro instability [°/h] | scale [%] | misalignment [°] | lever arm [mm] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        *imu_rows,
        "",
        "Sources. *consumer* — Bosch BMI088 (BST-BMI088-DS001). Gyro noise density",
        "0.014 °/s/√Hz and zero-rate offset ±1 °/s typical: stated by Bosch Sensortec's",
        "application engineer (<https://community.bosch-sensortec.com/t5/MEMS-sensors-forum/",
        "Why-the-power-spectral-density-PSD-of-BMI088-Gyro-x-y-z-have/td-p/18011>, 2020).",
        "Accelerometer noise 175 µg/√Hz and 20 mg offset: the datasheet's values as third",
        "parties quote them (one quotes rev. 1.9, tables 4–5, with 190 µg/√Hz for Z at ±3 g);",
        "the readable copies of the datasheet (rev. 1.3) hold its register pages, not its",
        "specification tables, so these are not confirmed from the primary source. Gyro",
        "instability 2 °/h: an assumption (the datasheet, as quoted, gives no in-run bias",
        "stability). 100 µg accelerometer instability, scale and misalignment: assumptions.",
        "*tactical* — Analog Devices ADIS16495 data sheet, Rev. C (ADIS16495-1), features",
        "list on page 1 (<https://pdf.elecfans.com/AD/ADIS16495-1BMLZ.html>): 0.8 °/h in-run",
        "bias stability, 0.09 °/√h angle random walk, 3.2 µg accelerometer in-run stability,",
        "±0.05° axis-to-axis misalignment. Velocity random walk 0.008 m/s/√h (the white",
        "accelerometer noise above): not confirmed (its specification table was not readable);",
        "turn-on biases 2 mg and 0.05 °/s, scale 0.05 %: assumptions. Each figure without a",
        'primary source is made 4× worse in the sensitivity rows below ("Sensitivity").',
        "",
        "Optical tracker (pose of the housing; frames triggered by the IMU clock; white noise;",
        "dropped frames; latency from exposure to arrival):",
        "",
        "| tracker | rate [Hz] | latency [ms] | position σ [mm] | orientation σ [mrad] | dropout |",
        "|---|---|---|---|---|---|",
        *trk_rows,
        "",
        "Sources. *polaris_vega* — NDI Polaris Vega as measured in “Technical assessment of the",
        "NDI Polaris Vega optical tracking system”, Radiation Oncology (2021),",
        "<https://ro-journal.biomedcentral.com/articles/10.1186/s13014-021-01804-7>: 0.045 mm",
        "static RMSE, latency 14.2 ± 1.8 ms. Its 60 Hz frame rate: an assumption, not",
        "confirmed from an NDI document; the study's tracker runs at 100 Hz (the issue's case)",
        "and the sensitivity rows repeat the key comparison at 60 Hz. *qualisys* — a Qualisys",
        "Oqus-300 system at 200 Hz: 6–7 ms real-time latency measured at ETH Zürich",
        "(<https://www.qualisys.com/news/real-time-latency-tests-of-a-qualisys-system-in-the-",
        "sensory-motor-systems-lab-at-eth-zurich-switzerland/>); 0.1 mm noise: assumption.",
        "*default* — the issue's test case, 100 Hz / 10 ms. Orientation σ: position σ over a",
        "~0.1 m marker baseline (assumption).",
        "",
    ]


def _doc_filter() -> list[str]:
    """The filter in words, and what the tests check of it."""
    return [
        "## The filter",
        "",
        "An error-state Kalman filter on SE(3): nominal pose `T_WS` of the IMU frame, its",
        "velocity, and both biases; error state `(δp, δv, δθ, δb_a, δb_g)`. It propagates with",
        "every IMU sample (quadrature of the polynomial through the latest five samples: causal,",
        "fifth order), keeps the whole history, and when a tracker frame arrives goes back to",
        "the frame's true time stamp, corrects there (innovation `log6(T̂⁻¹ T_meas)`, Jacobian",
        "`Jlog6 · Ad`, Pinocchio's SE(3) maths, χ² gate) and re-propagates the buffered IMU",
        "samples to the present. At each controller tick it hands the controller the state",
        "predicted from the last IMU sample to the tick, moved from the IMU to the base origin",
        "(lever arm). Divergence (innovation covariance not positive definite, frames gated",
        "out for longer than `gate_timeout`, non-finite readings) stops the run with",
        "`EstimatorDivergedError` naming the sensor and the time; the controller never",
        "receives NaN.",
        "",
        "Checked (`tests/estimation/test_estimation.py`): NEES inside its 95 % χ²(15) bounds "
        "for ≥ 90 %",
        "of the ticks of three seeded 4 s runs of tremor + drift per grade (consumer with the",
        "100 Hz / 10 ms tracker, tactical with the Polaris-like one), mean NEES within 20 % of",
        "15; biases within 3σ of the truth, σ below 5 % of the turn-on spread and errors below",
        "10 % of the bias after 4 s; the event-by-event and the tick-by-tick filter agree to",
        "1e-12; ideal sensors through the filter reproduce the ideal-sensing result to the",
        "printed digits; seeded runs are bit-identical; a tracker 100× noisier than the",
        "filter's model and a NaN reading stop the run with `EstimatorDivergedError`.",
        "",
    ]


def _doc_results(res: dict) -> list[str]:
    """The results: the run's settings, its table, the figures and the findings."""
    f = res["findings"]
    lines = [
        "## Results",
        "",
        f"`itd-pin estimation-study` ({'quick' if res['settings']['quick'] else 'full'} run, "
        f"{res['date']}, {res['wall_time_s']:.0f} s): PD + closed-form feed-forward, "
        "Ω = 60 1/s, 1 ms sample, hold compensated (`ff_lead` 0.5 ms), distributed-strut "
        f"plant; tracker at {res['settings']['tracker_rate_hz']:g} Hz. Sines along x: "
        + ", ".join(f"{k} Hz {v * 1e3:g} mm" for k, v in res["settings"]["sines_hz_m"].items())
        + "; circle: Fig. 9 (10 mm radius, 0.1 m/s) under physiological tremor.",
        "",
        table(res).rstrip(),
        "",
        "![transfer](estimation/transfer.png)",
        "",
        "![latency](estimation/latency.png)",
        "",
    ]
    if "gain_over_tracker_12hz_db" in f:
        lines += [
            f"* At 12 Hz with a 10 ms tracker, the estimator (tactical IMU) rejects "
            f"**{f['gain_over_tracker_12hz_db']:.1f} dB** more than the tracker alone "
            "(required: ≥ 10 dB).",
        ]
    if "error_1hz_m" in f:
        lines += [
            f"* At 1 Hz / 20 mm its error amplitude is **{f['error_1hz_m'] * 1e3:.3g} mm**, "
            f"below the A·ω·τ floor of the tracker's latency, "
            f"{f['latency_floor_1hz_m'] * 1e3:.3g} mm.",
        ]
    spread = {
        k[len("latency_spread_12hz_db_") :]: v
        for k, v in f.items()
        if k.startswith("latency_spread_12hz_db_")
    }
    if spread:
        lats = res["settings"]["latencies_s"]
        lines += [
            f"* Over tracker latencies {lats[0] * 1e3:g}–{lats[-1] * 1e3:g} ms the 12 Hz transfer "
            "factor spans "
            + "; ".join(f"{k} {lo:.1f} to {hi:.1f} dB" for k, (lo, hi) in spread.items())
            + ": the tracker alone follows its latency (its reference is A·ω·τ late and its",
            "  acceleration comes from differencing its pose twice); with the IMU the filter",
            "  predicts to the tick, and the latency only delays the corrections.",
        ]
    if "circle_mean_m" in f:
        c = f["circle_mean_m"]
        lines += [
            "* Circle (mean radial error): "
            + ", ".join(f"{n} {v * 1e6:.1f} µm" for n, v in c.items())
            + ". Today's measured base has an exact (only delayed) pose; the estimator's pose",
            "  carries the tracker's noise (σ per frame in the table above) after filtering.",
        ]
    lines += [
        "* A row below the ideal-sensing row is not better sensing: at that level the",
        "  residual is the controller's model (lumped closed form) against the",
        "  distributed-strut plant, which the estimator's small base-state errors can",
        "  offset by chance.",
        "",
    ]
    return lines
