"""The study's consistency rows: the filter's NEES with every sensor error of a shipped grade on.

For each IMU grade (its noise, turn-on biases and walks, scale-factor errors, misalignment
and lever arm, all on) and its tracker (consumer: the default 100 Hz / 10 ms; tactical: the
Polaris-like 60 Hz / 14 ms), seeded runs of hand motion (tremor + drift) through the filter
alone, the error state against the truth at every controller tick. The normalised
estimation error squared (NEES) of a consistent filter is χ² with as many degrees of freedom
as the error state (24): the mean over ``m`` runs at a tick is χ²(m·24)/m, and one run's NEES
lies in the 95 % band of χ²(24) at 95 % of the ticks. ``tests/estimation/test_estimation.py``
checks the same with three 4 s runs per grade.
"""

from __future__ import annotations

CONSISTENCY = {"seeds": 3, "duration_s": 4.0}
QUICK_CONSISTENCY = {"seeds": 2, "duration_s": 2.0}
CONSISTENCY_TRACKERS = {"consumer": "default", "tactical": "polaris_vega"}
"""The tracker each grade's consistency runs use (``OpticalTracker`` and its named makers)."""


def consistency_jobs(quick: bool = False) -> list[dict]:
    """One job per IMU grade: ``{"imu", "tracker", "seeds", "duration_s"}``."""
    from itd_pin.experiments.estimation.cells import GRADES

    settings = QUICK_CONSISTENCY if quick else CONSISTENCY
    return [{"imu": g, "tracker": CONSISTENCY_TRACKERS[g], **settings} for g in GRADES]


def run_consistency(job: dict) -> dict:
    """One consistency row (a pure function of ``job``, picklable): ``imu``, ``tracker``,
    ``dof``, ``runs``, ``duration_s``, ``nees_mean`` (over runs and ticks), ``mean_band``
    (the 95 % band of that mean), ``nees_band`` (one tick's) and ``fraction_in_band`` (of
    every run's ticks)."""
    import numpy as np
    from scipy.stats import chi2

    from itd_pin import motion
    from itd_pin.control.sensors import Imu, OpticalTracker
    from itd_pin.estimation import EstimatedBase

    hand = motion.tremor(seed=0) + motion.drift(seed=1)
    imu = Imu.grade(job["imu"])
    name = job["tracker"]
    tracker = OpticalTracker() if name == "default" else getattr(OpticalTracker, name)()
    times = np.arange(round(job["duration_s"] * 1e3) + 1) * 1e-3
    nees = []
    for seed in range(job["seeds"]):
        trace, samples, _ = EstimatedBase(imu, tracker).estimate(
            hand, times, np.random.default_rng(seed)
        )
        nees.append(trace.nees(hand, imu, samples))
    nees = np.array(nees)
    dof, m = trace.covariance.shape[1], nees.shape[0]
    lo, hi = chi2.ppf([0.025, 0.975], dof)
    mean_lo, mean_hi = chi2.ppf([0.025, 0.975], m * dof) / m
    return {
        "imu": job["imu"],
        "tracker": name,
        "dof": int(dof),
        "runs": int(m),
        "duration_s": job["duration_s"],
        "nees_mean": float(nees.mean()),
        "mean_band": [float(mean_lo), float(mean_hi)],
        "nees_band": [float(lo), float(hi)],
        "fraction_in_band": float(np.mean((nees > lo) & (nees < hi))),
    }


def consistent(row: dict) -> bool:
    """The row's verdict: mean NEES in its band and >= 90 % of the ticks in theirs."""
    lo, hi = row["mean_band"]
    return lo < row["nees_mean"] < hi and row["fraction_in_band"] >= 0.90
