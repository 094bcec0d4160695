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
