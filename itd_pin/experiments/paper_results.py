"""The paper's six experiments' results, read into the ``--json`` structure of
``itd-pin reproduce`` (:func:`collect`), and Fig. 8's reading of the tolerable delay
(:func:`max_delay_for`). The cases and their runs are :mod:`itd_pin.experiments.paper`'s."""

from __future__ import annotations

import numpy as np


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
    """Turn the ordered results of :func:`~itd_pin.experiments.paper.experiment_cases` into
    the ``--json`` structure."""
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
    # the same with the struts' normal acceleration (eq. 15) counted as a velocity force
    with_normal = ff6.get("velocity_normal_rms")
    ex["fig6"]["coriolis_centripetal_normal_over_inertial"] = (
        with_normal / inertial if inertial and with_normal is not None else None
    )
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
        "ff_rms": [r.get("rms") for r in r8[1::2]],
        "ff_peak": [r.get("peak") for r in r8[1::2]],
    }
    for reading in ("rms", "peak"):
        ex["fig8"][f"max_delay_for_0p3mm_{reading}_s"] = max_delay_for(
            ex["fig8"][f"ff_{reading}"], delays, 0.3e-3
        )
    pd9, ff9 = by_exp["fig9"]
    ex["fig9"] = {
        "pd": {"mean_m": pd9.get("mean_m"), "std_m": pd9.get("std_m")},
        "ff": {"mean_m": ff9.get("mean_m"), "std_m": ff9.get("std_m")},
    }
    piv = by_exp.get("fig6_pivot", [])
    ex["fig6"]["pivot_height_m"] = by_exp["fig6"][0]["case"].get("pivot_height")
    ex["fig6"]["pivot"] = {
        "height_m": [r["case"]["pivot_height"] for r in piv],
        "ratio": [
            r["velocity_rms"] / r["inertial_rms"] if r.get("inertial_rms") else None for r in piv
        ],
        "ratio_with_normal": [
            r["velocity_normal_rms"] / r["inertial_rms"] if r.get("inertial_rms") else None
            for r in piv
        ],
    }
    mrad = by_exp.get("fig9_mrad", [])
    if mrad:
        ex["fig9"]["gyro_0p17_mrad_s"] = {
            mode: {"mean_m": r.get("mean_m"), "std_m": r.get("std_m")}
            for mode, r in zip(("pd", "ff"), mrad, strict=True)
        }
    seeds = by_exp.get("fig9_seeds", [])
    for mode, ff, first in (("pd", "none", pd9), ("ff", "closed_form", ff9)):
        runs = [first] + [r for r in seeds if r["case"]["ff"] == ff]
        runs = [r for r in runs if r.get("circle")]
        stats = {}
        for point in ("centre", "tip"):
            for key in ("unsigned_mean_m", "unsigned_std_m", "signed_mean_m"):
                vals = np.array([r["circle"][point][key] for r in runs])
                stats[f"{point}_{key}"] = {
                    "mean": float(vals.mean()) if vals.size else None,
                    "std": float(vals.std(ddof=1)) if vals.size > 1 else None,
                }
        ex["fig9"][mode]["seeds"] = len(runs)
        ex["fig9"][mode]["over_seeds"] = stats
    return ex
