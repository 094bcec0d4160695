"""The whole study: every cell run, the results written (``itd-pin estimation-study``)."""

from __future__ import annotations

import datetime
import time
from pathlib import Path
from typing import TYPE_CHECKING

from itd_pin._io import write_json_atomic, write_text_atomic
from itd_pin.experiments.estimation.cells import (
    DURATIONS,
    GRADES,
    LATENCIES,
    QUICK_DURATIONS,
    QUICK_LATENCIES,
    SEED,
    SENSITIVITY_FACTOR,
    SINES,
    TRACKER_RATE,
    findings,
    jobs,
    run_cell,
)
from itd_pin.experiments.estimation.consistency import (
    CONSISTENCY,
    QUICK_CONSISTENCY,
    consistency_jobs,
    run_consistency,
)
from itd_pin.experiments.estimation.document import doc, figures, sensor_table, table

if TYPE_CHECKING:
    from collections.abc import Callable

    from itd_pin.experiments.executor import DaskClient


def run(
    out_dir: str | Path,
    quick: bool = False,
    executor: str | DaskClient = "process",
    json_path: str | Path | None = None,
    report_path: str | Path | None = None,
    log: Callable[[str], object] = print,
    robot: str | dict | None = None,
) -> dict:
    """Run every cell; write ``results.json``, ``results.md`` and the figures to ``out_dir``
    (``robot``: another hand-held robot than the ITD II, a
    :func:`~itd_pin.experiments.chain_fidelity.load` spec; its name in the settings)."""
    from itd_pin.experiments.executor import map_jobs
    from itd_pin.summary import versions

    t0 = time.perf_counter()
    js = jobs(quick, robot)
    log(f"running {len(js)} cells ({'quick' if quick else 'full'})…")
    cells = map_jobs(run_cell, js, executor)
    log("running the filter's consistency runs…")
    consistency = map_jobs(run_consistency, consistency_jobs(quick), executor)
    res = {
        "cells": cells,
        "consistency": consistency,
        "settings": {
            "quick": quick,
            "durations_s": QUICK_DURATIONS if quick else DURATIONS,
            "sines_hz_m": {f"{k:g}": v for k, v in SINES.items()},
            "tracker_rate_hz": TRACKER_RATE,
            "latencies_s": list(QUICK_LATENCIES if quick else LATENCIES),
            "grades": list(GRADES),
            "seed": SEED,
            "sensitivity_factor": SENSITIVITY_FACTOR,
            "omega_rad_s": 60.0,
            "ff_lead_s": 0.5e-3,
            "sample_time_s": 1e-3,
            "plant": "distributed struts, 1 ms RK4 step",
            "consistency": QUICK_CONSISTENCY if quick else CONSISTENCY,
        },
        "sensors": sensor_table(),
        "versions": versions(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": time.perf_counter() - t0,
    }
    if robot is not None:
        from itd_pin.experiments.chain_fidelity import name_of

        res["settings"]["robot"] = name_of(robot)
        res["settings"]["plant"] = "1 ms RK4 step"
    res["findings"] = findings(res)
    out = Path(out_dir)
    write_json_atomic(out / "results.json", res)
    write_text_atomic(out / "results.md", table(res))
    figures(res, out)
    if json_path:
        write_json_atomic(json_path, res)
    if report_path:
        write_text_atomic(report_path, doc(res))
    log(f"done in {res['wall_time_s']:.0f} s; wrote results.json, results.md, figures to {out}")
    return res
