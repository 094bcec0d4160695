"""A plant built only to be linearised (``Plant(..., stepping=False)``, the frequency
analysis') builds its compiled core at its first use, and then steps as a stepping plant."""

from __future__ import annotations

import numpy as np

from itd_pin import ClosedChain, motion
from itd_pin.compiled import CompiledPlantCore
from itd_pin.simulation.plant import Plant


def test_a_linearised_plant_builds_its_compiled_core_at_its_first_use():
    chain = ClosedChain.example("gough-stewart")  # hand-held: the compiled backend
    linearised, stepping = Plant(chain, stepping=False), Plant(chain)
    assert linearised.backend == stepping.backend == "compiled"
    assert linearised._built_core is None  # not built by the construction
    assert isinstance(stepping._built_core, CompiledPlantCore)
    q, v = chain.q_reference, np.zeros(chain.nv)
    forces, hand = np.full(chain.n_actuated, 0.3), motion.sine("x", 1e-4, 5.0)
    got = linearised.step(q, v, 0.0, forces, hand)
    want = stepping.step(q, v, 0.0, forces, hand)
    assert isinstance(linearised.compiled, CompiledPlantCore)
    assert linearised.compiled is linearised.compiled  # built once
    for a, b in zip(got, want, strict=True):
        assert np.array_equal(a, b)
    assert np.abs(got[1]).max() > 0  # it moved


def test_a_lazy_build_that_raises_leaves_the_plant_compiled_and_raises_again(monkeypatch):
    """A core whose build raises at the first use (here a stand-in error from
    ``CompiledPlantCore``) leaves the plant as it was: it still reports the compiled backend
    and the next use builds again (and raises again) rather than stepping in Python."""
    import pytest

    from itd_pin.simulation import plant as plant_mod

    chain = ClosedChain.example("gough-stewart")
    linearised = Plant(chain, stepping=False)

    class Refused(RuntimeError):
        pass

    def refuse(*args, **kwargs):
        raise Refused("stand-in build error")

    monkeypatch.setattr(plant_mod, "CompiledPlantCore", refuse)
    for _ in range(2):
        with pytest.raises(Refused):
            linearised.compiled  # noqa: B018
        assert linearised.backend == "compiled"
    monkeypatch.undo()
    assert isinstance(linearised.compiled, CompiledPlantCore)


def test_a_build_that_finds_the_core_built_meanwhile_keeps_it():
    """A thread that saw the arguments and reaches the build after another thread's build
    dropped them keeps that core (no second build, no error)."""
    chain = ClosedChain.example("gough-stewart")
    linearised = Plant(chain, stepping=False)
    core = linearised.compiled  # built (as another thread would have)
    linearised._build_core()  # the late thread
    assert linearised.compiled is core and linearised.backend == "compiled"
