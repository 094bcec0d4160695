"""Estimation study: what the base sensing costs the feed-forward (``itd-pin estimation-study``).

For each sensing — ideal (the true base state), today's measured base (the
true state one 1 ms sample late), the optical tracker alone, and the IMU +
tracker estimator — the closed loop (closed-form feed-forward, Ω = 60 1/s,
hold compensated: ``ff_lead`` = half a sample) runs the paper's stimuli: a
sine along x at 1, 5, 8 and 12 Hz (transfer factor) and the Fig. 9 circle
under tremor (radial error), and the hand at rest (the noise floor each sensing
sets); every case reports the broadband tool error (RMS after settling) beside its
transfer. The tracker (100 Hz) is swept over its latency and the estimator over latency
and IMU grade; the filter's consistency (NEES, every sensor error on) is checked per
grade. The results JSON, figures and ``docs/ESTIMATION.md`` are generated from one run.

Modules: :mod:`~itd_pin.experiments.estimation.cells` (the settings, the jobs, one cell,
the findings), :mod:`~itd_pin.experiments.estimation.consistency` (the NEES rows),
:mod:`~itd_pin.experiments.estimation.document` (tables, figures, document),
:mod:`~itd_pin.experiments.estimation.study` (:func:`run`).
"""

from itd_pin.experiments.estimation.cells import (
    DURATIONS,
    GRADES,
    LATENCIES,
    QUICK_DURATIONS,
    QUICK_LATENCIES,
    SEED,
    SENSITIVITY,
    SENSITIVITY_FACTOR,
    SENSITIVITY_SCENARIOS,
    SINES,
    TRACKER_RATE,
    findings,
    jobs,
    run_cell,
    scenarios,
    sensings,
    sensitivity_rows,
)
from itd_pin.experiments.estimation.consistency import (
    CONSISTENCY,
    QUICK_CONSISTENCY,
    consistency_jobs,
    consistent,
    run_consistency,
)
from itd_pin.experiments.estimation.document import (
    consistency_section,
    doc,
    figures,
    rms_table,
    sensitivity_section,
    sensor_table,
    table,
)
from itd_pin.experiments.estimation.study import run

__all__ = [
    "CONSISTENCY",
    "DURATIONS",
    "GRADES",
    "LATENCIES",
    "QUICK_CONSISTENCY",
    "QUICK_DURATIONS",
    "QUICK_LATENCIES",
    "SEED",
    "SENSITIVITY",
    "SENSITIVITY_FACTOR",
    "SENSITIVITY_SCENARIOS",
    "SINES",
    "TRACKER_RATE",
    "consistency_jobs",
    "consistency_section",
    "consistent",
    "doc",
    "figures",
    "findings",
    "jobs",
    "rms_table",
    "run",
    "run_cell",
    "run_consistency",
    "scenarios",
    "sensings",
    "sensitivity_rows",
    "sensitivity_section",
    "sensor_table",
    "table",
]
