"""The reduced plant on many loops (issue 24: its cost following the closures' sparsity):
on a fan of loops, each on its own joints, the loop-local split stores N block by loop and
forms N^T M_ff N, N^T N, the velocity completion and the projection's least-norm step from
those blocks (src/plant_dynamics.cpp); on the tower, the global split's dense N.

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
from tests.simulation.test_plant_reduced import _assert_held_paths_agree, _ladder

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
