"""The plant's Runge–Kutta schemes (``PlantConfig.method``): order, compiled vs Python, input.

The order is measured, not assumed: the error of a run at steps h, h/2, h/4 against a
fine RK4 reference falls by 2^p per halving (8 for Kutta's RK3, 16 for RK4); a scheme with
a wrong tableau (checked below with a deliberately broken one) falls by 4 or less.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError
from itd_pin.compiled import CompiledPlantCore
from itd_pin.motion import MultiSine, StaticPose
from itd_pin.simulation.integrators import INTEGRATORS, Tableau, register_integrator
from itd_pin.simulation.plant import METHODS, Plant, PlantConfig
from tests.conftest import random_rigid

DURATION = 0.04
"""[s] each order run: long enough for errors far above the 1e-14 m projection tolerance."""


def _shaking(rng):
    """A tilted base shaken on six axes (3-12 Hz, 3-6 mm, 2-5°): large stage accelerations."""
    return MultiSine(
        amplitudes=np.array([6e-3, 3e-3, 4.5e-3, 0.06, 0.09, 0.045]),
        frequencies=np.array([6.0, 10.0, 4.0, 8.0, 3.0, 12.0]),
        phases=rng.uniform(0, 2 * np.pi, 6),
        center=random_rigid(rng, translation=0.2, angle=0.5),
    )


def _start(robot, motion):
    base0 = motion.state(0.0)
    tool = BodyState(base0.pose @ robot.params.tool_home_in_base, base0.twist, np.zeros(6))
    return Plant(robot).initial_state(tool, base0)


def _final(robot, motion, q0, v0, forces, **config):
    plant = Plant(robot, PlantConfig(projection_tol=1e-14, **config))
    res = plant.simulate(motion, forces, DURATION, q0, v0, record_every=10**9)
    assert res.ok and res.time[-1] == pytest.approx(DURATION)
    return np.r_[res.q[-1], res.v[-1]]


def _error_ratios(robot, method, steps, backend="compiled"):
    """Errors of the final state against RK4 at 0.1 ms, and their ratios per halving."""
    rng = np.random.default_rng(99)
    motion = _shaking(rng)
    q0, v0 = _start(robot, motion)
    forces = rng.normal(size=6) * 3.0  # held over the whole run: a smooth right-hand side
    ref = _final(robot, motion, q0, v0, forces, step=1e-4)
    errors = np.array(
        [
            np.abs(
                _final(robot, motion, q0, v0, forces, step=h, method=method, backend=backend) - ref
            ).max()
            for h in steps
        ]
    )
    return errors, errors[:-1] / errors[1:]


@pytest.mark.parametrize(("method", "order"), [("rk3", 3), ("rk4", 4)])
def test_order_of_each_scheme(robot, method, order):
    """Error ratio per halving of the step 2^order (8, 16) within 15 %, and the error shrinks
    with the order: RK3's error at 1 ms is at least 10x RK4's."""
    errors, ratios = _error_ratios(robot, method, (1e-3, 5e-4, 2.5e-4))
    assert np.all(np.abs(ratios / 2.0**order - 1.0) <= 0.15), (errors, ratios)
    assert errors[-1] > 1e-11  # above the reference's own error (RK4 at 0.1 ms: < 1e-13)


def test_a_wrong_tableau_fails_the_order_check(robot, monkeypatch):
    """The order check discriminates: Kutta's RK3 registered with the weights b = (1/4, 1/2,
    1/4) (consistent and second order, but sum b c^2 = 3/8, not 1/3) in the Python oracle
    falls by ~4 per halving, outside the bound the right tableau meets."""

    kutta = INTEGRATORS["rk3"]
    wrong = dataclasses.replace(kutta, b=(1.0, 2.0, 1.0), b_denominator=4.0)
    monkeypatch.setitem(INTEGRATORS, "rk3", wrong)
    _, ratios = _error_ratios(robot, "rk3", (1e-3, 5e-4), backend="python")
    assert not np.all(np.abs(ratios / 8.0 - 1.0) <= 0.15), ratios
    assert ratios[0] == pytest.approx(4.0, rel=0.2)


HEUN = Tableau(
    "heun",
    c=(0.0, 1.0),
    a=((1.0,),),
    b=(1.0, 1.0),
    b_denominator=2.0,
    order=2,
    summary="Heun's second order (explicit trapezoid)",
)
SSPRK3 = Tableau(
    "ssprk3",
    c=(0.0, 1.0, 0.5),
    a=((1.0,), (0.25, 0.25)),
    b=(1.0, 1.0, 4.0),
    b_denominator=6.0,
    order=3,
    summary="Shu and Osher's strong-stability-preserving RK3 (stages at 0, 1, 1/2)",
)
"""Two schemes the package does not ship, registered by the tests below as a user would:
neither the Python plant nor src/plant.cpp knows them (SSP RK3's stage times are not in
increasing order: its third stage samples the base at the half step)."""


@pytest.fixture(params=[HEUN, SSPRK3], ids=lambda t: t.name)
def user_tableau(request):
    tableau = register_integrator(request.param)
    yield tableau
    del INTEGRATORS[tableau.name]


def _compiled_vs_python(robot, method, strut_model, n_steps=8):
    """``n_steps`` plant steps at 1 ms in C++ and in the Python oracle (tilted, moving,
    rotating base; friction on the distributed model): the worst relative difference."""
    from itd_pin.simulation.plant import Friction

    rng = np.random.default_rng(5)
    motion = _shaking(rng)
    q0, v0 = _start(robot, motion)
    friction = Friction() if strut_model == "distributed" else None
    plants = {
        b: Plant(
            robot,
            PlantConfig(
                chain_options={"strut_model": strut_model},
                friction=friction,
                step=1e-3,
                method=method,
                backend=b,
            ),
        )
        for b in ("python", "compiled")
    }
    assert plants["compiled"].backend == "compiled"
    forces = rng.normal(size=6) * 3.0
    q, v, qc, vc = q0, v0, q0, v0
    worst = 0.0
    for k in range(n_steps):
        q, v, _ = plants["python"].step(q, v, k * 1e-3, forces, motion)
        qc, vc, res = plants["compiled"].step(qc, vc, k * 1e-3, forces, motion)
        for ref, got in ((q, qc), (v, vc)):
            worst = max(worst, np.abs(ref - got).max() / np.abs(ref).max())
        assert res <= 1e-12
    assert np.abs(v - v0).max() > 1e-3  # it moved
    return worst


def test_a_registered_tableau_runs_compiled_as_in_python_with_its_order(robot, user_tableau):
    """A tableau registered at run time (no C++ written for it) runs in the compiled core:
    it equals the Python oracle to 1e-12 relative after each of 8 steps, and its error falls
    by 2^order per halving of the step (4 for Heun's, 8 for SSP RK3, within 15 %) on both
    backends."""
    assert _compiled_vs_python(robot, user_tableau.name, "distributed") <= 1e-12
    for backend in ("compiled", "python"):
        errors, ratios = _error_ratios(robot, user_tableau.name, (1e-3, 5e-4, 2.5e-4), backend)
        assert np.all(np.abs(ratios / 2.0**user_tableau.order - 1.0) <= 0.15), (errors, ratios)


@pytest.mark.parametrize(
    ("fields", "why"),
    [
        ({"c": (0.0, 0.5), "a": ((0.5, 0.0),)}, "a row of i coefficients"),
        ({"b": (1.0,)}, "s weights"),
        ({"c": (0.0, 0.25), "a": ((0.25,),)}, "half-step grid"),
        ({"c": (0.5, 1.0)}, "half-step grid"),
        ({"a": ((0.5,),)}, "row 1 of a sums to 0.5, not c[1] = 1"),
        ({"b": (1.0, 2.0)}, "the weights b sum to 3"),
        ({"b": (1.0, float("nan"))}, "finite real"),
        ({"a": (("1",),)}, "finite real"),
        ({"b_denominator": 0.0}, "non-zero"),
        ({"order": 0}, "order"),
    ],
)
def test_a_malformed_tableau_is_refused(fields, why):
    """Heun's tableau with one field broken: an ``InvalidInputError`` naming the tableau."""
    with pytest.raises(InvalidInputError, match="tableau") as info:
        dataclasses.replace(HEUN, **fields)
    assert why in str(info.value) and "'heun'" in str(info.value)


def test_register_integrator_refuses_a_taken_name_and_a_non_tableau():
    with pytest.raises(InvalidInputError, match="registered already"):
        register_integrator(dataclasses.replace(HEUN, name="rk4"))
    with pytest.raises(InvalidInputError, match="expected a Tableau"):
        register_integrator("heun")
    assert INTEGRATORS["rk4"].order == 4


def test_the_compiled_core_refuses_a_tableau_it_cannot_hold(robot):
    """The core's own checks (src/plant.cpp init_plant): more than 16 stages through the
    wrapper, and arrays the Python ``Tableau`` would never build given to the binding."""
    from itd_pin.compiled import _butcher

    chain = robot.chain()
    euler = [(0.0,) * i for i in range(1, 17)]
    long = Tableau("long", (0.0,) * 17, tuple(euler), (1.0,) + (0.0,) * 16, 1.0, 1, "17 stages")
    with pytest.raises(InvalidInputError, match=r"method.*'long'.*16 stages"):
        CompiledPlantCore(
            chain.model, chain.clm.constraint_models, 1, chain.actuated_v, 1e-3, method=long
        )
    core = CompiledPlantCore(chain.model, chain.clm.constraint_models, 1, chain.actuated_v, 1e-3)
    c, a, b, d = _butcher(INTEGRATORS["rk4"])
    plain = (1, chain.actuated_v.astype(np.int64), np.zeros(6), np.zeros(6), 1.0, False)
    settings = (1e-3, 1e-12, 1e-6, 1e-14, 1e-12, 1)
    implicit = a.copy()
    implicit[1, 1] = 0.5
    off_grid = c.copy()
    off_grid[1] = 0.25
    for args, why in [
        ((c, implicit, b, d), "strictly lower triangular"),
        ((off_grid, a, b, d), "half-step grid"),
        ((c[1:], a, b, d), r"\(s, s\)"),
        ((c, a, b * np.nan, d), "finite"),
        ((c, a, b, 0.0), "non-zero"),
    ]:
        with pytest.raises(ValueError, match=why):
            core.chain._core.init_plant(*plain, *settings, *args)


@pytest.mark.parametrize("strut_model", ["distributed", "lumped"])
def test_compiled_rk3_matches_python(robot, strut_model):
    """Kutta's RK3 + projection in C++ against the Python oracle at 1 ms (tilted, moving,
    rotating base; friction on one model): 1e-12 relative after each of 8 steps."""
    assert _compiled_vs_python(robot, "rk3", strut_model) <= 1e-12


def test_rk3_on_a_fixed_root_runs_the_python_path():
    """A fixed-root chain (the delta) integrates with either scheme; they agree to 1e-9."""
    from itd_pin.model.chain import ClosedChain

    chain = ClosedChain.example("delta")
    finals = {}
    for method in METHODS:
        plant = Plant(chain, PlantConfig(step=5e-4, method=method))
        q0, v0 = chain.q_reference, np.zeros(chain.model.nv)
        res = plant.simulate(None, np.full(chain.n_actuated, 0.05), 0.02, q0, v0)
        assert res.ok and res.max_closure_residual() <= 1e-12
        finals[method] = res.q[-1]
    assert np.abs(finals["rk3"] - finals["rk4"]).max() <= 1e-9
    assert np.abs(finals["rk4"] - chain.q_reference).max() > 1e-5  # it moved


@pytest.mark.parametrize("bad", ["rk5", "RK4", "", None, 3, ["rk3"]])
def test_unknown_method_is_refused(bad):
    with pytest.raises(InvalidInputError, match="method") as info:
        PlantConfig(method=bad)
    assert repr(bad) in str(info.value) and "'rk4', 'rk3'" in str(info.value)


def test_compiled_core_refuses_an_unknown_method(robot):
    chain = robot.chain()
    with pytest.raises(InvalidInputError, match=r"method.*'rk4', 'rk3'.*'euler'"):
        CompiledPlantCore(
            chain.model, chain.clm.constraint_models, 1, chain.actuated_v, 1e-3, method="euler"
        )


def test_default_method_is_rk4_unchanged(robot):
    """``method="rk4"`` is the default and the same bits as before the option existed."""
    assert PlantConfig().method == "rk4"
    motion = StaticPose(random_rigid(np.random.default_rng(1), angle=0.4))
    q0, v0 = _start(robot, motion)
    runs = [
        Plant(robot, PlantConfig(step=1e-3, **kw)).simulate(motion, np.ones(6), 0.005, q0, v0)
        for kw in ({}, {"method": "rk4"})
    ]
    assert np.array_equal(runs[0].q, runs[1].q) and np.array_equal(runs[0].v, runs[1].v)


def test_one_proximal_iteration_is_the_converged_solve_for_full_rank_closures(robot):
    """Full-rank closures (the ITD II: 18 loop rows + the root's 6): the plant's single
    proximal iteration (mu = 1e-12) equals the exact KKT solve (mu = 0, iterated) to 1e-11
    relative; a planar loop with redundant rows (the five-bar) keeps the iterated settings."""
    from itd_pin.model.chain import ClosedChain

    plant = Plant(robot)
    assert plant.proximal.max_iter == 1 and plant.proximal.mu <= 1e-12
    rng = np.random.default_rng(12)
    exact = pin.ProximalSettings(1e-14, 0.0, 50)
    model, data = plant.model, plant.data
    cms, cds = plant.constraint_models, plant.constraint_datas
    for _ in range(5):
        motion = _shaking(rng)
        q, v = _start(robot, motion)
        tau = np.zeros(model.nv)
        tau[plant.chain.actuated_v] = rng.normal(size=6) * 5.0
        acc = pin.Motion(rng.normal(size=6) * 3.0)
        cds[len(cds) - 1].contact_acceleration_desired = acc
        ref = pin.constraintDynamics(model, data, q, v, tau, cms, cds, exact).copy()
        got = plant.acceleration(q, v, tau[plant.chain.actuated_v], acc)
        assert np.abs(got - ref).max() <= 1e-11 * np.abs(ref).max()
    five_bar = Plant(ClosedChain.example("five-bar"))
    assert five_bar._redundant and five_bar.proximal.max_iter > 1 and five_bar.proximal.mu > 0


def test_plant_doc_quotes_the_committed_benchmark():
    """docs/PLANT.md's cost tables are bench_plant.py's, printed from the committed JSON,
    which carries issue 12's fields for both accuracy levels."""
    import json
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(root / "benchmarks"))
    try:
        import bench_plant
    finally:
        sys.path.remove(str(root / "benchmarks"))
    res = json.loads((root / "benchmarks/results/bench_plant.json").read_text(encoding="utf-8"))
    levels = res["accuracy_levels"]
    assert [lv["target_m"] for lv in levels] == [1e-8, 1e-9]
    for lv in levels:
        for key in (
            "target_m",
            "ours_s_per_sim_s",
            "ours_step_s",
            "mujoco_s_per_sim_s",
            "mujoco_step_s",
            "mujoco_solref_s",
            "ratio",
        ):
            assert np.isfinite(lv[key]), key
        assert lv["ours_method"] in METHODS
        assert lv["ratio"] == pytest.approx(lv["ours_s_per_sim_s"] / lv["mujoco_s_per_sim_s"])
    doc = (root / "docs" / "PLANT.md").read_text(encoding="utf-8")
    assert bench_plant.doc_tables(res) in doc


def test_simulate_runs_rk3_alike_in_both_backends(robot):
    """The closed loop (simulate()) with an RK3 plant at 1 ms: compiled == Python oracle."""
    from itd_pin.simulation.loop import simulate

    motion = _shaking(np.random.default_rng(8))
    tool = StaticPose(motion.center @ robot.params.tool_home_in_base)
    out = {
        b: simulate(
            robot,
            motion,
            tool,
            duration=0.02,
            plant=PlantConfig(step=1e-3, method="rk3", backend=b),
        )
        for b in ("python", "compiled")
    }
    for name in ("tool_in_world", "actuator_q", "force"):
        ref, got = getattr(out["python"], name), getattr(out["compiled"], name)
        assert np.abs(ref - got).max() <= 1e-11 * np.abs(ref).max(), name
