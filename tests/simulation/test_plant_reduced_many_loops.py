"""The reduced plant on many loops (issue 24: its cost following the closures' sparsity):
on a fan of loops, each on its own joints, the loop-local split stores N block by loop and
forms N^T M_ff N, N^T N, the velocity completion and the projection's least-norm step from
those blocks (src/plant_dynamics.cpp); on the tower, whose loops stand on one another,
the block-triangular split: J_d block lower triangular, solved by block forward
substitution, N stored block by loop (each loop's rows reaching the loops' below), M_ff N
and N^T M_ff N formed on those supports; where the loops cannot be ordered so (the tower's
loops listed top first), the global split's dense N. ``ClosedLoopCore.reduced_split`` says
which split ran.

Asserted against the oracle, Pinocchio's ``constraintDynamics``: the acceleration at
seeded moving states to 1e-10 relative; the chain's path over a shaken second (1000 RK4
steps of 1 ms, the static holding forces held) within 1e-10 of the oracle plant's, the
closures held to the projection's tolerance at every step; the compiled reduced form
equal to the Python one (numpy's QR of J_f^T for N) to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState
from itd_pin.numerics.formulations import FORMULATIONS
from itd_pin.simulation.plant import Plant, PlantConfig
from tests.simulation.test_plant_reduced import (
    _assert_held_paths_agree,
    _bench,
    _ladder,
    _shaking,
)

N_LOOPS = 12


def _moving_states(chain, n, seed):
    """n seeded states at the reference assembly: the root moving, the actuators' rates and
    forces and the root's acceleration random."""
    rng = np.random.default_rng(seed)
    n_a = chain.n_actuated
    out = []
    for _ in range(n):
        base = BodyState(np.eye(4), rng.normal(scale=0.5, size=6), np.zeros(6))
        v, _ = chain.complete(chain.q_reference, rng.normal(size=n_a), np.zeros(n_a), base)
        out.append((v, rng.normal(scale=0.05, size=n_a), rng.normal(size=6)))
    return out


@pytest.mark.parametrize("stacked", [False, True], ids=["fan", "tower"])
def test_many_loops_reduced_acceleration_equals_constraint_dynamics(stacked):
    chain = _ladder(N_LOOPS, stacked)
    oracle = Plant(chain, PlantConfig(step=1e-3, formulation="constraint_dynamics"))
    reduced = Plant(chain, PlantConfig(step=1e-3, formulation="reduced"))
    python = Plant(chain, PlantConfig(step=1e-3, formulation="reduced", backend="python"))
    core = reduced.compiled.chain._core
    assert core.formulation == 1
    q = chain.q_reference
    for v, f, acc in _moving_states(chain, 4, seed=7):
        a_ref = oracle.compiled.chain._core.acceleration(q, v, f, acc)
        a = core.acceleration(q, v, f, acc)
        scale = max(1.0, np.abs(a_ref).max())
        assert np.abs(a - a_ref).max() <= 1e-10 * scale
        a_py = python.acceleration(q, v, f, pin.Motion(acc))
        assert np.abs(a - a_py).max() <= 1e-12 * max(1.0, np.abs(a_py).max())


def test_many_loops_fan_path_over_a_shaken_second_follows_the_oracle():
    """The base held upside down (the loops hanging below it, about a stable equilibrium:
    upright, they fall off it and spin, and both formulations' rounding grows with that
    divergence, 3e-12 at 300 steps, 1e-4 at 1000, the same before N was stored by loop)."""
    chain = _ladder(N_LOOPS, stacked=False)
    plants = {f: Plant(chain, PlantConfig(step=1e-3, formulation=f)) for f in FORMULATIONS}
    _assert_held_paths_agree(chain, plants, np.diag([1.0, -1.0, -1.0, 1.0]), 1000)


# ------------------------------------------------ the tower's block-triangular split
# (issue 24: the tower's loops stand on one another, so that no loop but the top one has
# three coordinates that no other loop's path crosses: each loop's dependent coordinates are
# its own crank, coupler and rocker joints, which the loops above it ride on, J_d is block
# lower triangular, solved by block forward substitution, N stored block by loop)
TOWER_SIZES = (2, 5, 9)
SPLITS = {"none": 0, "global": 1, "block_diagonal": 2, "block_triangular": 3}


def _reversed_loops(chain_urdf: str) -> str:
    """The same URDF with its ``<loop>`` elements listed top loop first: the block-triangular
    order (each loop after the loops below it) is then broken, and the split is the global
    one."""
    import re

    loops = re.findall(r"<loop .*?</loop>", chain_urdf)
    body = re.sub(r"<loop .*?</loop>", "", chain_urdf)
    return body.replace("</robot>", "\n".join(reversed(loops)) + "\n</robot>")


def _assert_states_agree(chain, split, gap=0.0, chain_form=None, python_rel=1e-12):
    """At seeded moving states: the compiled reduced acceleration within 1e-10 of the
    oracle's (relative to max(1, |a|)), within ``python_rel`` of the Python reduced form's, on the
    named split (``ClosedLoopCore.reduced_split``: the path that ran) and, on the
    block-triangular split, in its chain form or not (``chain_form``, default: it runs
    there; ``ClosedLoopCore.reduced_chain``). Returns the worst relative gap to the oracle.
    ``gap`` [rad]: the
    joints but the root moved off the assembly by up to that much (the closures open by
    ~``gap`` x 5 cm), where J's columns of the joints below a loop's anchors' common
    ancestor are no longer ~0 (they are the ancestor's axis x the loop's gap: at an
    assembly, dropping them from J_d's blocks below the diagonal costs nothing)."""
    oracle = Plant(chain, PlantConfig(step=1e-3, formulation="constraint_dynamics"))
    reduced = Plant(chain, PlantConfig(step=1e-3, formulation="reduced"))
    python = Plant(chain, PlantConfig(step=1e-3, formulation="reduced", backend="python"))
    core = reduced.compiled.chain._core
    assert core.reduced_split == SPLITS["none"]  # chosen at the first call
    dq = np.random.default_rng(12).uniform(-gap, gap, chain.nv)
    dq[:6] = 0.0
    q = pin.integrate(chain.model, chain.q_reference, dq)
    if gap:
        assert np.abs(chain.closure_residual(q)).max() > 1e-3 * gap
    if chain_form is None:
        chain_form = split == "block_triangular"
    worst = 0.0
    for v, f, acc in _moving_states(chain, 4, seed=11):
        a_ref = oracle.compiled.chain._core.acceleration(q, v, f, acc)
        a = core.acceleration(q, v, f, acc)
        assert core.reduced_split == SPLITS[split]
        assert core.reduced_chain is chain_form
        worst = max(worst, np.abs(a - a_ref).max() / max(1.0, np.abs(a_ref).max()))
        assert worst <= 1e-10, worst
        a_py = python.acceleration(q, v, f, pin.Motion(acc))
        assert np.abs(a - a_py).max() <= python_rel * max(1.0, np.abs(a_py).max())
    return worst


@pytest.mark.parametrize("gap", [0.0, 0.02], ids=["closed", "open"])
@pytest.mark.parametrize("n", TOWER_SIZES)
def test_tower_reduced_acceleration_on_its_block_triangular_split(n, gap):
    """On the closures and off them (the blocks below J_d's diagonal then matter)."""
    _assert_states_agree(_ladder(n, stacked=True), "block_triangular", gap)


def test_fan_and_reordered_tower_keep_their_splits():
    """The fan's loops have joints of their own (block diagonal); the tower with its loops
    listed top first cannot be ordered block-triangularly as given (the global split)."""
    from itd_pin import ClosedChain

    urdf, actuated = _bench().ladder_urdf(5)
    for gap in (0.0, 0.02):
        _assert_states_agree(_ladder(5, stacked=False), "block_diagonal", gap)
        _assert_states_agree(
            ClosedChain.from_urdf(_reversed_loops(urdf), actuated, root="free"), "global", gap
        )


def _top_tip(chain, qs):
    """[m] The top loop's closure point (its rocker's tip) in the world at each row of qs."""
    model = chain.model
    data = model.createData()
    frame = model.getFrameId(f"rocker_{sum(1 for _ in chain.constraint_models) - 1}")
    out = []
    for q in qs:
        pin.framesForwardKinematics(model, data, q)
        out.append(data.oMf[frame].act(np.array([0.0, 0.0, 0.05])))
    return np.array(out)


@pytest.mark.parametrize("n", (4, 8))
def test_tower_path_over_a_shaken_second_follows_the_oracle(n):
    """The tower hanging below the base held upside down and shaken (1000 RK4 steps of 1 ms,
    the static forces held, the block-triangular split): its joints within 1e-10 of the
    oracle plant's, and its top loop's closure point within 1e-10 m."""
    chain = _ladder(n, stacked=True)
    plants = {f: Plant(chain, PlantConfig(step=1e-3, formulation=f)) for f in FORMULATIONS}
    out = _assert_held_paths_agree(chain, plants, np.diag([1.0, -1.0, -1.0, 1.0]), 1000)
    assert plants["reduced"].compiled.chain._core.reduced_split == SPLITS["block_triangular"]
    tips = {f: _top_tip(chain, out[f][0]) for f in out}
    assert np.abs(tips["reduced"] - tips["constraint_dynamics"]).max() <= 1e-10


# ------------------------------------------------ the chain form at the benchmark's sizes
# (bench_scaling.py times the tower's reduced step at N = 16 and 32, on the chain form)
BENCH_TOWER_SIZES = (16, 32)


@pytest.mark.parametrize("n", BENCH_TOWER_SIZES)
def test_tower_chain_form_at_the_benchmarks_sizes(n):
    """The tower of 16 and 32 loops, the chain form running (``reduced_chain``): its
    acceleration within 1e-10 of constraintDynamics' (relative to max(1, |a|)) on the
    closures and off them (the joints up to 0.02 rad off the assembly), and of the Python
    reduced form's (numpy's QR of J_f^T for N): at these sizes the problem's conditioning,
    not the form, sets how far any two orderings agree (measured, compiled against
    constraintDynamics / against Python / Python against constraintDynamics: 2.3e-12 /
    9.1e-13 / 2.8e-12 closed and 3.5e-12 / 2.5e-12 / 3.6e-12 open at N = 16; 4.3e-11 /
    1.3e-11 / 3.0e-11 and 6.3e-11 / 3.1e-11 / 6.3e-11 at N = 32). Then 5 compiled RK4 steps
    of 1 ms under a shaken base from a moving state, the forces held: their end within
    1e-12 in q and 1e-10 in v (relative to max(1, |q|), max(1, |v|)) of the Python reduced
    form's steps: the core's 1e-12 where it holds, the velocities carrying the
    accelerations' conditioning (measured: q 4.7e-15 / 8.2e-14, v 1.4e-13 / 1.2e-12 at
    N = 16 / 32)."""
    chain = _ladder(n, stacked=True)
    for gap in (0.0, 0.02):
        _assert_states_agree(chain, "block_triangular", gap, python_rel=1e-10)
    plants = {
        b: Plant(chain, PlantConfig(step=1e-3, formulation="reduced", backend=b))
        for b in ("compiled", "python")
    }
    steps = 5
    shaken = _shaking(np.random.default_rng(4), center=np.eye(4))
    grid = plants["compiled"].base_grid(shaken, 0.5e-3 * np.arange(2 * steps + 1))
    q0 = chain.q_reference.copy()
    q0[:7] = grid[0][0]
    v0, f, _ = _moving_states(chain, 1, seed=3)[0]
    v0, _ = chain.complete(q0, v0[chain.actuated_v], np.zeros(chain.n_actuated), shaken.state(0))
    end = {}
    for name, plant in plants.items():
        qs, vs, res = np.empty((steps, chain.nq)), np.empty((steps, chain.nv)), np.empty(steps)
        assert plant.steps_into(q0, v0, 0.0, f, qs, vs, res, grid=grid) is None
        assert res.max() <= plant.config.projection_tol
        end[name] = qs[-1], vs[-1]
    core = plants["compiled"].compiled.chain._core
    assert core.reduced_split == SPLITS["block_triangular"] and core.reduced_chain
    (q, v), (q_py, v_py) = end["compiled"], end["python"]
    assert np.abs(v - v0).max() > 1e-3  # it moved
    assert np.abs(q - q_py).max() <= 1e-12 * max(1.0, np.abs(q_py).max())
    assert np.abs(v - v_py).max() <= 1e-10 * max(1.0, np.abs(v_py).max())
