"""Where one plant step's cost goes as the chain grows: the stages of a step, tower and fan.

Usage: ``python benchmarks/bench_step_profile.py [--json PATH]``

``bench_scaling.py`` finds our plant step growing as N^2.1 in the number of loops N of its
four-bar tower (:func:`bench_scaling.ladder_urdf`, N = 8…32) where the closed-loop ID grows
as N^1.0. This script splits one compiled step (RK4, 1 ms, the static forces held, the
state ``bench_scaling`` steps from) into the Pinocchio calls it makes, each timed alone
from Python on the same state, CPU time (``time.process_time``: the machine is shared),
the calls alternated round by round (11 rounds; medians):

* ``step``: one plant step (``Plant.steps_into`` over 100 steps, 40 at N = 32);
* ``constraintDynamics``: one call with the plant's constraint set and settings (a step
  makes one per Runge–Kutta stage: four), and inside it
  ``ContactCholeskyDecomposition.compute`` (the factorisation of its KKT matrix, from
  the mass matrix ``crba`` leaves in the data) and ``crba``;
* ``rest_of_step``: the step less its four ``constraintDynamics`` calls (the projection's
  Gauss–Newton with its orthogonal decomposition, the velocity completion, the
  kinematics and the Runge–Kutta sums, all in C++);
* ``completion``: the compiled closures' ``complete`` (the closure Jacobian, then the
  velocity and acceleration completions: ``J_f J_fᵀ`` formed and LU-factored, the dense
  solve a step's velocity completion makes after its projection);
* ``constraintDynamics_fixed_root``: the same loops on a fixed root (``root="fixed"``:
  no root joint nor root constraint, zero velocity and torques), the part of the cost
  that is the closures' alone;
* ``aba`` on the tree (the O(N) floor of a forward dynamics);
* ``lcaba``, Pinocchio's loop-constrained ABA, on the tower with the root's prescribed
  acceleration entering through the universe's (``bench_lcaba.py``'s way in: gravity
  ``g - A``), a moving base and a random root acceleration, its proximal ``mu`` = 0.1:
  its cost, its iterations (at most 200, accuracy 1e-14) and its distance to
  ``constraintDynamics`` (the plant's oracle, gate 1e-10).

The same for the fan (``ladder_urdf(stacked=False)``: the same N loops side by side on the
base, the tree two joints deep whatever N): the loops' number without the tree's depth.
The exponents (least squares of log median cost on log N, N = 8…32) go in the JSON.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from itd_pin import BodyState, ClosedChain, motion
from itd_pin.numerics.runge_kutta import integrator
from itd_pin.simulation.plant import Plant, PlantConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread
from bench_lcaba import PLANT_PROXIMAL, _fresh, shifted_model
from bench_scaling import STEP_S, _chain, ladder_urdf

CLOCK = time.process_time
"""The clock of every timing here (the process's CPU time)."""

SIZES = (4, 8, 16, 32)
FAMILIES = ("ladder", "fan")
"""The tower (``ladder_urdf``, loops stacked: the tree as deep as the loops are many) and
the fan (``ladder_urdf(stacked=False)``: the same loops all on the base, two joints deep)."""
ROUNDS = 11
LCABA_MU = 0.1
LCABA_MAX_ITER = 200


def _lcaba_check(chain) -> tuple[dict, object]:
    """``lcaba`` on the shifted universe against ``constraintDynamics`` on a seeded moving
    state: ``(findings, the timed call)``."""
    model, q = chain.model, chain.q_reference
    rng = np.random.default_rng(5)
    na = chain.n_actuated
    base = BodyState(np.eye(4), twist=0.3 * rng.standard_normal(6), acceleration=np.zeros(6))
    v, _ = chain.complete(q, 0.1 * rng.standard_normal(na), rng.standard_normal(na), base)
    tau = np.zeros(model.nv)
    tau[chain.actuated_v] = 0.05 * rng.standard_normal(na)
    a_root = pin.Motion(rng.standard_normal(6))
    cms, cds = chain.constraint_set(True)
    data = model.createData()
    pin.initConstraintDynamics(model, data, cms, cds)
    cds[len(cds) - 1].contact_acceleration_desired = a_root
    settings = pin.ProximalSettings(*PLANT_PROXIMAL)
    ref = pin.constraintDynamics(model, data, q, v, tau, cms, cds, settings).copy()
    moving = shifted_model(chain, q, a_root)
    ldata, lcds = _fresh(moving, cms)
    pin.computeJointMinimalOrdering(moving, ldata, cms)
    prox = pin.ProximalSettings(1e-14, LCABA_MU, LCABA_MAX_ITER)
    a = pin.lcaba(moving, ldata, q, v, tau, cms, lcds, prox).copy()
    a[chain.root_v] = a_root.vector  # its root is held at the (shifted) universe's
    err = float(np.abs(a - ref).max())
    found = {
        "lcaba_iterations": int(prox.iter),
        "lcaba_error": err,
        "lcaba_rel_error": err / float(np.abs(ref).max()),
    }
    return found, lambda: pin.lcaba(moving, ldata, q, v, tau, cms, lcds, prox)


def measure(name: str) -> dict:
    """One family member (``"ladder-N"``, ``"fan-N"``): each stage's median CPU time [µs]
    (see the module)."""
    chain = _chain(name)
    n = len(chain.constraint_models)
    model, q = chain.model, chain.q_reference
    rng = np.random.default_rng(3)  # bench_scaling's state
    na = chain.n_actuated
    v, _ = chain.complete(
        q, 0.1 * rng.standard_normal(na), rng.standard_normal(na), BodyState.at_rest(np.eye(4))
    )
    plant = Plant(chain, PlantConfig(step=STEP_S, formulation="constraint_dynamics"))
    data, scratch = plant.data, model.createData()
    tau = np.zeros(model.nv)
    cms, cds, prox = plant.constraint_models, plant.constraint_datas, plant.proximal
    pin.constraintDynamics(model, data, q, v, tau, cms, cds, prox)  # crba's M in the data
    chol = pin.ContactCholeskyDecomposition(model, data, cms, cds)
    steps = 100 if n <= 16 else 40
    out_q, out_v = np.empty((steps, model.nq)), np.empty((steps, model.nv))
    out_r = np.empty(steps)
    held = motion.StaticPose(np.eye(4))
    grid = plant.base_grid(held, plant.grid_times(steps))
    zero = np.zeros(model.nv)
    static = np.asarray(chain.inverse_dynamics(q, zero, zero).actuator, dtype=float)
    lcaba_found, lcaba_call = _lcaba_check(chain)
    # the same loops on a fixed root (no root constraint): the root's part of the cost
    urdf, actuated = ladder_urdf(n, stacked=name.startswith("ladder-"))
    fixed = Plant(
        ClosedChain.from_urdf(urdf, actuated, root="fixed"),
        PlantConfig(step=STEP_S, backend="python", formulation="constraint_dynamics"),
    )
    fixed_args = (fixed.model, fixed.data, fixed.chain.q_reference, np.zeros(fixed.model.nv))
    fixed_args += (np.zeros(fixed.model.nv), fixed.constraint_models, fixed.constraint_datas)
    fixed_args += (fixed.proximal,)
    core = plant.compiled.chain._core  # the plant's own compiled closures
    free = np.setdiff1d(np.arange(model.nv), chain.root_v).astype(np.int64)
    a0 = np.zeros(model.nv)

    def step():
        failed = plant.steps_into(q, zero, 0.0, static, out_q, out_v, out_r, held, grid)
        if failed is not None:
            raise RuntimeError(f"{name}: the plant failed at step {failed[0]}: {failed[1]}")

    calls = {  # (call, calls per round, steps per call)
        "step": (step, 1, steps),
        "constraintDynamics": (
            lambda: pin.constraintDynamics(model, data, q, v, tau, cms, cds, prox),
            20,
            1,
        ),
        "constraintDynamics_fixed_root": (lambda: pin.constraintDynamics(*fixed_args), 20, 1),
        "contact_cholesky": (lambda: chol.compute(model, data, cms, cds, 1e-12), 20, 1),
        "crba": (lambda: pin.crba(model, scratch, q), 20, 1),
        "aba": (lambda: pin.aba(model, scratch, q, v, tau), 20, 1),
        "completion": (lambda: core.complete(q, v, a0, free), 20, 1),
        "lcaba": (lcaba_call, 3, 1),
    }
    runs: dict = {key: [] for key in calls}
    for _ in range(ROUNDS):
        for key, (call, number, per) in calls.items():
            t0 = CLOCK()
            for _ in range(number):
                call()
            runs[key].append((CLOCK() - t0) / number / per * 1e6)
    row = {
        "n_loops": n,
        "nv": model.nv,
        "n_constraint_rows": int(chain.clm.n_constraints),
        "stages_per_step": len(integrator(plant.config.method).c),
        **{f"{key}_us": spread(x, "_us") for key, x in runs.items()},
        **lcaba_found,
    }
    k = row["stages_per_step"]
    step_us, cd_us = row["step_us"]["median_us"], row["constraintDynamics_us"]["median_us"]
    row["rest_of_step_us"] = step_us - k * cd_us
    row["constraintDynamics_share_of_step"] = k * cd_us / step_us
    row["cholesky_share_of_constraintDynamics"] = row["contact_cholesky_us"]["median_us"] / cd_us
    return row


KEYS = (
    "step",
    "constraintDynamics",
    "constraintDynamics_fixed_root",
    "contact_cholesky",
    "crba",
    "aba",
    "completion",
    "rest_of_step",
    "lcaba",
)


def exponents(rows: dict, family: str, sizes: tuple) -> dict:
    """Least-squares slopes of log(median cost) on log(N) over the ``family``'s ``sizes``."""
    n = np.log(np.array(sizes, dtype=float))
    out = {}
    for key in KEYS:
        cost = [rows[f"{family}-{k}"][f"{key}_us"] for k in sizes]
        cost = [c["median_us"] if isinstance(c, dict) else c for c in cost]
        if min(cost) > 0:  # the remainder is a difference: at small N it may not be
            out[key] = float(np.polyfit(n, np.log(cost), 1)[0])
    return out


def run() -> dict:
    load_before = load_average()
    rows = {f"{f}-{n}": measure(f"{f}-{n}") for f in FAMILIES for n in SIZES}
    large = tuple(k for k in SIZES if k >= 8)
    return {
        "step_s": STEP_S,
        "chains": rows,
        "fit_sizes": list(large),
        "exponents_in_loops": {f: exponents(rows, f, large) for f in FAMILIES},
        **provenance(load_before),
    }


def main(argv: list[str] | None = None) -> int:
    args = parser(__doc__).parse_args(argv)
    res = run()
    for name, r in res["chains"].items():
        print(
            f"{name} (nv {r['nv']}): step {r['step_us']['median_us']:.0f} us, "
            f"{r['stages_per_step']} x constraintDynamics "
            f"{r['constraintDynamics_us']['median_us']:.1f} us (fixed root "
            f"{r['constraintDynamics_fixed_root_us']['median_us']:.1f}) "
            f"({100 * r['constraintDynamics_share_of_step']:.0f} % of the step; its Cholesky "
            f"{100 * r['cholesky_share_of_constraintDynamics']:.0f} %), crba "
            f"{r['crba_us']['median_us']:.1f}, aba {r['aba_us']['median_us']:.1f}, completion "
            f"{r['completion_us']['median_us']:.1f}, rest "
            f"{r['rest_of_step_us']:.0f} us; lcaba {r['lcaba_us']['median_us']:.0f} us, "
            f"{r['lcaba_iterations']} iterations, off constraintDynamics by "
            f"{r['lcaba_error']:.1e}"
        )
    for family, fit in res["exponents_in_loops"].items():
        print(
            f"exponents in N ({family}, N >= 8): "
            + ", ".join(f"{k} {x:.2f}" for k, x in fit.items())
        )
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
