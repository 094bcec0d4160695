"""The ITD II's built models shared by robots of equal parameters
(:mod:`itd_pin.robots.itd2._built`): a robot of other parameters, gravity or strut model
never gets another's model; one of equal ones gets a copy, bit for bit a fresh build's,
that it may change without changing any other robot's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import Robot
from itd_pin.robots.itd2 import _built
from itd_pin.robots.itd2.params import RobotParams


@pytest.fixture
def fresh_cache():
    """An empty cache for the test (and after it, none of its entries left)."""
    _built.clear()
    yield
    _built.clear()


def _inertias(model: pin.Model) -> np.ndarray:
    return np.array([[i.mass, *i.lever, *i.inertia.ravel()] for i in model.inertias])


def _fresh(params: RobotParams, strut_model: str = "distributed", gravity=None) -> Robot:
    """A robot built with nothing kept (its model parsed from its own URDF)."""
    _built.clear()
    robot = Robot(params, gravity_world=gravity)
    robot.chain(strut_model)
    return robot


def test_other_parameters_gravity_or_strut_model_get_their_own_model(fresh_cache):
    """After the default robot's models are kept, a perturbed robot's model, one under
    another gravity and the lumped model are each a fresh build's, not the kept one."""
    default = Robot.itd2()
    default.chain("distributed")
    kept = _inertias(default.model)
    perturbed = RobotParams.itd2().perturbed(mass_rel=0.1, geometry_abs=1e-4, seed=3)
    cases = (
        (perturbed, "distributed", None),
        (RobotParams.itd2(), "distributed", np.array([0.0, 9.81, 0.0])),
        (RobotParams.itd2(), "lumped", None),
    )
    for params, strut_model, gravity in cases:
        default.chain("distributed")  # the default's model kept again
        robot = Robot(params, gravity_world=gravity)
        got = robot.closed_loop(strut_model).model
        q_home = robot.chain(strut_model).q_reference
        expected = _fresh(params, strut_model, gravity)
        want = expected.closed_loop(strut_model).model
        np.testing.assert_array_equal(_inertias(got), _inertias(want))
        np.testing.assert_array_equal(got.gravity.vector, want.gravity.vector)
        np.testing.assert_array_equal(q_home, expected.chain(strut_model).q_reference)
        if gravity is None:
            assert np.abs(_inertias(got) - kept).max() > 1e-6
        else:
            np.testing.assert_array_equal(got.gravity.linear, gravity)


def test_equal_parameters_share_the_build_bit_for_bit(fresh_cache):
    """A second robot of equal (not the same) parameters is served from the cache, and its
    model, home configuration and dynamics are a fresh build's to the last bit."""
    first = Robot(RobotParams.itd2())
    first.chain()
    assert len(_built._ENTRIES) == 1
    second = Robot(RobotParams.itd2())
    chain = second.chain()
    assert len(_built._ENTRIES) == 1  # a hit: nothing built
    assert second.closed_loop() is not first.closed_loop()
    assert second.model is not first.model
    fresh = _fresh(RobotParams.itd2())
    np.testing.assert_array_equal(chain.q_reference, fresh.chain().q_reference)
    rng = np.random.default_rng(0)
    q = chain.q_reference
    v, a = rng.normal(size=(2, fresh.model.nv))
    tau = pin.rnea(second.model, second.model.createData(), q, v, a)
    np.testing.assert_array_equal(tau, pin.rnea(fresh.model, fresh.model.createData(), q, v, a))


def test_a_robot_changing_its_model_changes_no_other(fresh_cache):
    """The cache hands out copies: one robot's model changed in place (gravity, a mass, a
    constraint's placement) leaves the next robot of the same parameters as built: the
    robot that built it and one served from the cache alike."""
    for _ in range(2):  # the first builds the model, the second is served a copy
        clm = Robot.itd2().closed_loop()
        clm.model.gravity = pin.Motion(np.array([1.0, 2.0, 3.0]), np.zeros(3))
        clm.model.inertias[3].mass = 123.0
        clm.constraint_models[0].joint1_placement = pin.SE3.Identity()
    second = Robot.itd2()
    model = second.model
    np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -9.81])
    assert model.inertias[3].mass != 123.0
    fresh = _fresh(RobotParams.itd2())
    np.testing.assert_array_equal(_inertias(model), _inertias(fresh.model))
    np.testing.assert_array_equal(
        second.constraint_models[0].joint1_placement.homogeneous,
        fresh.constraint_models[0].joint1_placement.homogeneous,
    )


def test_a_robot_with_its_own_urdf_is_not_served_from_the_cache(fresh_cache):
    """A subclass whose URDF is its own (``urdf_string`` overridden) builds its model every
    time, never the kept model of its parameters."""
    Robot.itd2().chain()

    class Heavier(Robot):
        def urdf_string(self, strut_model: str = "distributed") -> str:
            text = super().urdf_string(strut_model)
            return text.replace('<mass value="', '<mass value="1', 1)

    model = Heavier(RobotParams.itd2()).model
    assert model.inertias[1].mass > Robot.itd2().model.inertias[1].mass + 1.0


def test_the_key_is_every_field_of_the_parameters():
    """Every field of the parameters enters the key: a change to any one, the gravity or
    the strut model gives another key."""
    params = RobotParams.itd2()
    gravity = np.array([0.0, 0.0, -9.81])
    base = _built.key(params, gravity, "distributed")
    assert _built.key(RobotParams.itd2(), gravity.copy(), "distributed") == base
    for field in dataclasses.fields(params):
        value = np.asarray(getattr(params, field.name), dtype=float)
        changed = value * (1.0 + 1e-9) + 1e-12
        other = object.__new__(RobotParams)  # no validation: any value of the field
        for f in dataclasses.fields(params):
            object.__setattr__(other, f.name, getattr(params, f.name))
        object.__setattr__(other, field.name, changed if value.ndim else float(changed))
        assert _built.key(other, gravity, "distributed") != base, field.name
    assert _built.key(params, gravity + np.array([0.0, 0.0, 1e-12]), "distributed") != base
    assert _built.key(params, gravity, "lumped") != base


def test_the_default_parameters_are_made_once_and_cannot_change():
    """``Robot.itd2()`` and ``Robot()`` share one :meth:`RobotParams.itd2` (made once), which
    no robot can change: its arrays are read-only, its fields frozen."""
    first, second = Robot.itd2(), Robot()
    assert first.params is second.params
    assert first.params == RobotParams.itd2()
    with pytest.raises(ValueError, match="read-only"):
        first.params.strut_lengths[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        first.params.base_mass = 2.0
    assert second.params == RobotParams.itd2()
