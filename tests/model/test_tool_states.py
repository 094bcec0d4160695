"""ClosedChain.tool_states and the controller's batched rows (issue 25, design speed): the
batch is tool_state row by row, bit for bit, with the rows that repeat a pose reusing its
configuration, and the control model's mass matrices and the Pinocchio feed-forward's forces
are the per-row calls' own."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import design
from itd_pin.analysis.linear_controller import _base_rows
from itd_pin.control.controller import PinocchioControlModel
from itd_pin.control.feedforward.pinocchio import Pinocchio
from itd_pin.design.target import Target
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.state import BodyState


@pytest.fixture(scope="module", params=["gough-stewart", "delta"])
def chain(request):
    """The design family's default: the example on a hand-held root."""
    fam = design.family(request.param)
    return fam.robot(fam.default())


def _batches(chain):
    """The controller linearisation's 37 rows (the pose repeats from row 13 on, with other
    twists and accelerations) and 0.1 s of the design load's moving hand."""
    home = chain.workspace.home
    base = _base_rows(np.eye(4))
    rows = (BodyState.at_rest(np.repeat(home[None], len(base), axis=0)), base)
    load = Target(load_duration_s=0.1).load()
    hand = load.motion.states(load.times)
    n = load.times.size
    moving = (BodyState(np.repeat(home[None], n, axis=0), np.zeros((n, 6)), np.zeros((n, 6))), hand)
    return rows, moving


def _row_by_row(chain, tool, base):
    out, q = [], None
    for k in range(len(tool)):
        q, v, a = chain.tool_state(tool[k], None if base is None else base[k], q)
        out.append((q, v, a))
    return [np.array(x) for x in zip(*out, strict=True)]


def test_tool_states_is_tool_state_row_by_row_bit_for_bit(chain):
    for tool, base in _batches(chain):
        batch = chain.tool_states(tool, base)
        for got, want in zip(batch, _row_by_row(chain, tool, base), strict=True):
            assert np.array_equal(got, want)
    # the linearisation's rate rows share one configuration, the pose rows do not
    qs = chain.tool_states(*_batches(chain)[0])[0]
    assert all(np.array_equal(qs[k], qs[13]) for k in range(14, 37))
    assert not np.array_equal(qs[1], qs[2])


def test_tool_states_of_a_fixed_root_is_tool_state_row_by_row():
    chain = ClosedChain.example("delta")  # fixed in the world
    home = chain.workspace.home
    n = 6
    poses = np.repeat(home[None], n, axis=0)
    poses[2:4, 0, 3] += 1e-3  # two rows moved, then back: repeats and changes
    twist = np.zeros((n, 6))
    twist[:, 0] = np.linspace(0.0, 0.01, n)
    tool = BodyState(poses, twist, np.zeros((n, 6)))
    for got, want in zip(chain.tool_states(tool), _row_by_row(chain, tool, None), strict=True):
        assert np.array_equal(got, want)
    with pytest.raises(InvalidInputError, match="fixed-root"):
        chain.tool_states(tool, _base_rows(np.eye(4))[:n])


def test_tool_states_refuses_a_missing_or_mismatched_base(chain):
    tool, base = _batches(chain)[0]
    with pytest.raises(InvalidInputError, match="base"):
        chain.tool_states(tool, None)
    with pytest.raises(InvalidInputError, match="expected 37 base states"):
        chain.tool_states(tool, base[:5])


def test_the_control_models_rows_are_the_per_row_calls(chain):
    tool, base = _batches(chain)[0]
    q_d, qd_d, mass = PinocchioControlModel(chain).references(tool, base)
    assert np.array_equal(qd_d, _row_by_row(chain, tool, base)[1][:, chain.actuated_v])
    qs, vs, accs = _row_by_row(chain, tool, base)
    assert np.array_equal(mass, np.array([chain.actuator_mass_matrix(q) for q in qs]))
    assert np.array_equal(q_d, np.array([chain.actuator_positions(q) for q in qs]))
    ff = Pinocchio(chain)
    forces, _ = ff.forces(tool, base)
    per_row = [chain.inverse_dynamics(*x).actuator for x in zip(qs, vs, accs, strict=True)]
    assert np.array_equal(forces, np.array(per_row))
    zero = np.zeros(chain.nv)
    gravity = [chain.inverse_dynamics(q, zero, zero).actuator for q in qs]
    assert np.array_equal(ff.gravity(tool, base), np.array(gravity))
