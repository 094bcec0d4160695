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


def _names(res: dict) -> list[str]:
    """The sensing rows in the order of the cells (sensitivity rows left out)."""
    seen = []
    for c in res["cells"]:
        if c["name"] not in seen and not c.get("sensitivity"):
            seen.append(c["name"])
    return seen


def table(res: dict) -> str:
    """Markdown: transfer factor [dB] per frequency and the circle's radial error per sensing;
    then the broadband tool error (RMS after settling) of every case, the hand at rest
    (``still``: the noise floor the sensing sets) included."""
    return _transfer_table(res) + "\n" + rms_table(res)


def rms_table(res: dict) -> str:
    """Markdown: the tool error's RMS [µm] over each run after its settling (the first
    third of a sine's run, 0.2 s of the circle's), per sensing and scenario."""
    freqs = list(SINES)
    head = "| sensing | " + " | ".join(f"{f:g} Hz RMS [µm]" for f in freqs)
    head += " | circle RMS [µm] | hand at rest RMS [µm] |\n"
    head += "|---" * (len(freqs) + 3) + "|\n"
    rows = []
    for name in _names(res):
        vals = []
        for sc in [*(f"sine_{f:g}" for f in freqs), "circle", "still"]:
            c = _cell(res, name, sc)
            vals.append(f"{c['rms_m'] * 1e6:.3g}" if c else "failed")
        rows.append(f"| {name} | " + " | ".join(vals) + " |")
    return head + "\n".join(rows) + "\n"


def _transfer_table(res: dict) -> str:
    """Markdown: transfer factor [dB] per frequency and the circle's radial error per sensing."""
    freqs = list(SINES)
    head = "| sensing | " + " | ".join(f"{f:g} Hz [dB]" for f in freqs)
    head += " | circle mean [µm] | circle std [µm] |\n"
    head += "|---" * (len(freqs) + 3) + "|\n"
    rows = []
    for name in _names(res):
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
            *consistency_section(res),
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
            f"{max(abs(x) for x in d['accel_scale']) * 100:.2g} "
            f"(σ {d['scale_tolerance'] * 100:.2g}) | "
            f"{max(abs(x) for x in d['misalignment']) * deg:.2g} "
            f"(σ {d['misalignment_tolerance'] * deg:.2g}) | "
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
        "within the datasheet's tolerance, whose 1σ (in brackets: `Imu.scale_tolerance`,",
        "`misalignment_tolerance`) is the filter's prior on them; the filter estimates the",
        "biases, the scale factors and the misalignment, and knows the lever arm):",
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
    """The filter in words, what it assumes exactly known, and what the tests check of it."""
    return [
        "## The filter",
        "",
        "An error-state Kalman filter on SE(3): nominal pose `T_WS` of the IMU frame, its",
        "velocity, both biases, both sensors' scale-factor errors and the misalignment `m` of",
        "the sensor axes against the base's (`T_BS = (Exp3(m), r)`); error state",
        "`(δp, δv, δθ, δb_a, δb_g, δs_a, δs_g, δm)`, 24 dimensions. The readings are",
        "corrected as `(r − b) / (1 + s)` per axis; the scale errors enter the propagation's",
        "Jacobian as `∂δv/∂δs_a = −R diag(f) Δt`, `∂δθ/∂δs_g = −diag(ω) Δt`, the misalignment",
        "the tracker's (the tracker sees the base, the IMU its own axes) and the output's",
        "(the base's axes are the IMU's turned back by `m`). The start's attitude is the",
        "tracker's, so the IMU frame's error there is `δθ_B + δm` (P0 holds that",
        "correlation). It propagates with",
        "every IMU sample (quadrature of the polynomial through the latest five samples: causal,",
        "fifth order), keeps the whole history, and when a tracker frame arrives goes back to",
        "the frame's true time stamp, corrects there (innovation `log6(T̂⁻¹ T_meas T̂_BS)`,",
        "Jacobian `Jlog6 · Ad` and `−Jlog6` on `δm`, Pinocchio's SE(3) maths, χ² gate) and",
        "re-propagates the buffered IMU samples to the present. At each controller tick it",
        "hands the controller the state",
        "predicted from the last IMU sample to the tick, moved from the IMU to the base origin",
        "(lever arm). Divergence (innovation covariance not positive definite, frames gated",
        "out for longer than `gate_timeout`, non-finite readings) stops the run with",
        "`EstimatorDivergedError` naming the sensor and the time; the controller never",
        "receives NaN.",
        "",
        "Why estimate rather than inflate: the 0.5° misalignment of the consumer unit, seen",
        "against gravity, is an 8.6 mg specific-force error, constant while the hand holds",
        "its attitude; a 15-state filter learns it as accelerometer bias to 0.1 mg and is then",
        "overconfident by two orders of magnitude (mean NEES ≈ 10⁴). Inflating the bias noise",
        "would make the bias drift at a rate the sensor does not have and cannot follow the",
        "error's dependence on attitude and on the motion's own acceleration (scale). The",
        "states are constants of the unit, so they add no process noise; the hand's small",
        "rotations leave them weakly observable (bias, scale × g and misalignment × g are",
        "nearly one combination), which the covariance says honestly.",
        "",
        "Assumed exactly known (not estimated, no error simulated): the time stamps (IMU",
        "samples on a perfect clock; tracker frames triggered by it, their exposure time and",
        "latency known exactly, so each frame is used at its true stamp); the lever arm `r`",
        "of the IMU in the base frame; the marker calibration (the tracker measures the",
        "housing's frame itself: the marker-to-base transform is exact); gravity; the noise",
        "densities, bias walks and tolerances of the grade (the filter's model is the",
        "sensor's datasheet); the tracker's noise white with the stated σ's.",
        "",
        "Checked (`tests/estimation/test_estimation.py`): with every sensor error of both",
        "shipped grades on, the NEES of three seeded 4 s runs of tremor + drift per grade",
        "(consumer with the 100 Hz / 10 ms tracker, tactical with the Polaris-like one) lies",
        "inside its 95 % χ²(24) bounds for ≥ 90 % of the ticks, and its mean over the runs",
        "inside the 95 % band of χ²(72)/3; on a unit without scale or misalignment (and the",
        "filter told so) the biases end within 3σ of the truth, σ below 5 % of the turn-on",
        "spread and errors below 10 % of the bias after 4 s; the event-by-event and the",
        "tick-by-tick filter agree to 1e-12 (states; covariances to 1e-10 of σ_i σ_j); ideal",
        "sensors through the filter reproduce the ideal-sensing result to the printed digits;",
        "seeded runs are bit-identical; a tracker 100× noisier than the filter's model and a",
        "NaN reading stop the run with `EstimatorDivergedError`.",
        "",
    ]


def consistency_section(res: dict) -> list[str]:
    """The "Consistency" section: the study's NEES rows, every sensor error on."""
    from itd_pin.experiments.estimation.consistency import consistent

    rows = res.get("consistency") or []
    if not rows:
        return []
    lines = [
        "## Consistency",
        "",
        "The filter alone on hand motion (tremor + drift), every error of the grade on",
        "(`consistency` in the JSON; the mean over the runs and ticks against the 95 % band",
        "of a mean of that many runs, one tick's NEES against the 95 % band of χ²(dof)):",
        "",
        "| IMU | tracker | runs × duration | dof | mean NEES (95 % band) "
        "| ticks in the 95 % band | consistent |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lo, hi = r["mean_band"]
        lines.append(
            f"| {r['imu']} | {r['tracker']} | {r['runs']} × {r['duration_s']:g} s | {r['dof']} "
            f"| {r['nees_mean']:.1f} ({lo:.1f}–{hi:.1f}) | {r['fraction_in_band']:.1%} "
            f"| {'yes' if consistent(r) else 'no'} |"
        )
    return [*lines, ""]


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
            "(required: ≥ 10 dB)"
            + (
                f"; in the broadband tool error (RMS after settling) the gain is "
                f"**{f['rms_gain_over_tracker_12hz_db']:.1f} dB**."
                if "rms_gain_over_tracker_12hz_db" in f
                else "."
            ),
        ]
    lines += _doc_broadband(f)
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


def _doc_broadband(f: dict) -> list[str]:
    """The findings' broadband bullets: gains at the stimulus beside gains in RMS, and the
    noise floors."""
    lines: list[str] = []
    if "gains_10ms" in f:
        lines += [
            "* The transfer at the stimulus frequency hides the broadband error the tracker's",
            "  noise puts through the filter (10 ms tracker; gains over the tracker alone):",
            "",
            "  | stimulus | IMU | gain at the stimulus [dB] | gain in RMS [dB] "
            "| tool error RMS [µm] | RMS over ideal sensing [dB] |",
            "  |---|---|---|---|---|---|",
            *(
                f"  | {g['frequency_hz']:g} Hz, {SINES[g['frequency_hz']] * 1e3:g} mm | {g['imu']} "
                f"| {g['transfer_gain_over_tracker_db']:.1f} | {g['rms_gain_over_tracker_db']:.1f} "
                f"| {g['rms_m'] * 1e6:.3g} | {g['rms_over_ideal_db']:+.1f} |"
                for g in f["gains_10ms"]
            ),
            "",
        ]
    if "noise_floor_rms_m" in f:
        lines += [
            "* Noise floor (hand at rest, tool error RMS after settling): "
            + ", ".join(f"{n} {v * 1e6:.3g} µm" for n, v in f["noise_floor_rms_m"].items())
            + ". Ideal and measured sensing set none (with the hand at rest the loop holds",
            "  the tool to rounding); the tracker's and the estimator's are their noise",
            "  through the feed-forward, and every stimulus's broadband error lies near them.",
        ]
    return lines
