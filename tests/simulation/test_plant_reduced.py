"""The plant's reduced formulation (``PlantConfig(formulation="reduced")``, Maggi's form on
the closures' null space) against the oracle, Pinocchio's ``constraintDynamics``.

Asserted: the acceleration at seeded moving states (base twist, tool twist, forces and the
root's prescribed acceleration all non-zero) equal to the oracle's to 1e-10 relative to the
largest acceleration, on both backends; the tool's path over a shaken second within
1e-10 m of the oracle plant's; the compiled form equal to the Python one to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError
from itd_pin.compiled import CompiledPlantCore
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.motion import MultiSine, StaticPose
from itd_pin.numerics.formulations import FORMULATIONS
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import Plant, PlantConfig
from tests.conftest import random_rigid


def _shaking(rng, center=None):
    """A base shaken on six axes (3-12 Hz, 3-6 mm, 2-5°) about ``center`` (default: a random
    tilted pose)."""
    return MultiSine(
        amplitudes=np.array([6e-3, 3e-3, 4.5e-3, 0.06, 0.09, 0.045]),
        frequencies=np.array([6.0, 10.0, 4.0, 8.0, 3.0, 12.0]),
        phases=rng.uniform(0, 2 * np.pi, 6),
        center=random_rigid(rng, translation=0.2, angle=0.5) if center is None else center,
    )


def _states(robot, n, seed=5):
    """n seeded states on the closures: the shaken base at random instants, the tool moving
    with a random twist; with random forces and the base's spatial acceleration there."""
    rng = np.random.default_rng(seed)
    motion = _shaking(rng)
    plant = Plant(robot)
    out = []
    for t in rng.uniform(0.0, 1.0, n):
        base = motion.state(t)
        twist = np.r_[rng.normal(scale=0.05, size=3), rng.normal(scale=0.5, size=3)]
        tool = BodyState(base.pose @ robot.params.tool_home_in_base, twist, np.zeros(6))
        q, v = plant.initial_state(tool, base)
        acc = plant.base_grid(motion, np.array([t]))[2][0]
        out.append((q, v, rng.normal(scale=5.0, size=6), acc))
    return out


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_reduced_acceleration_equals_constraint_dynamics(robot, backend):
    """At 8 moving states: |a_reduced - a_oracle| <= 1e-10 max(1, |a_oracle|_inf); the root's
    acceleration is the prescribed one in both."""
    # the oracle named: the compiled plant's default formulation is the reduced one
    oracle = Plant(robot, PlantConfig(backend=backend, formulation="constraint_dynamics"))
    reduced = Plant(robot, PlantConfig(backend=backend, formulation="reduced"))
    if backend == "compiled":
        assert reduced.compiled.chain._core.formulation == 1  # the core runs the reduced form
        assert oracle.compiled.chain._core.formulation == 0
    worst = 0.0
    for q, v, f, acc in _states(robot, 8):
        if backend == "python":
            a_ref = oracle.acceleration(q, v, f, pin.Motion(acc))
            a = reduced.acceleration(q, v, f, pin.Motion(acc))
        else:
            a_ref = oracle.compiled.chain._core.acceleration(q, v, f, acc)
            a = reduced.compiled.chain._core.acceleration(q, v, f, acc)
        scale = max(1.0, np.abs(a_ref).max())
        worst = max(worst, np.abs(a - a_ref).max() / scale)
        root = oracle.chain.root_v
        np.testing.assert_allclose(a[root], acc, rtol=0, atol=1e-10 * scale)
    assert worst <= 1e-10, worst


def test_compiled_reduced_equals_python_reduced(robot):
    """The compiled reduced acceleration equals the Python reference's to 1e-12 relative."""
    py = Plant(robot, PlantConfig(backend="python", formulation="reduced"))
    cc = Plant(robot, PlantConfig(formulation="reduced"))
    assert cc.compiled.chain._core.formulation == 1
    for q, v, f, acc in _states(robot, 4, seed=11):
        a_py = py.acceleration(q, v, f, pin.Motion(acc))
        a_cc = cc.compiled.chain._core.acceleration(q, v, f, acc)
        np.testing.assert_allclose(a_cc, a_py, rtol=0, atol=1e-12 * max(1.0, np.abs(a_py).max()))


def test_reduced_tool_path_over_a_shaken_second(robot):
    """simulate()'s closed loop (PD + feed-forward, RK4 at 1 ms) over a second of a base
    shaken on six axes: the reduced plant's tool path stays within 1e-10 m of the oracle
    plant's, the sliders too, and its closure gap within the projection's tolerance. The
    reduced plant's later stages run crba on the model without the root joint
    (``reduced_fixed_root``; gravity and the anchors in the shaken root's frame): this run is
    what holds that path to the oracle."""
    motion = _shaking(np.random.default_rng(3), center=np.eye(4))
    tool = StaticPose(robot.params.tool_home_in_base)
    runs = {}
    for formulation in ("constraint_dynamics", "reduced"):
        config = PlantConfig(formulation=formulation)
        runs[formulation] = simulate(
            robot, motion, tool, ControllerConfig(), Sensors(BaseSensor(1e-3)), config, 1.0
        )
    ref, red = runs["constraint_dynamics"], runs["reduced"]
    # another path ran: the two agree to rounding, not bit for bit
    assert not np.array_equal(red.actuator_q, ref.actuator_q)
    assert red.time[-1] == pytest.approx(1.0) and ref.time.shape == red.time.shape
    assert np.ptp(ref.actuator_q, axis=0).max() > 1e-3  # the sliders move: the base is shaken
    gap = np.abs(red.tool_in_world[:, :3, 3] - ref.tool_in_world[:, :3, 3]).max()
    assert gap <= 1e-10, gap
    assert np.abs(red.actuator_q - ref.actuator_q).max() <= 1e-10
    assert red.closure_residual.max() <= 1e-12
    core = Plant(robot, PlantConfig(formulation="reduced")).compiled.chain._core
    assert core.reduced_fixed_root


def test_an_unknown_formulation_is_refused(robot):
    with pytest.raises(InvalidInputError, match="formulation"):
        PlantConfig(formulation="kane")
    plant = Plant(robot)
    with pytest.raises(InvalidInputError, match="formulation"):
        CompiledPlantCore(
            plant.model,
            plant.clm.constraint_models,
            root_joint=plant.chain.root_joint_id,
            actuated_v=plant.chain.actuated_v,
            step=1e-3,
            formulation="maggi",
        )


def test_the_cli_runs_the_reduced_formulation(monkeypatch, capsys):
    """``itd-pin simulate --formulation reduced`` builds its plant with it and prints the
    default's summary to every printed digit; an unknown value is refused (exit 2)."""
    from itd_pin.cli import main as cli_main
    from itd_pin.compiled import plant as compiled_plant

    built = []
    init = compiled_plant.CompiledPlantCore.__init__

    def spy(self, *args, **kwargs):
        init(self, *args, **kwargs)
        built.append(self.formulation)

    monkeypatch.setattr(compiled_plant.CompiledPlantCore, "__init__", spy)
    printed = {}
    for formulation in ("constraint_dynamics", "reduced"):
        built.clear()
        cli_main(["simulate", "--duration", "0.2", "--formulation", formulation])
        printed[formulation] = capsys.readouterr().out
        assert built and set(built) == {formulation}
    assert printed["reduced"] == printed["constraint_dynamics"]
    assert cli_main(["simulate", "--formulation", "kane"]) == 2
    assert "--formulation" in capsys.readouterr().err


def _bench():
    """benchmarks/bench_scaling.py, loaded as a module (the generated families)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_scaling.py"
    spec = importlib.util.spec_from_file_location("bench_scaling", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return bench


def _ladder(n, stacked):
    """bench_scaling's generated chain of ``n`` four-bar loops, hand-held (a free root): the
    tower (``stacked``: each loop on the one below, no loop but the top one with three
    joints that no other loop's path crosses, so the reduced form's split is the
    block-triangular one: each loop's dependent coordinates its own, which the loops above
    it ride on) or the fan (the loops side by side, each on its own joints: the loop-local,
    block-diagonal split)."""
    from itd_pin import ClosedChain

    urdf, actuated = _bench().ladder_urdf(n, stacked=stacked)
    return ClosedChain.from_urdf(urdf, actuated, root="free")


@pytest.mark.parametrize("stacked", [True, False], ids=["tower", "fan"])
def test_reduced_steps_on_generated_chains_follow_the_oracle(stacked):
    """Both loop-local splits of the reduced form (the tower's block-triangular one, the
    fan's block-diagonal one): the acceleration at seeded moving states equal to
    constraintDynamics' to 1e-10 relative; 150 compiled RK4 steps of 1 ms under a shaken
    base, the static holding forces held (the step's reuse of its completion's
    factorisation for the next first stage, the projection's least-norm step and the
    completion from the null-space map) within 1e-10 of the oracle plant's states, the
    closures held to the projection's tolerance at every step. (The loops fall off their
    unstable equilibrium: further on, the formulations' rounding grows with the motion's
    own divergence: 1e-15 at 10 steps, ~7e-11 at 300 on the tower, the same before the
    step reused anything.)"""
    chain = _ladder(3, stacked)
    plants = {f: Plant(chain, PlantConfig(step=1e-3, formulation=f)) for f in FORMULATIONS}
    oracle, reduced = plants["constraint_dynamics"], plants["reduced"]
    assert reduced.compiled.chain._core.formulation == 1
    rng = np.random.default_rng(2)
    n_a = chain.n_actuated
    for _ in range(4):
        base = BodyState(np.eye(4), rng.normal(scale=0.5, size=6), np.zeros(6))
        v, _ = chain.complete(chain.q_reference, rng.normal(size=n_a), np.zeros(n_a), base)
        f, acc = rng.normal(scale=0.05, size=n_a), rng.normal(size=6)
        a_ref = oracle.compiled.chain._core.acceleration(chain.q_reference, v, f, acc)
        a = reduced.compiled.chain._core.acceleration(chain.q_reference, v, f, acc)
        assert np.abs(a - a_ref).max() <= 1e-10 * max(1.0, np.abs(a_ref).max())
    _assert_held_paths_agree(chain, plants, np.eye(4), 150)


def _assert_held_paths_agree(chain, plants, center, n):
    """Both formulations' plants (``plants``: formulation -> Plant) step ``n`` 1 ms steps
    from rest on a shaken base about ``center``, the static holding forces held: the loops
    move, the reduced path equals the oracle's to 1e-10 (q) and 1e-8 relative (v), within
    the projection's tolerance. Returns each formulation's (q, v, residual) rows."""
    oracle = plants["constraint_dynamics"]
    shaken = _shaking(np.random.default_rng(4), center=center)
    grid = oracle.base_grid(shaken, 0.5e-3 * np.arange(2 * n + 1))
    q0 = chain.q_reference.copy()
    q0[:7] = grid[0][0]  # the root (the chain's first joint) where the base starts
    n_a = chain.n_actuated
    v0, _ = chain.complete(q0, np.zeros(n_a), np.zeros(n_a), shaken.state(0.0))
    zero = np.zeros(chain.nv)
    static = np.asarray(chain.inverse_dynamics(q0, zero, zero).actuator, dtype=float)
    out = {}
    for name, plant in plants.items():
        qs, vs, res = np.empty((n, chain.nq)), np.empty((n, chain.nv)), np.empty(n)
        assert plant.steps_into(q0, v0, 0.0, static, qs, vs, res, grid=grid) is None
        out[name] = qs, vs, res
    (q_ref, v_ref, _), (q, v, r) = out["constraint_dynamics"], out["reduced"]
    assert np.ptp(q_ref[:, 7:], axis=0).max() > 1e-3  # the loops move
    assert np.abs(q - q_ref).max() <= 1e-10
    assert np.abs(v - v_ref).max() <= 1e-8 * max(1.0, np.abs(v_ref).max())
    assert r.max() <= plants["reduced"].config.projection_tol
    return out


def test_the_reduced_step_keeps_its_completion_across_calls_only_when_nothing_ran_between(robot):
    """The reduced step's part at q (from a step's velocity completion) serves the next
    call's first stage: 20 compiled steps made one call at a time equal the 20 of one call
    bit for bit, and so they do with another call of the core (a Jacobian and an
    acceleration at other states, which move its kinematics) between every two."""
    plant = Plant(robot, PlantConfig(step=1e-3, method="rk3", formulation="reduced"))
    core = plant.compiled.chain._core
    (q0, v0, f, _), (q_other, v_other, _, acc) = _states(robot, 2, seed=8)
    n = 20
    grid = plant.base_grid(StaticPose(np.eye(4)), 0.5e-3 * np.arange(2 * n + 1))
    whole = np.empty((n, plant.model.nq)), np.empty((n, plant.model.nv)), np.empty(n)
    assert core.steps_into(q0, v0, f, *grid, n, *whole)[0] == 0
    for between in (False, True):
        q, v = q0, v0
        got = np.empty((n, plant.model.nq)), np.empty((n, plant.model.nv)), np.empty(n)
        for k in range(n):
            rows = [g[2 * k : 2 * k + 3] for g in grid]
            out = got[0][k : k + 1], got[1][k : k + 1], got[2][k : k + 1]
            assert core.steps_into(q, v, f, *rows, 1, *out)[0] == 0
            q, v = got[0][k], got[1][k]
            if between:
                core.jacobian(q_other)
                core.acceleration(q_other, v_other, f, acc)
        for a, b in zip(got, whole, strict=True):
            np.testing.assert_array_equal(a, b)
