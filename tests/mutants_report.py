"""``make mutants``' report: what mutmut did to the guarded functions, and every survivor.

Usage: ``python -m tests.mutants_report PATTERN...`` (the mutant-name globs ``make mutants``
ran) after ``mutmut run``; prints markdown (``docs/mutants/survivors.md``).
"""

from __future__ import annotations

import collections
import fnmatch
import re
import subprocess
import sys

_CLOSURES = "itd_pin.model.closures.x_"
_STEP = "itd_pin.simulation.python_steps.xǁPythonStepsǁ_"
_MEASURED = (
    "measured by hand (each survivor applied through mutmut's trampoline, its results"
    " against the original's: residual, Jacobian, drift, projection with and without the"
    " actuators held from 0, 1e-4, 1e-2 and 0.3 rad off, velocity and acceleration"
    " completion, on the five-bar, the Delta, the Gough-Stewart and the four-bar of"
    " tests/model/test_chain.py with its 6d loop)"
)
NOTES = {
    "itd_pin.control.controller.xǁControllerǁ_base_paths__mutmut_9": "equivalent: with"
    " delay_compensation = 0 the mutant extrapolates by 0 s, which is the identity exactly"
    " (pose + 0, exp3(0) = I, twist + 0 * acceleration)",
    "itd_pin.control.controller.xǁControllerǁ_base_paths__mutmut_24": "equivalent: as _9, on"
    " the feed-forward path",
    f"{_STEP}stage__mutmut_10": "changes results by less than 1e-9: the Runge-Kutta stage"
    " keeps the root its own stage combination gives instead of the prescribed base motion;"
    " measured by hand on the ITD II, 12 Hz x and 3 Hz rx base motion, Python plant, 0.2 s:"
    " the tool error moves by 2.3e-13 m (of 4e-4); on the Gough-Stewart (1 mm, 12 Hz x,"
    " 30 steps of 1 ms) the state by 7.1e-16",
    f"{_STEP}python_step__mutmut_13": "equivalent: the step's start state already has the"
    " root at the prescribed pose (the stepping engine sets it); Plant.step with the root"
    " moved 1 mm off: the Gough-Stewart's next state moves by 1.5e-17",
    f"{_STEP}python_step__mutmut_37": "equivalent: the dict becomes {1.0: b_end, 0.5: b_mid}"
    " (the literal's second 1.0 wins) and no stage after the first reads c = 0 (RK4's c are"
    " 0, 1/2, 1/2, 1, RK3's 0, 1/2, 1; the first stage is k1, outside the dict); measured 0"
    " on the ITD II, the Gough-Stewart and the five-bar",
    f"{_STEP}python_step__mutmut_50": "the message text only ('XX' around the same words;"
    " the error, its type and its time unchanged): no result",
    f"{_STEP}python_step__mutmut_54": "changes results by less than 1e-9: the step's end"
    " keeps the root the Runge-Kutta combination gives (an O(h^5) error) instead of the"
    " prescribed pose, and the next step's start resets it, so it does not accumulate:"
    " Gough-Stewart, 1 mm 12 Hz x-sine, 200 steps of 1 ms: q moves by 8.5e-13, v by"
    " 6.4e-11 (|v| up to 4.4)",
    f"{_CLOSURES}project_with_residual__mutmut_29": "equivalent: `< tol` differs from"
    " `<= tol` only where the largest residual equals tol exactly; " + _MEASURED + ": 0",
    f"{_CLOSURES}project_with_residual__mutmut_77": "equivalent: as _29, after the loop; "
    + _MEASURED
    + ": 0",
    f"{_CLOSURES}project_with_residual__mutmut_45": "equivalent: NumPy 2's lstsq default is"
    " rcond=None (numpy 2.4.6 here), the same call; " + _MEASURED + ": 0",
    f"{_CLOSURES}project_with_residual__mutmut_50": "equivalent to 1e-9: a 31st halving"
    " (2^-31 of the Gauss-Newton step) is tried only where 30 failed, a point the"
    " projection takes as stationary; " + _MEASURED + ": 0",
    f"{_CLOSURES}project_with_residual__mutmut_66": "equivalent to 1e-9: `<=` also accepts a"
    " step that leaves the residual norm unchanged, which happens only on the floating-point"
    " plateau below any reachable tol; " + _MEASURED + ": 0 where the projection converges;"
    " with tol = 0 (unreachable) both raise ConvergenceError, reporting 1.4e-17 and 4.0e-19",
    f"{_CLOSURES}project_with_residual__mutmut_75": "equivalent: a residual has 3 rows per"
    " spherical and 6 per fixed loop, never 1 (an empty one returns inside the loop); "
    + _MEASURED
    + ": 0",
    f"{_CLOSURES}project_with_residual__mutmut_84": "the message text only ('XX' around the"
    " same words; ConvergenceError, its residual and iterations unchanged): no result",
}
for _n in (69, 78, 87, 96):
    NOTES[f"{_CLOSURES}closure_drift__mutmut_{_n}"] = (
        "equivalent: Pinocchio's getFrameVelocity and getFrameAcceleration default to"
        " reference_frame=LOCAL (pinocchio 4.1.0's signature), the same call; "
        + _MEASURED
        + ": 0 (the 6d loop's drift included)"
    )
"""Why a listed survivor survives (equivalent, or what it changes, measured by hand)."""

JERK = ("+ j * lead3", "+ zeta * lead3")
"""The extrapolation's jerk terms (issue 23): every mutant that changes one must be killed."""


def _touches_jerk(diff: str) -> bool:
    """A mutant diff whose removed line holds a jerk term its added line lacks."""
    removed = [ln for ln in diff.splitlines() if ln.startswith("-") and not ln.startswith("---")]
    added = [ln for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    return any(t in r and not any(t in a for a in added) for t in JERK for r in removed)


def _mutmut(*args: str) -> str:
    return subprocess.run(
        [sys.executable, "-m", "mutmut", *args], capture_output=True, text=True, check=True
    ).stdout


def main(patterns: list[str]) -> int:
    status = {}
    for line in _mutmut("results", "--all", "true").splitlines():
        m = re.match(r"\s*(\S+): (.+)$", line)
        if m and any(fnmatch.fnmatch(m.group(1), p) for p in patterns):
            status[m.group(1)] = m.group(2).strip()
    by_function: dict = collections.defaultdict(collections.Counter)
    for name, st in status.items():
        by_function[name.rsplit("__mutmut_", 1)[0]][st] += 1
    kinds = sorted({st for c in by_function.values() for st in c})
    print("# Mutation testing: the guarded functions (`make mutants`)\n")
    print(
        "Generated by `make mutants` (mutmut; the tests it runs: `pyproject.toml`'s"
        " `[tool.mutmut]`). `killed`: a test failed; `survived`: every test passed with the"
        " mutant; `not checked`: not run yet (the run was cut short).\n"
    )
    print("| function | " + " | ".join(kinds) + " |")
    print("|---|" + "---|" * len(kinds))
    for fn in sorted(by_function):
        print(f"| `{fn}` | " + " | ".join(str(by_function[fn][k]) for k in kinds) + " |")
    jerk = [
        (n, st)
        for n, st in sorted(status.items())
        if "x_extrapolate__" in n and _touches_jerk(_mutmut("show", n))
    ]
    print(
        "\n## The jerk term\n\nMutants of `extrapolate`'s third-order terms (`+ j * lead3`,"
        " `+ zeta * lead3`): "
        + ", ".join(f"`{n.rsplit('__', 1)[1]}` {st}" for n, st in jerk)
        + ".\n"
    )
    survivors = sorted(n for n, st in status.items() if st == "survived")
    unread = sum(n not in NOTES for n in survivors)
    print(
        f"## Survivors ({len(survivors)})\n\nEach one run by hand against the original"
        " (the note says how and what it changed): equivalent, or a change below 1e-9, or the"
        f" text of a message only; {unread} not analysed.\n"
    )
    for name in survivors:
        note = NOTES.get(name, "not analysed")
        print(f"### `{name}`\n\n{note}.\n\n```diff\n{_mutmut('show', name).strip()}\n```\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
