"""closures.py at its edges: the argument named in a refusal, and a tree without loops.

(The closures' values are checked against Pinocchio and finite differences in
tests/model/test_chain.py; these two cases are what ``make mutants`` found unguarded.)
"""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import ClosedChain, InvalidInputError
from itd_pin.model import closures
from itd_pin.model.loader import ClosedLoopModel


def test_a_wrong_configuration_is_refused_by_its_name():
    chain = ClosedChain.example("five-bar")
    with pytest.raises(InvalidInputError, match=r"'q'.*expected shape \(") as err:
        closures.closure_residual(chain.clm, chain.data, np.zeros(chain.nq + 1))
    assert err.value.argument == "q"


def test_a_tree_without_loops_has_no_residual():
    """The same tree with its loops taken away: no closure, an empty residual (not an error)."""
    chain = ClosedChain.example("five-bar")
    tree = ClosedLoopModel(chain.clm.model, [], chain.clm.xml)
    res = closures.closure_residual(tree, chain.model.createData(), chain.q_reference)
    assert res.shape == (0,) and res.dtype == float


def test_a_near_singular_square_system_is_refused_not_solved_wildly():
    """The exact solves' guard (closures.RCOND): a square closure system whose LU succeeds
    but whose condition number exceeds 1 / RCOND (here 1e14) is rank deficient for the
    completion (SingularityError, its smallest singular value as the value), not a solution
    amplified 1e14 times; a regular one is the LU solution. One system and a stack agree,
    system by system and column by column (what the controller's batched mass matrices use)."""
    from itd_pin.exceptions import SingularityError

    good = np.array([[2.0, 1.0], [1.0, 3.0]])
    bad = np.array([[1.0, 1.0], [1.0, 1.0 + 1e-14]])  # cond ~ 4e14 > 1 / RCOND
    rhs = np.array([[1.0, 0.0], [0.0, 1.0]])
    x = closures._solve_columns(good, rhs)
    assert np.array_equal(x, np.linalg.solve(good, rhs))
    with pytest.raises(SingularityError) as err:
        closures._solve_columns(bad, rhs)
    assert 0.0 < err.value.value < 1e-13
    x_bad = np.linalg.solve(bad, rhs)  # LAPACK solves it: only the guard refuses
    assert np.all(np.isfinite(x_bad)) and np.abs(x_bad).max() > 1e13
    stack = closures.solved_columns(
        np.array([good, bad]), np.array([x, x_bad]), np.array([rhs, rhs])
    )
    assert stack.tolist() == [[True, True], [False, False]]
    assert closures.solved_columns(good, x, rhs).tolist() == [True, True]
