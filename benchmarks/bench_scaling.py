"""Cost against size: closed-loop ID and plant step against the number of loops, ours and MuJoCo.

Usage: ``python benchmarks/bench_scaling.py [--json PATH] [--plot PNG] [--quick]``

For each robot, in one process, CPU time (``time.process_time``: the machine is shared),
each quantity's calls alternated round by round with the others (9 rounds, ``--quick``
3; medians and minima):

* ``ClosedChain.inverse_dynamics(q, v, a)`` (the public closed-loop ID: the compiled
  core), one call, and one ``pin.rnea`` and one ``pin.crba`` on the same tree beside it
  (the reduced step makes four ``crba`` calls per RK4 step: three stages and its velocity
  completion; ``crba_share_of_reduced_step`` in the JSON);
* one 1 ms plant step (``Plant.steps_into``: our plant, RK4 + projection, the actuators'
  static forces held; the compiled plant where the chain has one, the Python plant
  otherwise, named in the JSON), from a run of one simulated second (1000 steps;
  ``--quick``: 50), in both formulations: ``constraintDynamics`` (``plant_step``, the
  default) and the reduced one (``plant_step_reduced``: Maggi's form, ``crba`` + ``rnea``,
  the closures' null space from a factorisation of their dependent columns, block by loop
  where each loop has joints of its own (block diagonal) or stands on the loops below it
  (the tower: block lower triangular, block forward substitution), and then ``N`` stored
  and multiplied block by loop; one Cholesky per group of coupled independent coordinates;
  the split that ran in the JSON's ``reduced_split``);
* MuJoCo on the chain's MJCF export (``MujocoPlant``: RK4, the same 1 ms step, its
  loop closures' ``solref`` time constant = the step, its best: ``bench_plant.py`` picks
  ``solref`` = step at every accuracy level; its default is two steps), stepped
  natively (``mujoco.rollout`` on the same forces) over the
  same second, per step; each plant's second is its step times 1000 (forces held, no
  controller).

The robots: the four shipped ones (``ClosedChain.example`` names and the ITD II's
chain) and two generated families of N spatial four-bar loops (N = 1…32; ``--quick``: 1,
2, 4), :func:`ladder_urdf`: the tower (``ladder-N``: each loop one more actuated crank,
coupler and rocker standing on the loop below, the tree as deep as the loops are many)
and the fan (``fan-N``: the same loops side by side on the base, each on its own joints,
the tree two joints deep). The fitted exponents (least squares of log cost on log N per
family, over N = 1…32 and over N = 8…32) go in the JSON; ``--plot`` draws cost against N
on log–log axes, both families. The accuracy of the two plants at 1 ms
is not matched here (``bench_plant.py`` does that for the ITD II): this is how each
one's cost grows.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from itd_pin import BodyState, ClosedChain, Robot, motion
from itd_pin.simulation.mujoco_plant import MujocoPlant
from itd_pin.simulation.plant import Plant, PlantConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread

CLOCK = time.process_time
"""The clock of every timing here (the process's CPU time)."""

STEP_S = 1e-3
"""[s] The plant step of both plants."""

SOLREF = (STEP_S, 1.0)
"""MuJoCo's loop closures' ``solref`` (time constant [s], damping ratio): the step, critically
damped (its default, two steps, is softer)."""

LADDER = (1, 2, 4, 8, 16, 32)
LADDER_QUICK = (1, 2, 4)
FAMILIES = ("ladder", "fan")
"""The generated families' row-name prefixes: the tower and the fan (:func:`ladder_urdf`)."""
SHIPPED = ("gough-stewart", "delta", "five-bar", "itd2")
SPLITS = ("none", "global", "block_diagonal", "block_triangular")
"""The compiled reduced step's splits, by ``ClosedLoopCore.reduced_split``."""
CRBA_PER_REDUCED_STEP = 4
"""``crba`` calls in one reduced RK4 step (three stages; the first reuses the completion's)."""


def ladder_urdf(
    n: int, length: float = 0.05, width: float = 0.04, mass: float = 0.02, stacked: bool = True
):
    """A URDF with ``<loop>`` elements (docs/LOOPS.md): a tower of ``n`` four-bar loops.

    Loop k stands on the coupler of loop k - 1 (the first on the base; ``stacked=False``:
    every loop on the base, a fan of ``n`` loops side by side, its tree two joints deep
    whatever ``n``, for ``bench_step_profile.py``): an actuated crank
    (revolute about y) and a rocker on a universal joint (about y, then x) rise
    ``length`` [m] from points ``width`` [m] apart; a coupler hinged on the crank's tip
    (about y) meets the rocker's tip in a spherical closure. The rocker's x-axis makes the
    loop spatial, so that its three closure rows are independent (a planar loop closed by
    a point constraint has a redundant row, which the compiled plant refuses): the
    passive joints are as many as the closure rows, and the mobility is one per loop.
    At all joints zero the loops are closed parallelograms.

    Returns:
        ``(urdf text, actuated joint names)``.
    """

    def link(name: str, com: str, m: float) -> str:
        i = m * length**2 / 12 + 1e-6
        return (
            f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{m}"/>'
            f'<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="1e-6"/></inertial></link>'
        )

    def joint(name: str, parent: str, child: str, xyz: str, axis: str = "0 1 0") -> str:
        return (
            f'<joint name="{name}" type="revolute"><origin xyz="{xyz}"/>'
            f'<parent link="{parent}"/><child link="{child}"/><axis xyz="{axis}"/>'
            '<limit lower="-3.14" upper="3.14" effort="10" velocity="20"/></joint>'
        )

    parts = ['<?xml version="1.0"?>', f'<robot name="ladder-{n}">', link("base", "0 0 0", 0.5)]
    ground = "base"
    for k in range(n):
        parts += [
            link(f"crank_{k}", f"0 0 {length / 2}", mass),
            joint(f"crank_{k}", ground, f"crank_{k}", "0 0 0"),
            link(f"rocker_{k}_u", "0 0 0", 1e-3),
            joint(f"rocker_{k}_y", ground, f"rocker_{k}_u", f"{width} 0 0"),
            link(f"rocker_{k}", f"0 0 {length / 2}", mass),
            joint(f"rocker_{k}_x", f"rocker_{k}_u", f"rocker_{k}", "0 0 0", "1 0 0"),
            link(f"coupler_{k}", f"{width / 2} 0 0", mass),
            joint(f"coupler_{k}", f"crank_{k}", f"coupler_{k}", f"0 0 {length}"),
            f'<loop name="closure_{k}" type="spherical">'
            f'<link1 link="coupler_{k}" xyz="{width} 0 0"/>'
            f'<link2 link="rocker_{k}" xyz="0 0 {length}"/></loop>',
        ]
        ground = f"coupler_{k}" if stacked else "base"
    parts.append("</robot>")
    return "\n".join(parts), [f"crank_{k}" for k in range(n)]


def _chain(name: str) -> ClosedChain:
    if name == "itd2":
        return Robot.itd2().chain()
    if name.startswith(("ladder-", "fan-")):
        urdf, actuated = ladder_urdf(int(name.split("-")[1]), stacked=name.startswith("ladder-"))
        return ClosedChain.from_urdf(urdf, actuated, root="free")  # hand-held, held still
    return ClosedChain.example(name)


def measure(name: str, repeat: int, plant_steps: int, id_calls: int) -> dict:
    """One robot's costs [µs], alternated round by round (see the module)."""
    chain = _chain(name)
    model = chain.model
    base = BodyState.at_rest(np.eye(4)) if chain.root == "free" else None
    q = chain.q_reference
    rng = np.random.default_rng(3)
    na = chain.n_actuated
    v, a = chain.complete(q, 0.1 * rng.standard_normal(na), rng.standard_normal(na), base)
    zero = np.zeros(model.nv)
    static = np.asarray(chain.inverse_dynamics(q, zero, zero).actuator, dtype=float)
    data = model.createData()
    plant = Plant(chain, PlantConfig(step=STEP_S, formulation="constraint_dynamics"))
    reduced = Plant(chain, PlantConfig(step=STEP_S, formulation="reduced"))
    out_q = np.empty((plant_steps, model.nq))
    out_v, out_r = np.empty((plant_steps, model.nv)), np.empty(plant_steps)
    held = motion.StaticPose(np.eye(4)) if plant.hand_held else None
    grid = None
    if plant.hand_held:
        grid = plant.base_grid(held, plant.grid_times(plant_steps))
    v0 = np.zeros(model.nv)

    def our_steps(plant=plant):
        failed = plant.steps_into(q, v0, 0.0, static, out_q, out_v, out_r, held, grid)
        if failed is not None:
            raise RuntimeError(f"{name}: our plant failed at step {failed[0]}: {failed[1]}")

    mj = MujocoPlant(chain, timestep=STEP_S, solref=SOLREF)
    from mujoco import rollout as native

    mjm, mjd, mjs = mj._mj, mj.model, mj.data
    spec = mjm.mjtState.mjSTATE_FULLPHYSICS
    mj.set_state(q, v0)
    start = np.empty(mjm.mj_stateSize(mjd, spec))
    mjm.mj_getState(mjd, mjs, start, spec)
    control = np.zeros((1, plant_steps, mjd.nu))
    control[0, :, mj._ctrl] = static[:, None]

    def mujoco_steps():
        native.rollout(mjd, mjs, start[None], control)

    calls = {
        "rnea": (lambda: pin.rnea(model, data, q, v, a), id_calls),
        "crba": (lambda: pin.crba(model, data, q), id_calls),
        "inverse_dynamics": (lambda: chain.inverse_dynamics(q, v, a), id_calls),
        "plant_step": (our_steps, plant_steps),
        "plant_step_reduced": (lambda: our_steps(reduced), plant_steps),
        "mujoco_step": (mujoco_steps, plant_steps),
    }
    runs: dict = {key: [] for key in calls}
    for _ in range(repeat):
        for key, (call, per) in calls.items():
            t0 = CLOCK()
            for _ in range(id_calls if key in ("rnea", "crba", "inverse_dynamics") else 1):
                call()
            runs[key].append((CLOCK() - t0) / per * 1e6)
    row = {
        "n_bodies": model.nbodies - 1,
        "n_loops": len(chain.constraint_models),
        "n_constraint_rows": int(chain.clm.n_constraints),
        "nv": model.nv,
        "n_actuated": na,
        "root": chain.root,
        "plant_backend": plant.backend,
        "plant_reduced_backend": reduced.backend,
        "mujoco_nv": int(mjd.nv),
        **{f"{key}_us": spread(x, "_us") for key, x in runs.items()},
    }
    row["reduced_split"] = (
        SPLITS[reduced.compiled.chain._core.reduced_split]
        if reduced.backend == "compiled"
        else None
    )
    # MuJoCo resets a state that blows up (and warns): its cost is then not a step's
    row["mujoco_unstable"] = bool(mjs.warning[mjm.mjtWarning.mjWARN_BADQACC].number) or bool(
        mjs.warning[mjm.mjtWarning.mjWARN_BADQVEL].number
    )
    row["id_to_rnea"] = float(np.median(np.array(runs["inverse_dynamics"]) / runs["rnea"]))
    row["crba_share_of_reduced_step"] = float(
        np.median(CRBA_PER_REDUCED_STEP * np.array(runs["crba"]) / runs["plant_step_reduced"])
    )
    row["plant_to_mujoco"] = float(np.median(np.array(runs["plant_step"]) / runs["mujoco_step"]))
    row["plant_reduced_to_mujoco"] = float(
        np.median(np.array(runs["plant_step_reduced"]) / runs["mujoco_step"])
    )
    for key in ("plant_step", "plant_step_reduced", "mujoco_step"):
        row[f"{key.replace('_step', '')}_second_s"] = row[f"{key}_us"]["median_us"] * 1e-6 / STEP_S
    return row


TIMED = (
    "inverse_dynamics_us",
    "rnea_us",
    "crba_us",
    "plant_step_us",
    "plant_step_reduced_us",
    "mujoco_step_us",
)
"""The quantities whose exponents are fitted."""


def exponents(rows: dict, family: str, sizes: tuple) -> dict:
    """Least-squares slopes of log(median cost) on log(N) over ``family``'s ``sizes`` (at
    small N a call's fixed cost flattens the slope: :func:`run` also fits N >= 8)."""
    n = np.log(np.array(sizes, dtype=float))
    out = {}
    for key in TIMED:
        cost = np.log([rows[f"{family}-{k}"][key]["median_us"] for k in sizes])
        out[key.removesuffix("_us")] = float(np.polyfit(n, cost, 1)[0])
    return out


def run(quick: bool = False) -> dict:
    load_before = load_average()
    sizes = LADDER_QUICK if quick else LADDER
    repeat = 3 if quick else 9
    rows = {}
    for name in (*SHIPPED, *(f"{f}-{k}" for f in FAMILIES for k in sizes)):
        rows[name] = measure(name, repeat, 50 if quick else 1000, 20 if quick else 200)
    import mujoco

    large = tuple(k for k in sizes if k >= 8)
    return {
        "step_s": STEP_S,
        "mujoco_solref": list(SOLREF),
        "robots": rows,
        "families": list(FAMILIES),
        "ladder_sizes": list(sizes),
        "exponents_in_loops": {f: exponents(rows, f, sizes) for f in FAMILIES},
        "exponents_in_loops_from_8": (
            {f: exponents(rows, f, large) for f in FAMILIES} if len(large) >= 2 else None
        ),
        "goal_exponent": 1.5,
        **provenance(load_before, mujoco=mujoco.__version__),
    }


def plot(res: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = res["ladder_sizes"]
    rows = res["robots"]
    fig, ax = plt.subplots(figsize=(7.2, 5.2))
    labels = {
        "inverse_dynamics_us": "closed-loop ID",
        "crba_us": "pin.crba",
        "plant_step_us": "step, constraintDynamics",
        "plant_step_reduced_us": "step, reduced",
        "mujoco_step_us": "MuJoCo step (native)",
    }
    styles = {"ladder": ("o-", "tower"), "fan": ("s--", "fan")}
    tail = res.get("exponents_in_loops_from_8")
    colors = {key: f"C{i}" for i, key in enumerate(labels)}
    for family in res["families"]:
        style, word = styles[family]
        for key, label in labels.items():
            y = [rows[f"{family}-{k}"][key]["median_us"] for k in sizes]
            name = key.removesuffix("_us")
            slope = f"N^{res['exponents_in_loops'][family][name]:.2f}"
            if tail:
                slope += f", N>=8: N^{tail[family][name]:.2f}"
            ax.loglog(sizes, y, style, color=colors[key], ms=4, label=f"{word}: {label} ({slope})")
            if key == "mujoco_step_us":  # MuJoCo reset a state that blew up: open markers
                bad = [
                    (k, c)
                    for k, c in zip(sizes, y, strict=True)
                    if rows[f"{family}-{k}"]["mujoco_unstable"]
                ]
                if bad:
                    ax.loglog(*zip(*bad, strict=True), style[0], mfc="white", color=colors[key],
                              ms=6)  # fmt: skip
    for name in SHIPPED:
        r = rows[name]
        for key, marker in (("inverse_dynamics_us", "D"), ("plant_step_us", "^")):
            ax.loglog(r["n_loops"], r[key]["median_us"], marker, color="0.4", ms=5)
            ax.annotate(name, (r["n_loops"], r[key]["median_us"]), fontsize=6, color="0.3")
    ax.set_xlabel("loops N (four-bar tower: solid, fan: dashed; open: MuJoCo reset; grey: shipped)")
    ax.set_ylabel("CPU time per call or 1 ms step [µs]")
    ax.legend(fontsize=5.5, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = parser(__doc__, quick="the family up to N = 4, 3 repeats")
    p.add_argument("--plot", metavar="PNG", help="the log-log plot")
    args = p.parse_args(argv)
    res = run(quick=args.quick)
    for name, r in res["robots"].items():
        ident, step = r["inverse_dynamics_us"]["median_us"], r["plant_step_us"]["median_us"]
        print(
            f"{name}: {r['n_loops']} loops, nv {r['nv']}: ID {ident:.1f} us "
            f"({r['id_to_rnea']:.2f}x rnea), plant step {step:.0f} us ({r['plant_backend']}), "
            f"reduced {r['plant_step_reduced_us']['median_us']:.0f} us, "
            f"MuJoCo {r['mujoco_step_us']['median_us']:.0f} us ({r['plant_to_mujoco']:.2f}x"
            f"{'; MuJoCo unstable at this step: reset' if r['mujoco_unstable'] else ''})"
        )
    sizes = res["ladder_sizes"]
    for label, key in (
        (f"N = {sizes[0]}-{sizes[-1]}", "exponents_in_loops"),
        ("N >= 8", "exponents_in_loops_from_8"),
    ):
        for family, fit in (res[key] or {}).items():
            print(
                f"{family} exponents in N ({label}): "
                + ", ".join(f"{k} {x:.2f}" for k, x in fit.items())
                + f" (goal <= {res['goal_exponent']:g} for ID and plant step)"
            )
    if args.plot:
        plot(res, args.plot)
        print(f"wrote {args.plot}")
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
