"""The compiled core against Pinocchio's own RNEA and the Python path, ratios in one run.

Usage: ``python benchmarks/bench_core.py [--json PATH] [--quick] [--simulate-only]``

Measures (medians and minima of repeated runs, one process, this machine; the calls are
timed in the process's CPU time, ``CLOCK``: on the shared 2-core machine a call's wall
time is mostly its wait for a core; ``simulate()`` records its wall time beside it):

* closed-loop inverse dynamics, (q, v, a) -> actuator, closure and root forces,
  one call from Python, against one ``pin.rnea`` call on the same model
  (goal <= 5x), and batched over N states per state against Pinocchio's own batched
  RNEA (``pin.rneaInParallel`` on one thread, a ``ModelPool`` of one: its native loop
  over the batch, no Python per state) (goal <= 3x; the ratio to one ``pin.rnea`` call
  is kept beside it);
* ``Robot.actuator_forces(..., "pinocchio_lumped")`` end to end (tool and base
  motion in, forces out), compiled against the Python path, single and batched, and
  one public call against one ``pin.rnea`` call, the two alternated round by round
  (``public_single_vs_rnea``; goal <= 5x), and so the generic public call,
  ``ClosedChain.inverse_dynamics(q, v, a)`` of the same model (``chain_single_vs_rnea``);
* ``simulate()`` at the CLI's defaults (RK4, 1 ms plant step, the library's default
  formulation: reduced on the compiled plant) and at a 0.1 ms step, against real time
  (goals >= 10x and >= 2x), in process (``itd_pin.cli.main``), each row after one warm-up
  run; beside them a 1 s run, set-up included (issue 24's goal), the set-up alone (a
  one-sample run), the former default formulation (``--formulation constraint_dynamics``)
  and, for the 10 kHz loop, RK3 reduced at 0.1 ms; each member's error (at 1 ms against
  RK4 at 0.1 ms, at 0.1 ms against RK4 at 0.05 ms; the explicit midpoint rule,
  :data:`RK2_MIDPOINT`, registered for the run only), one plant step's cost per member
  and the default RK4's floor at 0.1 ms, its four ``crba`` (three of them on the model
  without its root joint) and four ``rnea`` timed alone (``rk4_floor_us``;
  ``--simulate-only``: this part alone).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from itd_pin import BodyState, Robot
from itd_pin.compiled import CompiledClosedLoop
from itd_pin.numerics.runge_kutta import Tableau

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/_harness.py
from _harness import finish, load_average, parser, provenance, spread, stats_us

CLOCK = time.process_time
"""The clock of every timing here (the process's CPU time, all its threads)."""


def _states(robot: Robot, strut_model: str, n: int, seed: int = 12):
    rng = np.random.default_rng(seed)
    sys.path.insert(0, "tests")
    from conftest import random_motion_pair

    pairs = [random_motion_pair(robot, rng) for _ in range(n)]
    qva = [robot.state(t, b, strut_model) for t, b in pairs]
    return pairs, [np.array(x) for x in zip(*qva, strict=True)]


def public_vs_rnea(
    robot: Robot, model_name: str, pair: tuple, rnea_args: tuple, repeat: int, number: int = 300
) -> dict:
    """One public ``Robot.actuator_forces(tool, base, model_name)`` call against one
    ``pin.rnea(*rnea_args)`` call (:func:`call_vs_rnea`)."""
    tool, base = pair
    return call_vs_rnea(
        lambda: robot.actuator_forces(tool, base, model_name), rnea_args, repeat, number
    )


def call_vs_rnea(call, rnea_args: tuple, repeat: int, number: int = 300) -> dict:
    """One public call (``call()``) against one ``pin.rnea(*rnea_args)`` call: in each of
    ``repeat`` rounds the two are timed one after the other (``number`` calls each, CPU
    time), so that both see the same load; the ratio's median over the rounds, the ratio of
    the minima, and the medians and minima of each."""
    calls = {"rnea": lambda: pin.rnea(*rnea_args), "public": call}
    runs: dict = {name: [] for name in calls}
    for _ in range(repeat):
        for name, fn in calls.items():
            runs[name].append(stats_us(fn, number, 1, CLOCK)["median_us"])
    rnea, public = np.array(runs["rnea"]), np.array(runs["public"])
    return {
        "rnea": spread(rnea, "_us"),
        "public": spread(public, "_us"),
        "ratio_median": float(np.median(public / rnea)),
        "ratio_of_minima": float(public.min() / rnea.min()),
        "goal": 5.0,
    }


REDUCED = ("--formulation", "reduced")
ORACLE = ("--formulation", "constraint_dynamics")  # the default before issue 24's choice
TEN_KHZ = ("simulate", "--duration", "0.5", "--plant-step", "1e-4")


def _integrator_error(robot: Robot) -> dict:
    """The CLI's default run (2 s, 1 ms plant step) with each integrator against the same
    run on an RK4 plant at 0.1 ms (its own error ~1e-4 of the 1 ms one): the largest
    distance of the tool position and of the sliders over the run [m]."""
    from itd_pin import motion
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    base = motion.sine("x", 1e-3, 12.0)  # the CLI's defaults
    tool = motion.StaticPose(robot.params.tool_home_in_base)

    def sim(method: str, step: float, formulation: str = "constraint_dynamics"):
        plant = PlantConfig(step=step, method=method, formulation=formulation)
        return simulate(
            robot, base, tool, ControllerConfig(), Sensors(BaseSensor(1e-3)), plant, 2.0
        )

    def error(got, ref) -> dict:
        return {
            "tool_position_m": float(
                np.abs(got.tool_in_world[:, :3, 3] - ref.tool_in_world[:, :3, 3]).max()
            ),
            "sliders_m": float(np.abs(got.actuator_q - ref.actuator_q).max()),
            "rms_error_relative": abs(got.rms_m() / ref.rms_m() - 1.0),
        }

    ref = sim("rk4", 1e-4)
    out: dict = {"reference": "rk4, 0.1 ms plant step", "duration_s": 2.0}
    for method in ("rk4", "rk3"):
        out[method] = error(sim(method, 1e-3), ref)
        out[f"{method}_reduced"] = error(sim(method, 1e-3, "reduced"), ref)
    # the 10 kHz loop's members (0.1 ms plant step) against RK4 at half that step
    fine = sim("rk4", 5e-5)
    out["at_0.1ms"] = {"reference": "rk4, 0.05 ms plant step"}
    for method, formulation in (
        ("rk4", "constraint_dynamics"),
        ("rk3", "reduced"),
        ("rk2", "reduced"),
    ):
        got = sim(method, 1e-4, formulation)
        out["at_0.1ms"][_scheme(method, formulation)] = error(got, fine)
    return out


RK2_MIDPOINT = Tableau(
    "rk2",
    c=(0.0, 0.5),
    a=((0.5,),),
    b=(0.0, 1.0),
    b_denominator=1.0,
    order=2,
    summary="explicit midpoint (2 constraintDynamics calls a step)",
)
"""The explicit midpoint rule, the cheapest member measured at 0.1 ms (registered by this
script only: not a plant integrator of the package)."""


def _scheme(method: str, formulation: str) -> str:
    return method if formulation == "constraint_dynamics" else f"{method}_{formulation}"


def _plant_step_cost(robot: Robot, repeat: int) -> dict:
    """[µs] one 1 ms compiled plant step (the CLI's plant, held forces, the CLI's base
    motion on its grid), rk4 and rk3: the floor of one controller sample at the CLI's
    defaults. Median and minimum over ``repeat`` runs of 1000 steps."""
    from itd_pin import motion
    from itd_pin.simulation.plant import Plant, PlantConfig

    base = motion.sine("x", 1e-3, 12.0)
    home = BodyState.at_rest(robot.params.tool_home_in_base)
    n = 1000
    out = {}
    for method, formulation, step in (
        ("rk4", "constraint_dynamics", 1e-3),
        ("rk3", "constraint_dynamics", 1e-3),
        ("rk4", "reduced", 1e-3),
        ("rk3", "reduced", 1e-3),
        ("rk4", "constraint_dynamics", 1e-4),
        ("rk4", "reduced", 1e-4),
        ("rk3", "reduced", 1e-4),
        ("rk2", "reduced", 1e-4),
    ):
        config = PlantConfig(step=step, method=method, formulation=formulation)
        pl = Plant(robot, config)
        grid = pl.base_grid(base, 0.5 * step * np.arange(2 * n + 1))
        q0, v0 = pl.initial_state(home, base.state(0.0))
        qs, vs, res = np.empty((n, pl.model.nq)), np.empty((n, pl.model.nv)), np.empty(n)
        force = np.zeros(pl.n_actuated)
        call = pl.compiled.steps_into

        def steps(pl=pl, grid=grid, q0=q0, v0=v0, qs=qs, vs=vs, res=res, force=force, call=call):
            status, done, _ = call(q0, v0, force, *grid, n, qs, vs, res)
            assert status == 0 and done == n

        label = _scheme(method, formulation) + ("" if step == 1e-3 else "_0.1ms")
        out[label] = {
            k: (x / n if k != "repeats" else x)
            for k, x in stats_us(steps, 1, repeat, CLOCK).items()
        }
    return out


def _rk4_floor(robot: Robot, repeat: int) -> dict:
    """[µs] the Pinocchio calls one reduced RK4 step makes (its floor: four ``rnea`` on the
    model, one per stage, and four ``crba``, world convention: the velocity completion's on
    the model at a step's end state, which serves the next step's first stage, and the three
    later stages' on the model without its root joint, ``pin.buildReducedModel`` with the root
    locked at ``pin.neutral`` as the compiled plant builds it where the root is a free flyer
    with its coordinates first: ``src/plant_dynamics.cpp``, ``init_fixed_root``), timed alone
    from Python (each call's binding included) on the states of the 0.1 ms run
    ``_plant_step_cost`` times: per step, each at the step's end state and velocity with the
    root's acceleration. Median and minimum over ``repeat`` runs of 1000 steps."""
    from itd_pin import motion
    from itd_pin.simulation.plant import Plant, PlantConfig

    base = motion.sine("x", 1e-3, 12.0)
    home = BodyState.at_rest(robot.params.tool_home_in_base)
    n, step = 1000, 1e-4
    pl = Plant(robot, PlantConfig(step=step, method="rk4", formulation="reduced"))
    grid = pl.base_grid(base, 0.5 * step * np.arange(2 * n + 1))
    q0, v0 = pl.initial_state(home, base.state(0.0))
    qs, vs, res = np.empty((n, pl.model.nq)), np.empty((n, pl.model.nv)), np.empty(n)
    status, done, _ = pl.compiled.steps_into(q0, v0, np.zeros(pl.n_actuated), *grid, n, qs, vs, res)
    assert status == 0 and done == n
    model, data = pl.model, pl.model.createData()
    jid = pl.chain.root_joint_id
    root, root_q = model.idx_vs[jid], model.idx_qs[jid]
    assert root == root_q == 0 and model.nqs[jid] == 7  # the fixed-root stages' condition
    fixed = pin.buildReducedModel(model, [jid], pin.neutral(model))
    fixed_data = fixed.createData()
    a0 = np.zeros((n, model.nv))
    a0[:, root : root + 6] = grid[2][2::2]  # the root's acceleration at each end state
    world = pin.Convention.WORLD

    def calls(qs=qs, vs=vs, a0=a0):
        for q, v, a in zip(qs, vs, a0, strict=True):
            pin.crba(model, data, q, world)
            pin.rnea(model, data, q, v, a)
            qf = q[7:]
            for _ in range(3):
                pin.crba(fixed, fixed_data, qf, world)
                pin.rnea(model, data, q, v, a)

    return {
        k: (x / n if k != "repeats" else x) for k, x in stats_us(calls, 1, repeat, CLOCK).items()
    }


def simulate_doc_rows(res: dict) -> list[str]:
    """docs/CORE.md's three ``simulate()`` rows of the goal table, from a result of
    :func:`run` (``tests/simulation/test_simulate_loop.py`` holds the document to the
    committed JSON)."""
    sim = res["simulate"]
    d, p, r3 = sim["cli_defaults"], sim["plant_step_0.1ms"], sim["cli_rk3"]
    one = sim["cli_1s"]

    def verdict(r):
        return "met" if r["faster_than_real_time"] >= r["goal"] else "not met"

    def fastest(r):
        return r["simulated_s"] / r["cpu_min_s"]

    return [
        f"| `simulate()` CLI defaults ≥ 10× real time | {d['faster_than_real_time']:.1f}× "
        f"({d['simulated_s']:g} s in {d['cpu_median_s']:.3f} s of CPU; {fastest(d):.1f}× from "
        f"the fastest of {d['repeats']} runs; wall {d['faster_than_real_time_wall']:.1f}×; "
        f"`--integrator rk3`: {r3['faster_than_real_time']:.1f}×) | {verdict(d)} |",
        f"| `simulate()` 1 s at the CLI's defaults, set-up included, ≥ 10× real time | "
        f"{one['faster_than_real_time']:.1f}× ({one['cpu_median_s']:.3f} s of CPU; "
        f"{fastest(one):.1f}× from the fastest of {one['repeats']} runs{_setup_words(sim)}) "
        f"| {verdict(one)} |",
        f"| `simulate()` 0.1 ms plant step ≥ 2× real time | {p['faster_than_real_time']:.2f}× "
        f"({p['simulated_s']:g} s in {p['cpu_median_s']:.3f} s of CPU; wall "
        f"{p['faster_than_real_time_wall']:.2f}×){_ten_khz_words(sim)}{_ten_khz_floor(sim)} | "
        f"{_ten_khz_verdict(sim)} |",
    ]


TEN_KHZ_MEMBER = "plant_step_0.1ms_rk3_reduced"
"""The 10 kHz loop's cheaper member: Kutta's RK3 on the reduced formulation at 0.1 ms."""


def _ten_khz_words(sim: dict) -> str:
    """``; --integrator rk3: 2.6×, 1.0e-12 m ...``: the cheaper member and its error against
    RK4 at half the step, where the JSON has them."""
    if TEN_KHZ_MEMBER not in sim:
        return ""
    m = sim[TEN_KHZ_MEMBER]
    err = sim.get("integrator_error", {}).get("at_0.1ms", {}).get("rk3_reduced", {})
    words = f"; `--integrator rk3`: {m['faster_than_real_time']:.2f}×"
    if "tool_position_m" in err:
        words += f", its tool {err['tool_position_m']:.1e} m from RK4 at 0.05 ms"
    return words


def _ten_khz_floor(sim: dict) -> str:
    """``; one RK4 step alone 34 µs, its Pinocchio calls ... 25 µs, the run beyond its 5000
    steps timed alone 103 ms``: the default's own step, its floor (:func:`_rk4_floor`) and
    what the run costs beyond that many steps each at the held step's cost (the Python
    around the loop and whatever a step in the loop costs more), where the JSON has them."""
    step = sim.get("plant_step_us", {}).get("rk4_reduced_0.1ms")
    floor = sim.get("rk4_floor_us")
    if step is None or floor is None:
        return ""
    p = sim["plant_step_0.1ms"]
    steps = round(p["simulated_s"] / 1e-4)
    rest = p["cpu_median_s"] - steps * step["median_us"] * 1e-6
    return (
        f"; one RK4 step alone {step['median_us']:.0f} µs, its Pinocchio calls (4 `crba`, 3 "
        f"of them without the root joint, 4 `rnea`) {floor['median_us']:.0f} µs, the run "
        f"beyond its {steps} steps timed alone {rest * 1e3:.0f} ms"
    )


def _ten_khz_verdict(sim: dict) -> str:
    """``met`` when the default or the cheaper member reaches the goal (naming which)."""
    p = sim["plant_step_0.1ms"]
    if p["faster_than_real_time"] >= p["goal"]:
        return "met"
    m = sim.get(TEN_KHZ_MEMBER)
    if m is not None and m["faster_than_real_time"] >= p["goal"]:
        return "met with `--integrator rk3`; not with the default RK4"
    return "not met"


def _setup_words(sim: dict) -> str:
    """``; set-up 12 ms, constraintDynamics 7.1×``: the one-sample run's CPU (the set-up)
    and the 1 s run on the former default, where the JSON has them."""
    words = ""
    if "cli_setup" in sim:
        words += f"; set-up (a one-sample run) {sim['cli_setup']['cpu_median_s'] * 1e3:.0f} ms"
    if "cli_1s_constraint_dynamics" in sim:
        words += (
            f"; `--formulation constraint_dynamics`, the former default: "
            f"{sim['cli_1s_constraint_dynamics']['faster_than_real_time']:.1f}×"
        )
    return words


def run(quick: bool = False) -> dict:
    robot = Robot.itd2()
    load_before = load_average()
    repeat = 5 if quick else 9
    n_batch = 200 if quick else 1000
    out: dict = {"inverse_dynamics": {}, "actuator_forces": {}, "simulate": {}}
    idx = robot.indices
    root = np.arange(6)
    for strut_model in ("lumped", "distributed"):
        clm = robot.closed_loop(strut_model)
        model, data = clm.model, clm.model.createData()
        core = CompiledClosedLoop.from_closed_loop_model(clm)
        pairs, (qs, vs, as_) = _states(robot, strut_model, n_batch)
        q, v, a = qs[0], vs[0], as_[0]
        rnea = stats_us(lambda: pin.rnea(model, data, q, v, a), 2000, repeat, CLOCK)  # noqa: B023
        single = stats_us(
            lambda: core.inverse_dynamics(q, v, a, idx.slider_v, root),  # noqa: B023
            2000,
            repeat,
            CLOCK,
        )
        batch = stats_us(
            lambda: core.inverse_dynamics_batch(qs, vs, as_, idx.slider_v, root),  # noqa: B023
            1,
            repeat,
            CLOCK,
        )
        batch = {k: (x / n_batch if k != "repeats" else x) for k, x in batch.items()}
        pool = pin.ModelPool(model, 1)
        taus = np.zeros((model.nv, n_batch), order="F")
        q_cols, v_cols, a_cols = qs.T, vs.T, as_.T  # (nq, N), (nv, N): Pinocchio's layout
        rnea_batch = stats_us(
            lambda: pin.rneaInParallel(1, pool, q_cols, v_cols, a_cols, taus),  # noqa: B023
            1,
            repeat,
            CLOCK,
        )
        rnea_batch = {k: (x / n_batch if k != "repeats" else x) for k, x in rnea_batch.items()}
        if not np.allclose(taus[:, 0], pin.rnea(model, data, q, v, a), rtol=0, atol=1e-9):
            raise RuntimeError("the batched RNEA disagrees with pin.rnea")
        chain = robot.chain(strut_model)
        chain_vs_rnea = call_vs_rnea(
            lambda: chain.inverse_dynamics(q, v, a),  # noqa: B023
            (model, data, q, v, a),
            repeat,
        )
        out["inverse_dynamics"][strut_model] = {
            "nv": model.nv,
            "chain_single_vs_rnea": chain_vs_rnea,
            "rnea": rnea,
            "compiled_single": single,
            "compiled_batched_per_state": batch,
            "rnea_batched_per_state": rnea_batch,
            "batch_size": n_batch,
            "ratio_single_to_rnea": single["median_us"] / rnea["median_us"],
            "ratio_batched_to_rnea": batch["median_us"] / rnea["median_us"],
            "ratio_batched_to_rnea_batched": batch["median_us"] / rnea_batch["median_us"],
            "goal_single": 5.0,
            "goal_batched": 3.0,
        }
        tool = BodyState.stack([t for t, _ in pairs])
        base = BodyState.stack([b for _, b in pairs])
        name = f"pinocchio_{strut_model}"
        row = {}
        for backend, number in (("compiled", 200), ("python", 50)):
            row[f"{backend}_single"] = stats_us(
                lambda b=backend, p=pairs[0], m=name: robot.actuator_forces(*p, m, backend=b),
                number,
                repeat,
                CLOCK,
            )
            stats = stats_us(
                lambda b=backend, t=tool, s=base, m=name: robot.actuator_forces(t, s, m, backend=b),
                1,
                3,
                CLOCK,
            )
            row[f"{backend}_batched_per_state"] = {
                k: (x / n_batch if k != "repeats" else x) for k, x in stats.items()
            }
        row["rnea_us"] = rnea["median_us"]
        row["public_single_vs_rnea"] = public_vs_rnea(
            robot, name, pairs[0], (model, data, q, v, a), repeat
        )
        row["speedup_single"] = (
            row["python_single"]["median_us"] / row["compiled_single"]["median_us"]
        )
        out["actuator_forces"][strut_model] = row
    out["simulate"] = simulate_part(robot, quick, repeat)
    out.update(provenance(load_before, pinocchio_core_built_against=pin.__version__))
    return out


def simulate_part(robot: Robot, quick: bool, repeat: int) -> dict:
    """``simulate()`` against real time at the CLI's defaults and beside them (the reduced
    formulation, the 10 kHz loop's members), each member's error, one plant step's cost. The
    explicit midpoint rule (:data:`RK2_MIDPOINT`) is registered for the run only."""
    from itd_pin.cli import main as cli_main
    from itd_pin.numerics.runge_kutta import INTEGRATORS, register_integrator

    register_integrator(RK2_MIDPOINT)
    try:
        return _simulate_rows(robot, quick, repeat, cli_main)
    finally:
        del INTEGRATORS["rk2"]


def _simulate_rows(robot: Robot, quick: bool, repeat: int, cli_main) -> dict:
    out: dict = {}
    # simulate(): the CLI's defaults (1 ms plant step, 2 s) and the library's 0.1 ms step
    # the CLI's defaults: RK4 at 1 ms, the reduced formulation on the compiled plant
    # (DEFAULT_FORMULATION); each row's first run is a warm-up, not counted
    for label, argv, sim_s, goal in (
        ("cli_defaults", ["simulate", "--duration", "2"], 2.0, 10.0),
        ("plant_step_0.1ms", [*TEN_KHZ], 0.5, 2.0),
        ("cli_rk3", ["simulate", "--duration", "2", "--integrator", "rk3"], 2.0, None),
        # issue 24's goal is a 1 s run, set-up included; the set-up alone (one sample)
        ("cli_1s", ["simulate", "--duration", "1"], 1.0, 10.0),
        ("cli_setup", ["simulate", "--duration", "0.001"], 0.001, None),
        # the default before issue 24's choice: Pinocchio's constraintDynamics
        ("cli_1s_constraint_dynamics", ["simulate", "--duration", "1", *ORACLE], 1.0, 10.0),
        ("cli_constraint_dynamics", ["simulate", "--duration", "2", *ORACLE], 2.0, 10.0),
        ("plant_step_0.1ms_constraint_dynamics", [*TEN_KHZ, *ORACLE], 0.5, 2.0),
        # the 10 kHz loop's cheapest member within the 1 ms default's error
        ("plant_step_0.1ms_rk3_reduced", [*TEN_KHZ, "--integrator", "rk3", *REDUCED], 0.5, 2.0),
    ):
        walls, cpus = [], []
        c0 = CLOCK()
        cli_main(argv)  # the warm-up: the first run of a row (its cost kept apart)
        first = CLOCK() - c0
        for _ in range(3 if quick else 5):
            t0, c0 = time.perf_counter(), CLOCK()
            cli_main(argv)
            walls.append(time.perf_counter() - t0)
            cpus.append(CLOCK() - c0)
        out[label] = {
            "argv": argv,
            "cpu_warm_up_s": first,
            "repeats": len(walls),
            "simulated_s": sim_s,
            "cpu_median_s": float(np.median(cpus)),
            "cpu_min_s": float(np.min(cpus)),
            "wall_median_s": float(np.median(walls)),
            "wall_min_s": float(np.min(walls)),
            "faster_than_real_time": sim_s / float(np.median(cpus)),
            "faster_than_real_time_wall": sim_s / float(np.median(walls)),
            "goal": goal,
        }
    out["integrator_error"] = _integrator_error(robot)
    out["plant_step_us"] = _plant_step_cost(robot, repeat)
    out["rk4_floor_us"] = _rk4_floor(robot, repeat)
    return out


def _print_simulate(res: dict) -> None:
    """The simulate part's lines."""
    for label, r in res["simulate"].items():
        if label in ("integrator_error", "plant_step_us", "rk4_floor_us"):
            continue
        goal, fast = r["goal"], r["faster_than_real_time"]
        if label == "cli_setup":
            print(
                f"simulate set-up (a one-sample run): {r['cpu_median_s'] * 1e3:.1f} ms of CPU "
                f"(min {r['cpu_min_s'] * 1e3:.1f}; first run {r['cpu_warm_up_s'] * 1e3:.1f})"
            )
            continue
        ok = "" if goal is None else f" (goal >= {goal:g}: {'met' if fast >= goal else 'NOT met'})"
        print(
            f"simulate ({label}): {r['simulated_s']:g} s in {r['cpu_median_s']:.3f} s of CPU "
            f"(min {r['cpu_min_s']:.3f}; wall {r['wall_median_s']:.3f}): "
            f"{r['faster_than_real_time']:.1f}x real time{ok}"
        )
    for method, r in res["simulate"]["plant_step_us"].items():
        step = "0.1 ms" if method.endswith("_0.1ms") else "1 ms"
        print(
            f"plant step alone ({method}, {step}): {r['median_us']:.1f} us (min {r['min_us']:.1f})"
        )
    if "rk4_floor_us" in res["simulate"]:
        r = res["simulate"]["rk4_floor_us"]
        print(
            f"a reduced RK4 step's Pinocchio calls alone (4 crba, 3 without the root joint, "
            f"+ 4 rnea, from Python): "
            f"{r['median_us']:.1f} us (min {r['min_us']:.1f})"
        )
    err = res["simulate"]["integrator_error"]
    rows = [
        (m, "1 ms", err[m], err["reference"]) for m in ("rk4", "rk3", "rk4_reduced", "rk3_reduced")
    ]
    fine = err["at_0.1ms"]
    rows += [(m, "0.1 ms", e, fine["reference"]) for m, e in fine.items() if m != "reference"]
    for method, step, e, reference in rows:
        print(
            f"simulate integrator {method} at {step} vs {reference} (CLI defaults, "
            f"{err['duration_s']:g} s): tool position {e['tool_position_m']:.2g} m, sliders "
            f"{e['sliders_m']:.2g} m, rms error {e['rms_error_relative']:.1g} relative"
        )


def main(argv: list[str] | None = None) -> int:
    cli = parser(__doc__, quick="fewer repeats, smaller batch")
    cli.add_argument(
        "--doc-rows",
        metavar="JSON",
        help="print docs/CORE.md's simulate() rows from a written JSON and exit",
    )
    cli.add_argument(
        "--simulate-only",
        action="store_true",
        help="run the simulate() part alone (printed, and written as {'simulate': ...})",
    )
    args = cli.parse_args(argv)
    if args.simulate_only:
        res = {"simulate": simulate_part(Robot.itd2(), args.quick, 5 if args.quick else 9)}
        _print_simulate(res)
        finish(res, args.json)
        return 0
    if args.doc_rows:
        import json

        print("\n".join(simulate_doc_rows(json.loads(Path(args.doc_rows).read_text()))))
        return 0
    res = run(args.quick)
    for sm, r in res["inverse_dynamics"].items():
        print(
            f"closed-loop ID ({sm}, nv={r['nv']}): rnea {r['rnea']['median_us']:.2f} us, "
            f"compiled single {r['compiled_single']['median_us']:.2f} us "
            f"({r['ratio_single_to_rnea']:.2f}x rnea, goal <= 5: "
            f"{'met' if r['ratio_single_to_rnea'] <= 5 else 'NOT met'}), batched "
            f"{r['compiled_batched_per_state']['median_us']:.2f} us/state against batched rnea "
            f"{r['rnea_batched_per_state']['median_us']:.2f} us/state "
            f"({r['ratio_batched_to_rnea_batched']:.2f}x, goal <= 3: "
            f"{'met' if r['ratio_batched_to_rnea_batched'] <= 3 else 'NOT met'}; "
            f"{r['ratio_batched_to_rnea']:.2f}x one rnea call)"
        )
        pr = r["chain_single_vs_rnea"]
        print(
            f"ClosedChain.inverse_dynamics ({sm}) single call against one rnea, alternated: "
            f"{pr['public']['median_us']:.1f} us against {pr['rnea']['median_us']:.2f} us, "
            f"{pr['ratio_median']:.2f}x (goal <= 5: "
            f"{'met' if pr['ratio_median'] <= 5 else 'NOT met'})"
        )
    for sm, r in res["actuator_forces"].items():
        print(
            f"actuator_forces(pinocchio_{sm}): compiled "
            f"{r['compiled_single']['median_us']:.1f} us, "
            f"python {r['python_single']['median_us']:.1f} us single; batched per state "
            f"compiled {r['compiled_batched_per_state']['median_us']:.1f} us, python "
            f"{r['python_batched_per_state']['median_us']:.1f} us"
        )
        pr = r["public_single_vs_rnea"]
        print(
            f"actuator_forces(pinocchio_{sm}) single call against one rnea, alternated: "
            f"{pr['public']['median_us']:.1f} us against {pr['rnea']['median_us']:.2f} us, "
            f"{pr['ratio_median']:.2f}x (goal <= 5: "
            f"{'met' if pr['ratio_median'] <= 5 else 'NOT met'})"
        )
    _print_simulate(res)
    finish(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
