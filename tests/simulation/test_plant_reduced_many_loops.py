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
from tests.simulation.test_plant_reduced import _assert_held_paths_agree, _bench, _ladder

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


def _assert_states_agree(chain, split, gap=0.0):
    """At seeded moving states: the compiled reduced acceleration within 1e-10 of the
    oracle's (relative to max(1, |a|)), within 1e-12 of the Python reduced form's, on the
    named split (``ClosedLoopCore.reduced_split``: the path that ran). ``gap`` [rad]: the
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
    for v, f, acc in _moving_states(chain, 4, seed=11):
        a_ref = oracle.compiled.chain._core.acceleration(q, v, f, acc)
        a = core.acceleration(q, v, f, acc)
        assert core.reduced_split == SPLITS[split]
        assert np.abs(a - a_ref).max() <= 1e-10 * max(1.0, np.abs(a_ref).max())
        a_py = python.acceleration(q, v, f, pin.Motion(acc))
        assert np.abs(a - a_py).max() <= 1e-12 * max(1.0, np.abs(a_py).max())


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
