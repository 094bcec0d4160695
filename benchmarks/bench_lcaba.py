"""Why Pinocchio's ``lcaba`` refuses the hand-held root's prescribed acceleration, and its way in.

Usage: ``python benchmarks/bench_lcaba.py [--json PATH] [--quick]``

A minimal reproduction on the ITD II's chain (hand-held root, six 3-D loops and the
plant's 6-D root-world constraint, ``ClosedChain.constraint_set(True)``), on seeded random
states (base twist, actuator forces, the root's spatial acceleration ``a_root`` in its own
frame):

1. ``constraintDynamics`` honours ``a_root`` set on the constraint *data*
   (``contact_acceleration_desired``: the plant's oracle) and ignores it on the *model*
   (``desired_contact_acceleration``).
2. ``lcaba`` ignores it on both: before its sweeps it overwrites the data's
   ``contact_acceleration_desired`` with its Baumgarte term (zero for Kp = Kd = 0) less the
   constraint's drift (pin 4.1's header ``loop-constrained-aba.hxx``, the 6-D case of
   its constraint set-up), so the root is held at the universe's acceleration whatever is
   asked: ``lcaba`` has no input for a prescribed constraint acceleration.
3. Its way in is the universe's spatial acceleration: ``lcaba`` starts its sweep from
   ``oa_gf[0] = -model.gravity`` (a 6-D motion), and the root-world constraint holds the
   root to it. Spatial accelerations add linearly down the tree and the velocity products
   do not involve the universe's, so a copy of the model with gravity ``g - A``, ``A =
   oMroot.act(a_root)`` (the root's prescribed acceleration in world coordinates), gives
   every joint acceleration below the root as the true one and the root's own as zero,
   which is then ``a_root``; the 3-D loops see only relative accelerations of coinciding
   points, which a rigid shift leaves alone.
4. How near that comes to ``constraintDynamics`` (``lcaba``'s proximal ``mu`` weights the
   constraints by 1/mu in its inertias: a small mu is ill-conditioned, a large one needs
   more iterations), and its cost against the plant's ``constraintDynamics`` call, both
   alternated round by round, CPU time.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from itd_pin import BodyState, Robot

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread

CLOCK = time.process_time
PLANT_PROXIMAL = (1e-14, 1e-12, 1)
"""The plant's ``ProximalSettings`` for full-rank closures (accuracy, mu, iterations)."""
MUS = (1e-1, 1e-2, 1e-3, 1e-6)


def _fresh(model, cms):
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    data = model.createData()
    return data, cds


def states(chain, robot, n: int, seed: int = 5):
    """``n`` seeded ``(q, v, tau, a_root)``: the home tool held, the base moving."""
    rng = np.random.default_rng(seed)
    tool = BodyState.at_rest(robot.params.tool_home_in_base)
    out = []
    for _ in range(n):
        base = BodyState(np.eye(4), twist=0.3 * rng.standard_normal(6), acceleration=np.zeros(6))
        q, v = chain.initial_state(tool, base)
        tau = np.zeros(chain.nv)
        tau[chain.actuated_v] = 5.0 * rng.standard_normal(chain.n_actuated)
        out.append((q, v, tau, pin.Motion(rng.standard_normal(6))))
    return out


def reference(chain, q, v, tau, a_root, on: str = "data"):
    """``constraintDynamics`` with ``a_root`` on the root constraint's data or model (a
    fresh constraint set each call)."""
    model = chain.model
    cms, cds = chain.constraint_set(True)
    if on == "model":
        cms[len(cms) - 1].desired_contact_acceleration = a_root
    data = model.createData()
    pin.initConstraintDynamics(model, data, cms, cds)
    if on == "data":
        cds[len(cds) - 1].contact_acceleration_desired = a_root
    settings = pin.ProximalSettings(*PLANT_PROXIMAL)
    return pin.constraintDynamics(model, data, q, v, tau, cms, cds, settings).copy()


def lcaba(model, cms, q, v, tau, a_root, mu: float, accuracy: float = 1e-14):
    """``lcaba`` with ``a_root`` on the root constraint's data: ``(a, iterations)``."""
    data, cds = _fresh(model, cms)
    pin.computeJointMinimalOrdering(model, data, cms)
    cds[len(cds) - 1].contact_acceleration_desired = a_root
    settings = pin.ProximalSettings(accuracy, mu, 1000)
    a = pin.lcaba(model, data, q, v, tau, cms, cds, settings).copy()
    return a, settings.iter


def shifted_model(chain, q, a_root):
    """A copy of the chain's model whose universe accelerates as the root should:
    gravity ``g - oMroot.act(a_root)``."""
    data = chain.model.createData()
    pin.forwardKinematics(chain.model, data, q)
    moving = pin.Model(chain.model)
    world = data.oMi[chain.root_joint_id].act(a_root)
    moving.gravity = pin.Motion(chain.model.gravity.vector - world.vector)
    return moving


def run(quick: bool = False) -> dict:
    load_before = load_average()
    robot = Robot.itd2()
    chain = robot.chain()
    cms, _ = chain.constraint_set(True)
    rv = chain.root_v
    samples = states(chain, robot, 2 if quick else 5)
    findings: dict = {"samples": len(samples), "lcaba_mu": {}}
    worst = {"data": 0.0, "model": 0.0, "lcaba_ignores": 0.0, "lcaba_root_norm": 0.0}
    for q, v, tau, a_root in samples:
        a_ref = reference(chain, q, v, tau, a_root, "data")
        a_model = reference(chain, q, v, tau, a_root, "model")
        a_plain, _ = lcaba(chain.model, cms, q, v, tau, a_root, 1e-1)
        worst["data"] = max(worst["data"], float(np.abs(a_ref[rv] - a_root.vector).max()))
        worst["model"] = max(worst["model"], float(np.abs(a_model[rv] - a_root.vector).max()))
        worst["lcaba_ignores"] = max(
            worst["lcaba_ignores"], float(np.abs(a_plain[rv] - a_root.vector).max())
        )
        worst["lcaba_root_norm"] = max(worst["lcaba_root_norm"], float(np.abs(a_plain[rv]).max()))
        for mu in MUS:
            a_shift, iters = lcaba(shifted_model(chain, q, a_root), cms, q, v, tau, a_root, mu)
            root_left = float(np.abs(a_shift[rv]).max())
            a_shift[rv] = a_root.vector
            row = findings["lcaba_mu"].setdefault(
                f"{mu:g}", {"max_abs_error": 0.0, "max_rel_error": 0.0, "iterations": []}
            )
            err = float(np.abs(a_shift - a_ref).max())
            row["max_abs_error"] = max(row["max_abs_error"], err)
            row["max_rel_error"] = max(row["max_rel_error"], err / float(np.abs(a_ref).max()))
            row["iterations"].append(int(iters))
            row["root_acceleration_left"] = max(row.get("root_acceleration_left", 0.0), root_left)
    findings["constraintDynamics_data_root_error"] = worst["data"]
    findings["constraintDynamics_model_root_error"] = worst["model"]
    findings["lcaba_plain_root_error"] = worst["lcaba_ignores"]
    findings["lcaba_plain_root_acceleration"] = worst["lcaba_root_norm"]
    # cost: the plant's call against lcaba on the shifted model, alternated
    q, v, tau, a_root = samples[0]
    model = chain.model
    data, cds = _fresh(model, cms)
    pin.initConstraintDynamics(model, data, cms, cds)
    cds[len(cds) - 1].contact_acceleration_desired = a_root
    plant_settings = pin.ProximalSettings(*PLANT_PROXIMAL)
    moving = shifted_model(chain, q, a_root)
    calls = {"constraintDynamics": lambda: pin.constraintDynamics(
        model, data, q, v, tau, cms, cds, plant_settings
    )}  # fmt: skip
    for mu in (1e-1, 1e-2):
        ldata, lcds = _fresh(moving, cms)
        pin.computeJointMinimalOrdering(moving, ldata, cms)
        settings = pin.ProximalSettings(1e-14, mu, 1000)
        calls[f"lcaba_mu_{mu:g}"] = lambda d=ldata, c=lcds, s=settings: pin.lcaba(
            moving, d, q, v, tau, cms, c, s
        )
    number, repeat = (200, 3) if quick else (1000, 9)
    runs: dict = {key: [] for key in calls}
    for _ in range(repeat):
        for key, call in calls.items():
            t0 = CLOCK()
            for _ in range(number):
                call()
            runs[key].append((CLOCK() - t0) / number * 1e6)
    findings["cost_us"] = {key: spread(x, "_us") for key, x in runs.items()}
    findings["cost_ratio_to_constraintDynamics"] = {
        key: float(np.median(np.array(x) / runs["constraintDynamics"]))
        for key, x in runs.items()
        if key != "constraintDynamics"
    }
    return {**findings, **provenance(load_before)}


def main(argv: list[str] | None = None) -> int:
    args = parser(__doc__, quick="2 states, 3 timing rounds").parse_args(argv)
    res = run(quick=args.quick)
    print(
        "constraintDynamics, a_root on the data: root off by "
        f"{res['constraintDynamics_data_root_error']:.1e}; on the model: off by "
        f"{res['constraintDynamics_model_root_error']:.2f} (ignored)"
    )
    print(
        f"lcaba, a_root on the data: root acceleration {res['lcaba_plain_root_acceleration']:.1e} "
        f"(held still), off by {res['lcaba_plain_root_error']:.2f} (ignored)"
    )
    for mu, row in res["lcaba_mu"].items():
        print(
            f"lcaba on the shifted universe, mu {mu}: against constraintDynamics "
            f"{row['max_abs_error']:.1e} (relative {row['max_rel_error']:.1e}), iterations "
            f"{min(row['iterations'])}-{max(row['iterations'])}"
        )
    for key, r in res["cost_us"].items():
        ratio = res["cost_ratio_to_constraintDynamics"].get(key)
        tail = "" if ratio is None else f" ({ratio:.2f}x constraintDynamics)"
        print(f"{key}: {r['median_us']:.1f} us (min {r['min_us']:.1f}){tail}")
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
