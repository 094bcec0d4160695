"""The ITD II's loop for every shipped chain: Pinocchio feed-forward (a bound a wrong model
breaks), saturation at the URDF's effort limit, the base sensing of a hand-held root, files."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from itd_pin import BodyState, ClosedChain, motion
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.feedforward import tool_states
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.exceptions import ActuatorLimitWarning, InvalidInputError
from itd_pin.model.chain import AXES, ActuatorLimits
from itd_pin.simulation.loop import SimulationResult, simulate
from itd_pin.simulation.plant import Friction, Plant, PlantConfig

IDEAL = Sensors(BaseSensor(delay=0.0))
STEP = PlantConfig(step=1e-3)


def _rebuilt(chain: ClosedChain, xml: str) -> ClosedChain:
    """``chain`` from another URDF text (same joints, root, tool and workspace)."""
    return ClosedChain.from_urdf(
        xml,
        chain.actuated,
        chain.root,
        chain.tool,
        task_axes=[AXES[i] for i in chain.task_axes],
        workspace=chain.workspace,
    )


def _heavier(xml: str, factor: float) -> str:
    """Every link's mass and inertia times ``factor`` (a physically consistent wrong model)."""

    def scale(match):
        return f'{match.group(1)}="{float(match.group(2)) * factor!r}"'

    return re.sub(r'\b(value|ixx|iyy|izz|ixy|ixz|iyz)="([^"]+)"', scale, xml)


def _case(name: str):
    """``(chain, base, tool)``: the hand shakes a hand-held root; a fixed-root chain moves
    its tool (a circle for the Delta, a line in its plane for the five-bar)."""
    chain = ClosedChain.example(name)
    home = chain.workspace.home
    if chain.root == "free":
        return chain, motion.sine("x", 1e-3, 5.0), motion.StaticPose(home)
    if name == "delta":
        return chain, None, motion.CirclePath(home, radius=0.01, speed=0.1)
    return chain, None, motion.LinePath(home, np.r_[1.0, 0.0, 1.0], 0.01, 0.1)


@pytest.mark.parametrize(
    "name, factor", [("gough-stewart", 100.0), ("delta", 30.0), ("five-bar", 30.0)]
)
@pytest.mark.slow
def test_pinocchio_feedforward_beats_pd_and_a_wrong_model_does_not(name, factor):
    """PD + the chain's own Pinocchio feed-forward leaves ``factor`` times less tool error
    than PD (with gravity compensation); the same loop with the feed-forward of a model
    30 % heavier than the plant loses most of that gain (its error is >= 5x larger)."""
    chain, base, tool = _case(name)
    wrong = _rebuilt(chain, _heavier(chain.clm.xml, 1.3))
    truth = Plant(chain, STEP)
    rms = {}
    for label, model, ff in (
        ("pd", chain, "none"),
        ("ff", chain, "pinocchio"),
        ("wrong", wrong, "pinocchio"),
    ):
        run = simulate(
            model, base, tool, ControllerConfig(feedforward=ff), IDEAL, truth, 0.1, settle=0.02
        )
        assert run.closure_residual.max() <= 1e-10
        rms[label] = run.rms_m()
    assert rms["ff"] < rms["pd"] / factor, rms
    assert rms["wrong"] > 5.0 * rms["ff"], rms


@pytest.mark.parametrize("name", ["gough-stewart", "delta", "five-bar"])
def test_feedforward_satisfies_the_virtual_power_identity(name):
    """The loop's feed-forward forces do the tree's work on the desired motion:
    ``F·q̇_a (+ root wrench·root twist) = vᵀ rnea(q, v, a)`` to 1e-9 relative."""
    import pinocchio as pin

    chain, base, tool = _case(name)
    ctrl = Controller(chain, ControllerConfig(feedforward="pinocchio", gravity_compensation=True))
    times = np.linspace(0.0, 0.05, 6)
    tools = BodyState.stack([tool.state(t) for t in times])
    bases = None if base is None else BodyState.stack([base.state(t) for t in times])
    plan = ctrl.plan(tools, bases)
    qs, vs, accs = tool_states(chain, tools, bases)
    for k in range(len(times)):
        q, v, a = qs[k], vs[k], accs[k]
        f = chain.inverse_dynamics(q, v, a)
        np.testing.assert_array_equal(plan.feedforward[k], f.actuator)
        tree = v @ pin.rnea(chain.model, chain.data, q, v, a)
        power = plan.feedforward[k] @ v[chain.actuated_v]
        if chain.root_v.size:
            power += f.root_wrench @ v[chain.root_v]
        assert abs(power - tree) <= 1e-9 * max(abs(tree), np.abs(v).max()), (power, tree)


def test_the_limit_warning_names_the_actuators_over_their_limit_in_their_units():
    """A Delta whose first motor's URDF effort is 0.05 N m, its chain owned by a robot object
    (as the ITD II's chain is: no file units in the settings): the warning gives the
    revolute motors' units (N m) and names the one motor over its limit, by its joint."""
    delta = ClosedChain.example("delta")
    xml = re.sub(
        r'(<joint name="arm_1_motor".*?effort=")5\.0(")', r"\g<1>0.05\2", delta.clm.xml, flags=re.S
    )
    weak = _rebuilt(delta, xml)
    weak.owner = object()
    first = weak.actuated.index("arm_1_motor")
    limits = np.full(3, 5.0)
    limits[first] = 0.05
    assert weak.limits.force.tolist() == limits.tolist()
    tool = motion.StaticPose(delta.workspace.home)
    with pytest.warns(ActuatorLimitWarning) as caught:
        run = simulate(weak, None, tool, None, None, STEP, 0.05)
    assert "actuator_units" not in run.settings
    peaks = np.abs(run.force).max(axis=0)
    assert ((peaks > limits) == (np.arange(3) == first)).all()
    (warning,) = [w for w in caught if issubclass(w.category, ActuatorLimitWarning)]
    listed = "[" + ", ".join(f"{x:g}" for x in limits) + "] N m"
    expected = f"peak force {peaks.max():.3g} N m > limit {listed} (arm_1_motor);"
    assert expected in str(warning.message)


def test_saturation_clips_at_the_urdf_effort_limit():
    """A Delta whose motors' URDF effort is 0.05 N m (below the 0.087 N m that hold it):
    ``saturate`` clips every force there; without it the run warns of the exceeded limit."""
    delta = ClosedChain.example("delta")
    xml = re.sub(
        r'(<joint name="arm_\d_motor".*?effort=")5\.0(")', r"\g<1>0.05\2", delta.clm.xml, flags=re.S
    )
    weak = _rebuilt(delta, xml)
    assert weak.limits.force.tolist() == [0.05] * 3
    assert delta.limits.force.tolist() == [5.0] * 3 and delta.limits.velocity.tolist() == [20.0] * 3
    tool = motion.StaticPose(delta.workspace.home)
    with pytest.warns(ActuatorLimitWarning, match=r"saturated at ±0.05 N m in 100\.0%"):
        run = simulate(weak, None, tool, None, None, STEP, 0.05, saturate=True)
    assert np.abs(run.force).max() == pytest.approx(0.05, rel=0, abs=1e-15)
    assert run.saturated_fraction() > 0.5
    lim = run.limits()
    assert lim["force_limit_N"] == 0.05 and "force" not in lim["violated"]
    assert run.settings["actuator_units"]["force"] == "N m"
    with pytest.warns(ActuatorLimitWarning, match="limit 0.05 N m"):
        free = simulate(weak, None, tool, None, None, STEP, 0.05)
    assert "force" in free.limits()["violated"] and free.rms_m() < run.rms_m()


@pytest.mark.slow
def test_hand_held_chain_takes_every_base_sensing():
    """The estimator (IMU + tracker Kalman filter) and the tracker run for a hand-held chain
    as for the ITD II; a late, noisy base costs the feed-forward accuracy."""
    from itd_pin.estimation import base_sensing

    chain, base, tool = _case("gough-stewart")
    runs = {}
    for kind in ("ideal", "estimator"):
        sensing = base_sensing(kind, BaseSensor(0.0))
        runs[kind] = simulate(chain, base, tool, None, Sensors(sensing), STEP, 0.1, settle=0.02)
    assert runs["estimator"].settings["base_sensing"]["kind"] == "estimator"
    assert runs["ideal"].rms_m() < runs["estimator"].rms_m() < 1e-3


def test_npz_and_csv_round_trip(tmp_path):
    chain, base, tool = _case("gough-stewart")
    run = simulate(chain, base, tool, None, IDEAL, STEP, 0.03)
    back = SimulationResult.load_npz(run.save_npz(tmp_path / "run.npz"))
    for name in SimulationResult._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    assert back.settings == run.settings and back.task_axes == tuple(AXES)
    assert back.metrics() == run.metrics()
    cols = SimulationResult.read_csv(run.save_csv(tmp_path / "run.csv"))
    assert len(cols) == 1 + 6 + 3 + 4 * chain.n_actuated
    np.testing.assert_allclose(cols["F5"], run.force[:, 5], rtol=1e-9, atol=0)
    np.testing.assert_allclose(cols["err_x"], run.tool_error[:, 0], rtol=1e-9, atol=1e-20)
    five = simulate(ClosedChain.example("five-bar"), *_case("five-bar")[1:], None, None, STEP, 0.02)
    assert five.task_axes == ("x", "z") and five.rms_rad() is None
    assert len(SimulationResult.read_csv(five.save_csv(tmp_path / "five.csv"))) == 1 + 9 + 8


def test_the_itd_through_the_generic_control_model():
    """The ITD II's feed-forward by the generic path (numerical IK + closed-loop ID of its
    chain, ``"pinocchio"``) equals its own Pinocchio path (closed-form IK + the same ID) to
    1e-9 relative, and its references equal the closed form's."""
    from itd_pin.robots.itd2.robot import Robot

    robot = Robot.itd2()
    base = motion.sine("x", 2e-3, 3.0)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    times = np.linspace(0.0, 0.2, 8)
    tools = BodyState.stack([tool.state(t) for t in times])
    bases = BodyState.stack([base.state(t) for t in times])
    plans = {
        ff: Controller(robot, ControllerConfig(feedforward=ff)).plan(tools, bases)
        for ff in ("pinocchio", "pinocchio_distributed")
    }
    a, b = plans["pinocchio"], plans["pinocchio_distributed"]
    scale = np.abs(b.feedforward).max()
    np.testing.assert_allclose(a.feedforward, b.feedforward, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(a.q_d, b.q_d, rtol=0, atol=1e-12)


def test_the_default_config_gives_each_robot_its_own_feedforward(robot):
    """``ControllerConfig()`` works for any robot: its feed-forward is the robot's default."""
    five = ClosedChain.example("five-bar")
    assert Controller(five, ControllerConfig(omega=40.0)).config.feedforward == "pinocchio"
    assert Controller(robot, ControllerConfig(omega=40.0)).config.feedforward == "closed_form"
    res = simulate(five, None, motion.StaticPose(five.workspace.home), ControllerConfig(),
                   None, STEP, 0.01)  # fmt: skip
    assert res.settings["feedforward"] == "pinocchio"


def test_chain_plant_and_controller_refuse_what_they_cannot_do():
    five = ClosedChain.example("five-bar")
    plant = Plant(five, PlantConfig(step=1e-3))  # compiled requested: a fixed root runs in Python
    assert plant.backend == "python" and plant.idx is None and plant.robot is five
    with pytest.raises(InvalidInputError, match="viscous"):
        Plant(five, PlantConfig(friction=Friction(viscous=[1.0, 2.0, 3.0])))
    sized = Plant(five, PlantConfig(friction=Friction(), method="dop853"))  # 1 ms: adaptive
    assert sized.friction.viscous.tolist() == [2.0, 2.0]
    with pytest.raises(InvalidInputError, match="params"):
        Plant(five, PlantConfig(chain_options={"params": object()}))
    with pytest.raises(InvalidInputError, match="chain_options"):
        Plant(five, PlantConfig(chain_options={"strut_model": "lumped"}))
    with pytest.raises(InvalidInputError, match="robot"):
        simulate("five-bar", None, motion.StaticPose(), duration=0.01)
    with pytest.raises(InvalidInputError, match="feedforward"):
        Controller(five, ControllerConfig(feedforward="closed_form"))
    with pytest.raises(InvalidInputError, match="position"):
        ActuatorLimits(force=[1.0], velocity=[1.0], position=[[1.0, -1.0]])
    far = five.workspace.home.copy()
    far[0, 3] += 1.0  # a metre away: out of reach
    with pytest.raises(InvalidInputError, match="tool path leaves"):
        simulate(five, None, motion.StaticPose(far), None, None, STEP, 0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(five, None, motion.StaticPose(five.workspace.home), None, None, STEP, 0.01)


def test_anything_that_provides_a_chain_runs_the_same_loop():
    """The documented protocol: an object with ``closed_chain(config)`` (and no control
    model of its own) runs exactly as its chain does, bit for bit."""

    class Hexapod:
        def __init__(self):
            self.chain = ClosedChain.example("gough-stewart")

        def closed_chain(self, config):
            return self.chain

    robot = Hexapod()
    _, base, tool = _case("gough-stewart")
    a = simulate(robot, base, tool, None, IDEAL, STEP, 0.02)
    b = simulate(robot.chain, base, tool, None, IDEAL, STEP, 0.02)
    np.testing.assert_array_equal(a.tool_error, b.tool_error)
    np.testing.assert_array_equal(a.force, b.force)
    assert a.settings == b.settings
