"""The Pinocchio control model's actuator-space mass matrices in one batch
(``ClosedChain._actuator_mass_matrices``, what ``PinocchioControlModel.references`` and so the
controller's linearisation use): bit for bit :meth:`ClosedChain.actuator_mass_matrix` of each
configuration, a repeated configuration's row its first's."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import design
from itd_pin.control.controller import PinocchioControlModel
from itd_pin.control.feedforward import tool_states
from itd_pin.state import BodyState


@pytest.fixture(scope="module", params=["gough-stewart", "delta"])
def chain(request):
    fam = design.family(request.param)
    return fam.robot(fam.default())


def _configurations(chain, n=9, seed=0):
    """``n`` configurations about the neutral one, apart (not closed: the closure Jacobians
    and the mass matrices the batch solves with are defined at any q)."""
    q0 = pin.neutral(chain.model)
    rng = np.random.default_rng(seed)
    return np.array(
        [pin.integrate(chain.model, q0, 0.05 * rng.standard_normal(chain.nv)) for _ in range(n)]
    )


def test_the_batch_is_each_configurations_mass_matrix_bit_for_bit(chain):
    qs = _configurations(chain)
    one = np.array([chain.actuator_mass_matrix(q) for q in qs])
    batch = chain._actuator_mass_matrices(qs)
    assert batch.shape == (len(qs), chain.n_actuated, chain.n_actuated)
    assert batch.tobytes() == one.tobytes()
    assert not np.allclose(batch[0], batch[1])  # the rows are not one matrix repeated
    np.testing.assert_allclose(batch, np.swapaxes(batch, 1, 2), rtol=1e-12, atol=1e-14)


def test_a_long_batch_is_solved_in_bounded_chunks_bit_for_bit(chain, monkeypatch):
    """More configurations than ``MASS_BATCH`` (here 4, over 9 configurations: chunks of
    4, 4 and 1) give each configuration's matrix bit for bit, and no solve sees more than
    ``MASS_BATCH`` systems (a simulation's references are one per sample: one batch of
    them all held every sample's arrays at once, 2 MB more in a 0.3 s run)."""
    from itd_pin.model import dynamics

    monkeypatch.setattr(dynamics, "MASS_BATCH", 4)
    seen = []
    solve = np.linalg.solve

    def counted(a, b):
        seen.append(len(a))
        return solve(a, b)

    monkeypatch.setattr(dynamics.np.linalg, "solve", counted)
    qs = _configurations(chain, n=9, seed=2)
    one = np.array([chain.actuator_mass_matrix(q) for q in qs])
    seen.clear()
    batch = chain._actuator_mass_matrices(qs)
    assert seen == [4, 4, 1]
    assert batch.tobytes() == one.tobytes()


def test_references_repeat_a_repeated_configurations_mass_matrix(chain):
    """Rows repeating a configuration (the same tool pose twice in a row: the IK, started at
    the previous solution, keeps it) share one M_q; rows elsewhere their own, each the single
    configuration's."""
    poses = np.array([chain.tool_pose(q) for q in _configurations(chain, n=3, seed=1)])
    base = BodyState.at_rest(np.repeat(np.eye(4)[None], 5, axis=0))
    tool = BodyState.at_rest(poses[[0, 0, 1, 1, 2]])
    qs, _, _ = tool_states(chain, tool, base)
    _, _, mass = PinocchioControlModel(chain).references(tool, base)
    for k, q in enumerate(qs):
        assert mass[k].tobytes() == chain.actuator_mass_matrix(q).tobytes()
    assert qs[0].tobytes() == qs[1].tobytes() and qs[2].tobytes() == qs[3].tobytes()
    assert mass[0].tobytes() == mass[1].tobytes() and mass[2].tobytes() == mass[3].tobytes()
    assert not np.array_equal(mass[1], mass[2]) and not np.array_equal(mass[3], mass[4])
