"""The MJCF export (itd_pin.model.chain_mjcf): a chain written out reads back through
Pinocchio's MJCF reader as the same chain."""

from __future__ import annotations

import numpy as np

from itd_pin import ClosedChain
from itd_pin.model.chain_mjcf import chain_mjcf


def test_mjcf_export_reads_back_as_the_same_chain(tmp_path):
    """URDF <loop> → our MJCF export → Pinocchio's MJCF reader: the same five-bar (inverse
    dynamics to 1e-8 relative). The Delta and the Gough–Stewart do not round-trip: their
    platform's free joint must be a top-level MuJoCo body, and Pinocchio 4.1 reads one."""
    chain = ClosedChain.example("five-bar")
    path = tmp_path / "robot.xml"
    path.write_text(chain_mjcf(chain))
    back = ClosedChain.from_mjcf(path)
    assert (back.nv, back.mobility, back.actuated) == (chain.nv, chain.mobility, chain.actuated)
    rng = np.random.default_rng(7)
    qa, qd, qdd = (rng.normal(size=chain.n_actuated) * s for s in (0.1, 0.5, 2.0))
    f1 = chain.inverse_dynamics(*chain.state(qa, qd, qdd)).actuator
    f2 = back.inverse_dynamics(*back.state(qa, qd, qdd)).actuator
    np.testing.assert_allclose(f2, f1, rtol=0, atol=1e-8 * np.abs(f1).max())
