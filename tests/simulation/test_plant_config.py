"""What a plant is configured with: :mod:`itd_pin.simulation.plant_config`
(:class:`~itd_pin.simulation.plant_config.PlantConfig` and its validation, the chain
options a robot's plant hook reads and their deprecated aliases, :func:`plant_chain`,
:func:`actuator_kinds`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from itd_pin import BodyState, ClosedChain, InvalidInputError, motion
from itd_pin.simulation.plant import Friction, Plant, PlantConfig
from itd_pin.simulation.plant_config import actuator_kinds, plant_chain


def test_plant_config_validation(robot):
    with pytest.raises(InvalidInputError, match="strut_model"):  # the ITD's hook refuses it
        Plant(robot, PlantConfig(chain_options={"strut_model": "rubber"}))
    with pytest.raises(InvalidInputError, match=r"chain_options.*strut_model and params only"):
        Plant(robot, PlantConfig(chain_options={"struts": "lumped"}))
    with pytest.raises(InvalidInputError, match="chain_options"):
        PlantConfig(chain_options=["lumped"])
    with pytest.raises(InvalidInputError, match=">= 0"):
        Friction(viscous=-np.ones(6))
    plant = Plant(robot)
    q0, v0 = plant.initial_state(
        BodyState.at_rest(robot.params.tool_home_in_base), motion.StaticPose().state(0)
    )
    with pytest.raises(InvalidInputError, match="duration"):
        plant.simulate(motion.StaticPose(), np.zeros(6), 1e-6, q0, v0)


def _inertias(robot) -> np.ndarray:
    return np.array([[i.mass, *i.lever, *i.inertia.ravel()] for i in Plant(robot).model.inertias])


def test_the_true_parameters_are_a_chain_option_params_its_deprecated_alias(robot):
    """PlantConfig(params=...) warns, naming chain_options={'params': ...}, and gives the
    plant that spelling gives: the same parameters, inertias and the same run, bit for bit."""
    heavy = dataclasses.replace(robot.params, tool_mass=robot.params.tool_mass * 1.1)
    new = Plant(robot, PlantConfig(chain_options={"params": heavy}, step=1e-3))
    with pytest.warns(DeprecationWarning, match=r"chain_options=\{'params': \.\.\.\}"):
        config = PlantConfig(params=heavy, step=1e-3)
    assert config.chain_option("params") is heavy
    old = Plant(robot, config)
    assert old.robot.params == new.robot.params == heavy and old.robot is not robot
    inertias = [
        np.array([[i.mass, *i.lever, *i.inertia.ravel()] for i in m.model.inertias])
        for m in (old, new)
    ]
    assert np.array_equal(*inertias) and not np.array_equal(inertias[0], _inertias(robot))
    tool = BodyState.at_rest(robot.params.tool_home_in_base)
    base = motion.sine("x", 1e-3, 12.0)
    runs = []
    for plant in (old, new):
        q0, v0 = plant.initial_state(tool, base.state(0.0))
        runs.append(plant.simulate(base, np.full(6, 0.5), 0.01, q0, v0).q)
    assert np.array_equal(*runs)
    with pytest.warns(DeprecationWarning), pytest.raises(InvalidInputError, match="twice"):
        PlantConfig(params=heavy, chain_options={"params": robot.params})


def test_the_strut_model_is_an_option_of_the_itds_plant_hook(robot):
    """The strut model reaches the ITD II's closed_chain(config) as a chain option (the
    generic PlantConfig names no ITD model); PlantConfig(strut_model=...) still works, a
    deprecated alias that forwards (its old default "distributed" forwards nothing: the
    hook's own default), and the run's record names the plant chain's model."""
    lumped = Plant(robot, PlantConfig(chain_options={"strut_model": "lumped"}))
    assert lumped.chain is robot.chain("lumped")
    assert Plant(robot).chain is robot.chain("distributed")
    with pytest.warns(DeprecationWarning, match=r"chain_options=\{'strut_model': 'lumped'\}"):
        old = PlantConfig(strut_model="lumped", step=1e-3)
    assert (
        old.chain_options == {"strut_model": "lumped"}
        and old.chain_option("strut_model") == "lumped"
    )
    assert Plant(robot, old).chain is robot.chain("lumped")
    with pytest.warns(DeprecationWarning):
        default = PlantConfig(strut_model="distributed")
    assert default.chain_options == {} and Plant(robot, default).chain is robot.chain()
    with pytest.warns(DeprecationWarning), pytest.raises(InvalidInputError, match="twice"):
        PlantConfig(strut_model="lumped", chain_options={"strut_model": "distributed"})
    from itd_pin.simulation.loop import simulate

    run = simulate(
        robot, motion.StaticPose(), motion.StaticPose(robot.params.tool_home_in_base),
        plant=PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3), duration=0.005,
    )  # fmt: skip
    assert run.settings["plant_strut_model"] == "lumped"


def test_actuator_kinds_follow_the_joints_types(robot):
    """The ITD II's sliders are prismatic, the Delta's motors and the five-bar's revolute
    (what the units of every actuator series and limit follow)."""
    assert actuator_kinds(robot.chain()) == ("prismatic",) * 6
    assert actuator_kinds(ClosedChain.example("delta")) == ("revolute",) * 3
    assert actuator_kinds(ClosedChain.example("five-bar")) == ("revolute",) * 2


def test_plant_chain_is_the_chain_or_what_the_robot_builds(robot):
    """A chain is its own plant chain; a robot's is what its closed_chain(config) returns;
    anything else is refused, naming the protocol."""
    five = ClosedChain.example("five-bar")
    assert plant_chain(five, PlantConfig()) is five
    assert plant_chain(robot, PlantConfig()) is robot.chain()
    with pytest.raises(InvalidInputError, match=r"closed_chain\(config\).*got str"):
        plant_chain("five-bar", PlantConfig())


def test_the_kind_of_an_actuator_is_the_chains_one_rule(monkeypatch):
    """``actuator_kinds`` and the chain study's friction ask ``ClosedChain.joint_kind``
    (no rule of their own): a chain that calls its revolute motors prismatic gets the
    prismatic kinds and the prismatic friction."""
    from itd_pin.experiments.chain_fidelity import FRICTION, friction

    delta = ClosedChain.example("delta")
    assert friction(delta).viscous[0] == FRICTION["revolute"]["viscous"]
    monkeypatch.setattr(ClosedChain, "joint_kind", lambda self, name: "prismatic")
    assert actuator_kinds(delta) == ("prismatic",) * 3
    assert friction(delta).viscous.tolist() == [FRICTION["prismatic"]["viscous"]] * 3


def test_the_plants_settings_are_the_chains_options_and_its_robots_own():
    """A chain's run records its plant's chain options and no strut model (the ITD II's
    word, from its robot's ``plant_settings``); the plant differs from the model exactly
    when it was built from another chain (a perturbed Delta), not for the same chain."""
    from itd_pin.simulation.loop import simulate

    delta = ClosedChain.example("delta")
    tool = motion.StaticPose(delta.workspace.home)
    same = simulate(delta, None, tool, plant=PlantConfig(step=1e-3), duration=0.005)
    assert same.settings["plant_chain_options"] == {} and "plant_strut_model" not in same.settings
    assert same.settings["plant_params_differ"] is False
    true = Plant(delta.perturbed(mass_rel=0.1, seed=1), PlantConfig(step=1e-3))
    other = simulate(delta, None, tool, plant=true, duration=0.005)
    assert other.settings["plant_params_differ"] is True
