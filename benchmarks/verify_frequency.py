"""The linear prediction against the nonlinear closed-loop simulation over the whole grid.

Usage: ``python benchmarks/verify_frequency.py [--json PATH]``

Grid (issue 15): 6 frequencies in 0.5-30 Hz (2, 5, 9 and 30 Hz are not the
paper's) x axes x, y, rx x PD and PD + closed-form feed-forward x delay 0 and
1 ms, at 0.1 mm / 0.1 deg, plant with distributed struts, 1 ms plant step; bound
0.5 dB. Then the paper's Fig. 4 and Fig. 5 points at their own amplitudes with
the reproduction's settings (``itd_pin.experiments.paper``: lumped plant, 0.5 ms
step, 1 ms delay), and the nonlinearity of the 20 mm case (Fig. 5): the simulated
transfer at 20 mm against the simulated transfer at 0.1 mm and against the linear
prediction.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from itd_pin import Robot
from itd_pin.analysis import frequency_response
from itd_pin.analysis.verification import compare
from itd_pin.control.controller import ControllerConfig
from itd_pin.experiments import paper
from itd_pin.simulation.plant import PlantConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance

FREQUENCIES_HZ = (0.5, 2.0, 5.0, 9.0, 12.0, 30.0)
AXES = ("x", "y", "rx")
CONTROLLERS = ("none", "closed_form")
DELAYS_S = (0.0, 1e-3)
BOUND_DB = 0.5


def paper_points(robot: Robot) -> list[dict]:
    plant = PlantConfig(
        chain_options={"strut_model": paper.COMMON["plant_struts"]}, step=paper.COMMON["plant_step"]
    )
    out = []
    for exp in ("fig4", "fig5"):
        axis, amp, freq = paper.STIMULI[exp]
        for ff in CONTROLLERS:
            cfg = ControllerConfig(feedforward=ff, omega=paper.COMMON["omega"])
            lin = frequency_response(
                robot, robot.params.tool_home_in_base, cfg, [freq],
                delay=paper.COMMON["delay"], plant=plant,
            ).transfer(axis)[0]  # fmt: skip
            sim = paper.run_case({"experiment": exp, "ff": ff})["transfer"]
            small = compare(robot, axis, freq, ff, paper.COMMON["delay"], plant)
            out.append(
                {
                    "experiment": exp,
                    "controller": ff,
                    "axis": axis,
                    "frequency_hz": freq,
                    "amplitude": amp,
                    "linear": float(lin),
                    "simulated_at_amplitude": float(sim),
                    "simulated_small": small["simulated"],
                    "linear_vs_simulated_db": float(20 * np.log10(lin / sim)),
                    "nonlinearity_db": float(20 * np.log10(sim / small["simulated"])),
                }
            )
    return out


def run() -> dict:
    robot = Robot.itd2()
    load_before = load_average()
    cases = []
    for delay in DELAYS_S:
        for ff in CONTROLLERS:
            for axis in AXES:
                for f in FREQUENCIES_HZ:
                    c = compare(robot, axis, f, ff, delay)
                    cases.append(c)
                    print(
                        f"{ff:12s} delay {delay * 1e3:g} ms {axis:2s} {f:5.1f} Hz: linear "
                        f"{c['linear']:.5g} simulated {c['simulated']:.5g} "
                        f"({c['difference_db']:+.4f} dB)",
                        flush=True,
                    )
    worst = max(abs(c["difference_db"]) for c in cases)
    return {
        "benchmark": "verify_frequency",
        "grid": {
            "frequencies_hz": FREQUENCIES_HZ,
            "axes": AXES,
            "controllers": CONTROLLERS,
            "delays_s": DELAYS_S,
            "amplitude": "0.1 mm / 0.1 deg",
            "plant": "distributed struts, 1 ms step",
        },
        "bound_db": BOUND_DB,
        "worst_difference_db": worst,
        "all_within_bound": worst <= BOUND_DB,
        "cases": cases,
        "paper_points": paper_points(robot),
        **provenance(load_before),
    }


def main(argv=None) -> int:
    args = parser(__doc__, json_default="benchmarks/results/verify_frequency.json").parse_args(argv)
    out = run()
    print(f"{len(out['cases'])} cases, worst |difference| {out['worst_difference_db']:.4f} dB "
          f"(bound {BOUND_DB} dB)")  # fmt: skip
    for p in out["paper_points"]:
        print(
            f"{p['experiment']} {p['controller']:12s}: linear {p['linear']:.4g}, simulated at "
            f"{p['amplitude']:g} {p['simulated_at_amplitude']:.4g} "
            f"({p['linear_vs_simulated_db']:+.3f} dB), nonlinearity "
            f"(at amplitude vs 0.1 mm) {p['nonlinearity_db']:+.3f} dB"
        )
    finish(out, args.json)
    return 0 if out["all_within_bound"] else 1


if __name__ == "__main__":
    sys.exit(main())
