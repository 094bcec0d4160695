"""The identification's hooks (itd_pin.identification.regressor): any ClosedChain is
identifiable through its own interface, another robot hands its hooks over, and the
ITD II's come from the robot layer."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.exceptions import InvalidInputError
from itd_pin.identification.identify import IdentifiedModel
from itd_pin.identification.regressor import (
    ClosedChainRegressor,
    IdentificationHooks,
    identification_hooks,
    robot_states,
)
from itd_pin.model.chain import ClosedChain
from itd_pin.state import BodyState


def _five_bar_motion(chain: ClosedChain, n: int = 4) -> BodyState:
    """Tool motions about the home pose in the five-bar's plane (x, z), seeded."""
    rng = np.random.default_rng(3)
    home = chain.tool_pose(chain.q_reference)
    poses = np.repeat(home[None], n, axis=0)
    poses[:, [0, 2], 3] += rng.uniform(-0.01, 0.01, (n, 2))
    twist, acc = np.zeros((n, 6)), np.zeros((n, 6))
    twist[:, [0, 2]] = rng.normal(size=(n, 2)) * 0.1
    acc[:, [0, 2]] = rng.normal(size=(n, 2)) * 2.0
    return BodyState(poses, twist, acc)


def test_a_chains_regressor_times_its_parameters_is_its_inverse_dynamics():
    """The generic hooks on a five-bar: states on the closures, and ``Y π`` equal to the
    chain's closed-loop inverse dynamics (the two as each other's oracle)."""
    chain = ClosedChain.example("five-bar")
    reg = ClosedChainRegressor.for_robot(chain, friction=None)
    assert (reg.n_actuated, reg.root_v.size) == (2, 0)
    qs, vs, accs, jacs = robot_states(chain, _five_bar_motion(chain), None)
    pi = reg.standard_parameters()
    for q, v, a, jac in zip(qs, vs, accs, jacs, strict=True):
        assert np.abs(chain.closure_residual(q)).max() < 1e-10
        assert np.abs(jac @ v).max() < 1e-9
        expected = chain.inverse_dynamics(q, v, a).actuator
        np.testing.assert_allclose(reg(q, v, a, jac) @ pi, expected, rtol=1e-9, atol=1e-12)


def test_an_identified_model_of_true_parameters_gives_the_chains_forces():
    chain = ClosedChain.example("five-bar")
    model = IdentifiedModel.from_robot(chain)
    tool = _five_bar_motion(chain)
    qs, vs, accs, _ = robot_states(chain, tool, None)
    expected = np.array(
        [chain.inverse_dynamics(*s).actuator for s in zip(qs, vs, accs, strict=True)]
    )
    np.testing.assert_allclose(model.forces(chain, tool, None), expected, rtol=1e-9, atol=1e-12)


def test_a_robot_joins_by_handing_over_its_hooks():
    class Wrapper:  # a robot of another layer, holding a chain
        def __init__(self, chain, hooks=None):
            self.chain, self.hooks = chain, hooks

        def identification_hooks(self):
            return self.hooks

    generic = identification_hooks(ClosedChain.example("delta"))
    hooks = IdentificationHooks(
        lambda r, f, **o: generic.regressor(r.chain, f, **o),
        lambda r, t, b, **o: generic.states(r.chain, t, b, **o),
    )
    wrapped = Wrapper(ClosedChain.example("delta"), hooks)
    assert identification_hooks(wrapped) is hooks
    assert ClosedChainRegressor.for_robot(wrapped).n_actuated == 3
    for bad in (Wrapper(wrapped.chain, "hooks"), object()):
        with pytest.raises(InvalidInputError, match="no identification hooks for a"):
            ClosedChainRegressor.for_robot(bad)


def test_the_itd2_hooks_are_the_robot_layers():
    """The ITD II's hooks are the robot layer's: sliders actuated, base root."""
    from itd_pin.robots.itd2 import identification as itd_identification
    from itd_pin.robots.itd2.robot import Robot

    robot = Robot.itd2()
    assert identification_hooks(robot) is itd_identification.HOOKS
    reg = ClosedChainRegressor.for_robot(robot)
    np.testing.assert_array_equal(reg.actuated_v, robot.indices.slider_v)
    assert reg.root_v.size == 6


def test_the_robots_options_reach_its_hooks_and_strut_model_is_a_deprecated_alias():
    """``chain_options`` reach the ITD II's hooks (the lumped struts' tree has other
    first moments and inertias); the old ``strut_model=`` gives the same regressor, with a
    warning."""
    from itd_pin.robots.itd2.robot import Robot

    robot = Robot.itd2()
    lumped = ClosedChainRegressor.for_robot(robot, chain_options={"strut_model": "lumped"})
    default = ClosedChainRegressor.for_robot(robot)
    assert np.abs(lumped.standard_parameters() - default.standard_parameters()).max() > 1e-6
    with pytest.warns(DeprecationWarning, match="chain_options"):
        old = ClosedChainRegressor.for_robot(robot, "lumped")
    np.testing.assert_array_equal(old.standard_parameters(), lumped.standard_parameters())
    with pytest.raises(InvalidInputError, match="given twice"):
        ClosedChainRegressor.for_robot(
            robot, strut_model="lumped", chain_options={"strut_model": "lumped"}
        )


def test_a_chain_refuses_options_it_does_not_have():
    chain = ClosedChain.example("five-bar")
    with pytest.raises(InvalidInputError, match="takes no options"):
        ClosedChainRegressor.for_robot(chain, chain_options={"strut_model": "lumped"})
    with pytest.raises(InvalidInputError, match="takes no options"):
        robot_states(chain, _five_bar_motion(chain), None, chain_options={"variant": 1})


def test_an_identified_model_carries_its_options_and_old_models_still_load():
    """``IdentifiedModel.chain_options`` replaces the ``strut_model`` field: the old
    keyword, the old fourth positional field and a model pickled with the old field all
    give the options; ``.strut_model`` still reads, with a warning; a pickle round-trips."""
    import pickle

    chain = ClosedChain.example("five-bar")
    model = IdentifiedModel.from_robot(chain)
    assert dict(model.chain_options) == {}
    with pytest.warns(DeprecationWarning):
        by_keyword = IdentifiedModel(model.columns, model.values, strut_model="lumped")
    with pytest.warns(DeprecationWarning):
        by_position = IdentifiedModel(model.columns, model.values, None, "lumped")
    for old in (by_keyword, by_position):
        assert dict(old.chain_options) == {"strut_model": "lumped"}
        with pytest.warns(DeprecationWarning, match="chain_options"):
            assert old.strut_model == "lumped"
    saved = IdentifiedModel.__new__(IdentifiedModel)  # as a pickle of the old class loads
    saved.__setstate__(
        {"columns": model.columns, "values": model.values, "friction": None,
         "strut_model": "lumped", "_regressors": {}}
    )  # fmt: skip
    assert dict(saved.chain_options) == {"strut_model": "lumped"}
    again = pickle.loads(pickle.dumps(model))
    tool = _five_bar_motion(chain)
    np.testing.assert_array_equal(again.forces(chain, tool, None), model.forces(chain, tool, None))
    assert dict(again.chain_options) == {}
