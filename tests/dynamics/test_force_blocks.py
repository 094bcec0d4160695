"""The compiled closed-loop ID's force system in its block-triangular form
(src/closed_loop_blocks.cpp, issue 24: the ID's cost following the closures' sparsity)
against the Python reference's dense solve, to 1e-12 relative: on a fan of loops (each
loop its own block) and a tower (each loop needing the loops above it: triangular), at
seeded assemblies off the reference one, the root and the loops moving; the
block-triangular branch ran, one block per loop (``ClosedLoopCore.n_force_blocks``, 0 on
the dense solve)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import BodyState, closed_loop_inverse_dynamics
from itd_pin.compiled import CompiledClosedLoop
from itd_pin.model import closures
from tests.simulation.test_plant_reduced import _bench, _ladder

REL = 1e-12


def _tower_on_the_base(n):
    """The tower with each rocker on the base (where the tower stands it on the coupler
    below, at the same place at the reference assembly): loop k's crank still rides on
    loop k - 1, so the loops below move one of its anchors only and its closure forces
    enter theirs through non-zero entries of J (the tower's enter through the columns both
    of a loop's anchors ride on: zero where it is closed)."""
    import re

    from itd_pin import ClosedChain

    text, actuated = _bench().ladder_urdf(n, stacked=True)
    for k in range(1, n):
        text, count = re.subn(
            rf'(<joint name="rocker_{k}_y" type="revolute">)<origin xyz="([^ ]+) 0 0"/>'
            rf'<parent link="coupler_{k - 1}"/>',
            rf'\1<origin xyz="\2 0 {0.05 * k!r}"/><parent link="base"/>',
            text,
        )
        assert count == 1
    return ClosedChain.from_urdf(text, actuated, root="free")


def _rel(ref: np.ndarray, got: np.ndarray) -> float:
    return float(np.abs(ref - got).max() / max(np.abs(ref).max(), 1e-300))


@pytest.mark.parametrize("family", ["fan", "tower", "tower-on-the-base"])
def test_block_triangular_forces_equal_the_dense_reference(family):
    n = 12 if family == "fan" else 8
    chain = (
        _tower_on_the_base(n) if family == "tower-on-the-base" else _ladder(n, family == "tower")
    )
    clm, data = chain.clm, chain.clm.model.createData()
    rng = np.random.default_rng(n)
    n_a = chain.n_actuated
    fixed = np.r_[chain.root_v, chain.actuated_v]
    for _ in range(4):
        q = chain.q_reference.copy()
        q[chain.actuated_q] += rng.uniform(-0.1, 0.1, n_a)
        q = closures.project_configuration(clm, data, q, fixed_dofs=fixed)
        assert np.abs(chain.closure_residual(q)).max() < 1e-10
        base = BodyState(np.eye(4), rng.normal(scale=0.5, size=6), rng.normal(size=6))
        v, a = chain.complete(q, rng.normal(size=n_a), rng.normal(size=n_a), base)
        ref = closed_loop_inverse_dynamics(clm, data, q, v, a, chain.actuated_v, chain.root_v)
        got = chain.inverse_dynamics(q, v, a)
        # the block-triangular branch solved it, each loop its own diagonal block
        assert CompiledClosedLoop.from_closed_loop_model(clm)._core.n_force_blocks == n
        for field in ("actuator", "closure", "root_wrench", "tau_tree"):
            assert _rel(getattr(ref, field), getattr(got, field)) <= REL, field
        assert got.residual <= 1e-12 * max(1.0, np.abs(got.tau_tree).max())
