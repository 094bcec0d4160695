"""The linearisation and the frequency response on generic closed chains (the example
robots: a hand-held Gough–Stewart platform, a fixed Delta, a five-bar): Pinocchio's derivatives
against finite differences of the plant, the linear prediction against the nonlinear
closed-loop simulation with the generic feed-forward members, and what a chain is refused."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import InvalidInputError
from itd_pin.analysis import (
    equilibrium,
    frequency_response,
    frequency_responses,
    linearisation_hooks,
    linearise_controller,
    linearise_plant,
)
from itd_pin.analysis.hooks import CHAIN_HOOKS
from itd_pin.analysis.linearise import configuration_for_actuators
from itd_pin.analysis.verification import compare
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.feedforward import Pinocchio
from itd_pin.model.chain import ClosedChain
from itd_pin.simulation.plant import Friction, Plant, PlantConfig
from itd_pin.simulation.stiffness import chain_friction_rate, sample_substep
from tests.analysis._finite_differences import check_plant_linearisation
from tests.analysis._finite_differences import relative_error as _rel

TOLERANCE_DB = 0.02
"""The bound of ``tests/analysis/test_frequency.py``'s ITD II cases, for the same reason: the linear
model reaches ~1e-5 dB of the simulation here, and a looser bound would pass a model that
forgot the hold's half-sample lag (~0.2-0.4 dB); dropping the feed-forward from the linear
model moves the ``rz`` case by ~5 dB."""


@pytest.fixture(scope="module")
def gough_stewart():
    return ClosedChain.example("gough-stewart")


@pytest.fixture(scope="module", params=["gough-stewart", "delta"])
def linearised(request):
    """Off home, a tilted base (hand-held root), friction and perturbed inertias in the
    plant (a static error under the controller's Pinocchio gravity)."""
    chain = ClosedChain.example(request.param)
    true = chain.perturbed(mass_rel=0.05, seed=3)
    fr = Friction()  # the slider's defaults: stiff (on the Delta's motors 210 000 1/s)
    step = sample_substep(1e-3, chain_friction_rate(true, fr), "rk4")  # the plant's guard
    plant = Plant(true, PlantConfig(friction=fr, step=step))
    ctrl = Controller(chain, ControllerConfig(feedforward="pinocchio"))
    pose = chain.workspace.home.copy()
    base = np.eye(4)
    if chain.root == "free":
        pose[:3, 3] += [0.004, -0.003, 0.005]
        pose[:3, :3] = pose[:3, :3] @ pin.rpy.rpyToMatrix(0.02, -0.01, 0.03)
        base[:3, :3] = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
        base[:3, 3] = [0.1, 0.2, 0.3]
    else:
        pose[:3, 3] += [0.01, -0.005, 0.008]
    q = equilibrium(plant, ctrl, base @ pose, base)
    return plant, q, linearise_plant(plant, q)


def test_chain_linearisation_matches_finite_differences_of_the_plant(linearised):
    plant, q, lin = linearised
    check_plant_linearisation(plant, q, lin)
    if plant.chain.root != "free":
        assert lin.base_pose.shape == (plant.chain.n_actuated, 0)
        assert lin.tool.shape == (6, plant.chain.n_actuated)
    assert list(lin.points) == ["tool"]  # a chain has its tool frame only


def test_chain_controller_linearisation_is_kinematically_consistent(gough_stewart):
    """The references' pose gain equals their rates' twist gain (d/dt of the same map)."""
    ctrl = Controller(gough_stewart, ControllerConfig(feedforward="pinocchio"))
    base = np.eye(4)
    base[:3, :3] = pin.rpy.rpyToMatrix(0.1, 0.2, -0.3)
    lin = linearise_controller(ctrl, base @ gough_stewart.workspace.home, base)
    assert _rel(lin.q_d["pose"], lin.qd_d["twist"]) < 1e-6
    assert np.abs(lin.q_d["acceleration"]).max() == 0.0
    assert np.abs(lin.feedforward["acceleration"]).max() > 0.0  # the inertial forces


@pytest.mark.parametrize(
    "axis, frequency, ff, delay",
    [
        ("rz", 10.0, "pinocchio", 1e-3),
        ("y", 3.0, "pinocchio", 0.0),
        ("z", 20.0, "none", 1e-3),
    ],
)
@pytest.mark.slow
def test_chain_linear_prediction_matches_the_simulation(gough_stewart, axis, frequency, ff, delay):
    case = compare(gough_stewart, axis, frequency, ff, delay)
    assert abs(case["difference_db"]) < TOLERANCE_DB, case
    if ff == "pinocchio" and axis == "rz":  # the case tells a loop without its feed-forward
        without = frequency_response(
            gough_stewart, gough_stewart.workspace.home, ControllerConfig(feedforward="none"),
            [frequency], delay=delay, plant=PlantConfig(step=1e-3),
        ).transfer(axis)[0]  # fmt: skip
        assert abs(20 * np.log10(without / case["simulated"])) > 50 * TOLERANCE_DB


def test_a_feedforward_instance_is_linearised_as_given(gough_stewart):
    """The controller's own member is linearised (not rebuilt from its name): an
    unregistered member with the same forces gives the registered member's response."""

    class Same:
        name = "same_as_pinocchio"

        def __init__(self, chain):
            self.exact = Pinocchio(chain)

        def forces(self, tool, base):
            return self.exact.forces(tool, base)

        def gravity(self, tool, base):
            return self.exact.gravity(tool, base)

    home = gough_stewart.workspace.home
    cfgs = [ControllerConfig(feedforward="pinocchio"), ControllerConfig(feedforward="none")]
    named, none = frequency_responses(gough_stewart, home, cfgs, [2.0, 9.0])
    mine = frequency_response(
        gough_stewart, home, ControllerConfig(feedforward=Same(gough_stewart)), [2.0, 9.0]
    )
    np.testing.assert_allclose(mine.tool, named.tool, rtol=1e-12, atol=0)
    assert mine.settings["feedforward"] == "same_as_pinocchio"
    assert _rel(none.tool, named.tool) > 0.1  # the feed-forward shows in the response
    assert list(named.points) == ["tool"]
    from itd_pin.analysis import output_points

    assert output_points(gough_stewart) == ("tool",)
    with pytest.raises(InvalidInputError, match="no point 'drill_tip'") as err:
        named.matrix("drill_tip")
    assert err.value.argument == "point"


def test_a_chain_plant_that_is_not_the_model_is_said(gough_stewart):
    home = gough_stewart.workspace.home
    true = Plant(gough_stewart.perturbed(mass_rel=0.1, seed=1))
    fr = frequency_response(gough_stewart, home, None, [1.0], plant=true)
    assert fr.settings["plant_params_differ"] is True
    assert (
        frequency_response(gough_stewart, home, None, [1.0]).settings["plant_params_differ"]
        is False
    )
    assert linearisation_hooks(true.robot) is CHAIN_HOOKS
    assert fr.settings["static_error_m"] != [0.0] * 6  # the true gravity is not the model's


def test_a_fixed_root_has_no_frequency_response_and_redundant_closures_are_refused():
    """The five-bar's planar loop is closed by a 3-D constraint: one redundant row, whose
    force Pinocchio's derivatives cannot tell (they miss its finite differences by O(1))."""
    chain = ClosedChain.example("five-bar")
    with pytest.raises(InvalidInputError, match="root is fixed") as err:
        frequency_response(chain, chain.workspace.home, None, [1.0])
    assert err.value.argument == "robot"
    plant = Plant(chain)
    ctrl = Controller(chain, ControllerConfig(feedforward="pinocchio"))
    q = equilibrium(plant, ctrl, chain.workspace.home, np.eye(4))
    with pytest.raises(InvalidInputError, match="redundant rows"):
        linearise_plant(plant, q)


def test_a_chain_pose_outside_its_workspace_is_refused(gough_stewart):
    pose = gough_stewart.workspace.home.copy()
    pose[1, 3] += 1.5 * gough_stewart.workspace.half_range[1]
    with pytest.raises(InvalidInputError, match="outside the workspace") as err:
        frequency_response(gough_stewart, pose, None, [1.0])
    assert err.value.argument == "tool_in_base"


def test_the_old_slider_names_warn_and_give_the_new(linearised):
    """``PlantLinearisation.slider_q`` and ``configuration_for_sliders`` (the ITD II's words)
    are deprecated aliases of ``actuator_q`` and ``configuration_for_actuators``."""
    from itd_pin.analysis.linearise import configuration_for_sliders

    plant, q, lin = linearised
    with pytest.warns(DeprecationWarning, match="actuator_q"):
        assert lin.slider_q is lin.actuator_q
    with pytest.warns(DeprecationWarning, match="configuration_for_actuators"):
        old = configuration_for_sliders(plant, q, lin.actuator_q)
    np.testing.assert_array_equal(old, configuration_for_actuators(plant, q, lin.actuator_q))


def test_the_output_points_and_settings_are_the_robots_own(gough_stewart, monkeypatch):
    """The points are what the robot's hooks name, in their order, each its own block of
    the loop's outputs (a name for the tool's frame again gives the tool's transfer, the
    platform's origin another); the hooks' settings entries join the settings, the
    plant's chain options are written generically, and the old ``drill_tip`` reads warn.
    A point's transfer is its own block: the platform's origin as a second point equals
    it as the only one."""
    import itd_pin.analysis.hooks as hooks
    from itd_pin.analysis import output_points

    home = gough_stewart.workspace.home
    plain = frequency_response(gough_stewart, home, None, [2.0, 9.0])
    tool = gough_stewart.tool_frame
    parent = gough_stewart.model.frames[tool].parentJoint
    other = next(
        k for k, fr in enumerate(gough_stewart.model.frames)
        if fr.parentJoint != parent and fr.parentJoint > 0
    )  # fmt: skip
    named = hooks.LinearisationHooks(
        hooks.CHAIN_HOOKS.configuration,
        hooks.CHAIN_HOOKS.holding_force,
        lambda plant: {"tool": tool, "again": tool, "elsewhere": other},
        lambda plant: {"robot_entry": 1},
    )
    monkeypatch.setattr(hooks, "CHAIN_HOOKS", named)
    fr = frequency_response(gough_stewart, home, None, [2.0, 9.0])
    assert list(fr.points) == ["tool", "again", "elsewhere"] == list(output_points(gough_stewart))
    np.testing.assert_allclose(fr.tool, plain.tool, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(fr.matrix("again"), fr.tool, rtol=1e-12, atol=1e-15)
    assert _rel(fr.matrix("elsewhere"), fr.tool) > 1e-3
    alone = hooks.LinearisationHooks(
        named.configuration, named.holding_force, lambda plant: {"tool": other}
    )
    monkeypatch.setattr(hooks, "CHAIN_HOOKS", alone)  # that frame as the only point
    there = frequency_response(gough_stewart, home, None, [2.0, 9.0]).tool
    np.testing.assert_allclose(fr.matrix("elsewhere"), there, rtol=1e-12, atol=1e-15)
    assert fr.settings["robot_entry"] == 1 and fr.settings["plant_chain_options"] == {}
    assert "plant_strut_model" not in plain.settings
    with pytest.warns(DeprecationWarning, match="points"):
        assert fr.drill_tip is None
    with pytest.warns(DeprecationWarning, match="point_names"):
        assert hooks.POINTS == ("tool", "drill_tip")
    no_tool = hooks.LinearisationHooks(
        named.configuration, named.holding_force, lambda plant: {"again": tool}
    )
    monkeypatch.setattr(hooks, "CHAIN_HOOKS", no_tool)
    with pytest.raises(InvalidInputError, match="'tool' then the robot's own names"):
        frequency_response(gough_stewart, home, None, [2.0])
