"""The feed-forward family: the registry, the generic members, and a member written here
plugging into ``simulate()`` by registration alone (issue 22)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import ClosedChain, Robot, motion
from itd_pin.control import feedforward
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.feedforward import Pinocchio, PinocchioNoVelocityTerms, tool_states
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig
from itd_pin.state import BodyState


@pytest.fixture(scope="module")
def five_bar():
    return ClosedChain.example("five-bar")


def _circle_states(chain, n=5):
    """Batched desired tool states along a circle at 0.3 m/s, past its start-up (0.2–0.4 s:
    velocities and accelerations well away from zero)."""
    path = motion.CirclePath(chain.workspace.home, radius=0.01, speed=0.3)
    return BodyState.stack([path.state(t) for t in np.linspace(0.2, 0.4, n)])


# ------------------------------------------------------------------ registry
def test_names_and_defaults_per_robot(five_bar):
    generic = ("none", "pinocchio", "pinocchio_no_velocity_terms")
    assert feedforward.names(five_bar) == generic
    assert feedforward.default_name(five_bar) == "pinocchio"
    robot = Robot.itd2()
    itd = feedforward.names(robot)
    assert itd[:3] == generic
    assert set(itd[3:]) == {
        "closed_form",
        "closed_form_no_velocity_terms",
        "pinocchio_lumped",
        "pinocchio_distributed",
        "identified",
    }
    assert feedforward.default_name(robot) == "closed_form"
    assert Controller(robot).feedforward.name == "closed_form"
    assert Controller(five_bar).config.feedforward == "pinocchio"


def test_one_validation_in_the_users_words(five_bar):
    with pytest.raises(
        InvalidInputError, match=r"expected one of \('none', 'pinocchio'.*offers.*'closed_form'"
    ):
        Controller(five_bar, ControllerConfig(feedforward="closed_form"))
    with pytest.raises(InvalidInputError, match="feedforward"):
        ControllerConfig(feedforward=object())
    with pytest.raises(InvalidInputError, match="registered already"):
        feedforward.register("pinocchio", Pinocchio.for_robot)
    with pytest.raises(InvalidInputError, match="not registered"):
        feedforward.unregister("no such model")
    with pytest.raises(InvalidInputError, match="identified"):
        Controller(Robot.itd2(), ControllerConfig(feedforward="identified"))


# ------------------------------------------------------------ generic members
def _velocity_map(chain, q):
    """(nv, n_a) ``G``: joint velocities of unit actuator velocities (null space of the
    closure Jacobian, normalised on the actuated rows), from an SVD."""
    jac = chain.closure_jacobian(q)
    _, s, vt = np.linalg.svd(jac)
    rank = int(np.sum(s > 1e-10 * s[0]))
    null = vt[rank:].T
    return null @ np.linalg.inv(null[chain.actuated_v])


def test_no_velocity_terms_is_the_virtual_work_of_m_a_plus_gravity(five_bar):
    """``pinocchio_no_velocity_terms`` = Gᵀ rnea(q, 0, a) (virtual work through the closures,
    Pinocchio's RNEA at v = 0 with the desired accelerations): an independent computation;
    and it is neither the full model (the velocity terms are gone) nor gravity (the
    accelerations are kept)."""
    chain = five_bar
    tools = _circle_states(chain)
    member = PinocchioNoVelocityTerms(chain)
    got, parts = member.forces(tools, None)
    assert parts == {}
    qs, vs, accs = tool_states(chain, tools, None)
    data = chain.model.createData()
    zero = np.zeros(chain.nv)
    want = np.array(
        [
            _velocity_map(chain, q).T @ pin.rnea(chain.model, data, q, zero, a)
            for q, a in zip(qs, accs, strict=True)
        ]
    )
    np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-10)
    full, _ = Pinocchio(chain).forces(tools, None)
    gravity = member.gravity(tools, None)
    scale = np.abs(full).max()
    assert np.abs(full - got).max() > 1e-2 * scale  # the velocity terms matter here
    assert np.abs(got - gravity).max() > 1e-1 * scale  # the accelerations are kept
    np.testing.assert_allclose(
        full, [_velocity_map(chain, q).T @ pin.rnea(chain.model, data, q, v, a)
               for q, v, a in zip(qs, vs, accs, strict=True)], rtol=1e-8, atol=1e-10,
    )  # fmt: skip


# ------------------------------------------------------------ the ITD's members
def test_the_itd_members_by_name_and_by_instance():
    """A member given as an instance plans what its name plans; ``none`` is the closed
    form's gravity alone; switching gravity compensation off removes exactly it."""
    from itd_pin.robots.itd2.feedforward import ClosedForm, PinocchioLumped

    robot = Robot.itd2()
    times = np.linspace(0.0, 0.02, 5)
    hand, still = motion.sine("x", 1e-3, 5.0), motion.StaticPose(robot.params.tool_home_in_base)
    tools = BodyState.stack([still.state(t) for t in times])
    bases = BodyState.stack([hand.state(t) for t in times])

    def plan(ff, **kw):
        return Controller(robot, ControllerConfig(feedforward=ff, **kw)).plan(tools, bases)

    for member in (ClosedForm(robot), PinocchioLumped(robot)):
        np.testing.assert_array_equal(plan(member).feedforward, plan(member.name).feedforward)
    gravity = ClosedForm(robot).gravity(tools, bases)
    assert np.abs(gravity).min() > 0.1  # [N]: the struts' and tool's weight on each slider
    np.testing.assert_array_equal(plan("none").feedforward, gravity)
    assert not plan("none", gravity_compensation=False).feedforward.any()
    on, off = plan("closed_form"), plan("closed_form", gravity_compensation=False)
    np.testing.assert_allclose(on.feedforward - off.feedforward, gravity, rtol=0, atol=1e-12)
    assert np.abs(off.feedforward).max() > 1e-3  # the base's shaking needs force


# ------------------------------------------------- a member written in a test
class ChainOwnID:
    """A five-bar feed-forward written outside the package: the chain's own closed-loop
    inverse dynamics (``scale`` 1: the same physics as ``"pinocchio"``)."""

    def __init__(self, chain, scale=1.0, name="test_own_id"):
        self.chain, self.scale, self.name = chain, scale, name

    def _states(self, tool, base):
        tool = tool.as_batch()
        qs, q = [], None
        for k in range(len(tool)):
            q, v, a = self.chain.tool_state(tool[k], None, q)
            qs.append((q, v, a))
        return qs

    def forces(self, tool, base):
        f = [self.chain.inverse_dynamics(q, v, a).actuator for q, v, a in self._states(tool, base)]
        return self.scale * np.array(f), {}

    def gravity(self, tool, base):
        zero = np.zeros(self.chain.nv)
        g = [
            self.chain.inverse_dynamics(q, zero, zero).actuator
            for q, _, _ in self._states(tool, base)
        ]
        return self.scale * np.array(g)


@pytest.fixture
def registered():
    """Register the test's members (same physics, and scaled) for closed chains; removed after."""
    names = {"test_own_id": 1.0, "test_own_id_scaled": 1.3}
    for name, scale in names.items():
        feedforward.register(
            name, lambda chain, config, s=scale, n=name: ChainOwnID(chain, s, n), ClosedChain
        )
    yield names
    for name in names:
        feedforward.unregister(name)


def _run(chain, ff):
    tool = motion.CirclePath(chain.workspace.home, radius=0.01, speed=0.1)
    return simulate(
        chain, None, tool, ControllerConfig(feedforward=ff), None, PlantConfig(step=5e-4), 0.05
    )


def test_a_registered_member_plugs_into_simulate(five_bar, registered):
    assert "test_own_id" in feedforward.names(five_bar)
    assert "test_own_id" not in feedforward.names(Robot.itd2())  # registered for chains only
    builtin = _run(five_bar, "pinocchio")
    own = _run(five_bar, "test_own_id")
    assert own.settings["feedforward"] == "test_own_id"
    np.testing.assert_allclose(own.force, builtin.force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(own.tool_error, builtin.tool_error, rtol=1e-7, atol=1e-13)
    scaled = _run(five_bar, "test_own_id_scaled")
    assert np.abs(scaled.force - builtin.force).max() > 1e-3 * np.abs(builtin.force).max()
    # the same member given as an instance, unregistered
    instance = _run(five_bar, ChainOwnID(five_bar, 1.0, "unregistered"))
    assert instance.settings["feedforward"] == "unregistered"
    np.testing.assert_allclose(instance.force, builtin.force, rtol=1e-9, atol=1e-12)


def test_a_registered_member_plugs_into_the_cli(registered, tmp_path, capsys):
    """``itd-pin simulate --robot five-bar --ff NAME`` in-process, after registration."""
    import json

    from itd_pin.cli import main

    metrics = {}
    for ff in ("pinocchio", "test_own_id", "test_own_id_scaled"):
        out = tmp_path / f"{ff}.json"
        argv = ["simulate", "--robot", "five-bar", "--tool", "circle", "--ff", ff]
        assert main([*argv, "--duration", "0.05", "--json", str(out)]) == 0
        assert f"five-bar: feed-forward {ff}," in capsys.readouterr().out
        metrics[ff] = json.loads(out.read_text())
    assert metrics["test_own_id"]["settings"]["feedforward"] == "test_own_id"
    for key in ("rms_m", "max_m"):
        same, builtin = metrics["test_own_id"][key], metrics["pinocchio"][key]
        assert same == pytest.approx(builtin, rel=1e-6)
        assert metrics["test_own_id_scaled"][key] > 2 * builtin
    assert main(["simulate", "--robot", "five-bar", "--ff", "no_such_model"]) == 2
    err = capsys.readouterr().err
    assert "--ff" in err and "test_own_id" in err  # the registry's names, in the CLI's words


def test_which_members_feed_forward_is_the_members_own_word():
    """``feeds_forward``: ``none`` (its class says so) feeds only gravity; a member registered
    with ``feeds_forward=False`` is labelled the PD alone too, and the timing of the loop
    then has no feed-forward lag (no name is known by its spelling)."""
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.experiments.frequency import controller_label
    from itd_pin.experiments.timing import path_lags

    assert not feedforward.feeds_forward("none") and feedforward.feeds_forward("pinocchio")
    assert feedforward.feeds_forward(None)
    assert controller_label("none") == "PD" and controller_label("pinocchio") == "PD+FF pinocchio"
    feedforward.register("quiet", feedforward.NoFeedForward.for_robot, feeds_forward=False)
    try:
        assert controller_label("quiet") == "PD"
        assert path_lags(ControllerConfig(feedforward="quiet"), 1e-3).feedforward is None
        assert path_lags(ControllerConfig(feedforward="pinocchio"), 1e-3).feedforward is not None
    finally:
        feedforward.unregister("quiet")
