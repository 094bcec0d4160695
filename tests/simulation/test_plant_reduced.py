"""The plant's reduced formulation (``PlantConfig(formulation="reduced")``, Maggi's form on
the closures' null space) against the oracle, Pinocchio's ``constraintDynamics``.

Asserted: the acceleration at seeded moving states (base twist, tool twist, forces and the
root's prescribed acceleration all non-zero) equal to the oracle's to 1e-10 relative to the
largest acceleration, on both backends; the tool's path over a shaken second within
1e-10 m of the oracle plant's; the compiled form equal to the Python one to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import BodyState, InvalidInputError
from itd_pin.compiled import CompiledPlantCore
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import BaseSensor, Sensors
from itd_pin.motion import MultiSine, StaticPose
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import Plant, PlantConfig
from tests.conftest import random_rigid


def _shaking(rng, center=None):
    """A base shaken on six axes (3-12 Hz, 3-6 mm, 2-5°) about ``center`` (default: a random
    tilted pose)."""
    return MultiSine(
        amplitudes=np.array([6e-3, 3e-3, 4.5e-3, 0.06, 0.09, 0.045]),
        frequencies=np.array([6.0, 10.0, 4.0, 8.0, 3.0, 12.0]),
        phases=rng.uniform(0, 2 * np.pi, 6),
        center=random_rigid(rng, translation=0.2, angle=0.5) if center is None else center,
    )


def _states(robot, n, seed=5):
    """n seeded states on the closures: the shaken base at random instants, the tool moving
    with a random twist; with random forces and the base's spatial acceleration there."""
    rng = np.random.default_rng(seed)
    motion = _shaking(rng)
    plant = Plant(robot)
    out = []
    for t in rng.uniform(0.0, 1.0, n):
        base = motion.state(t)
        twist = np.r_[rng.normal(scale=0.05, size=3), rng.normal(scale=0.5, size=3)]
        tool = BodyState(base.pose @ robot.params.tool_home_in_base, twist, np.zeros(6))
        q, v = plant.initial_state(tool, base)
        acc = plant.base_grid(motion, np.array([t]))[2][0]
        out.append((q, v, rng.normal(scale=5.0, size=6), acc))
    return out


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_reduced_acceleration_equals_constraint_dynamics(robot, backend):
    """At 8 moving states: |a_reduced - a_oracle| <= 1e-10 max(1, |a_oracle|_inf); the root's
    acceleration is the prescribed one in both."""
    oracle = Plant(robot, PlantConfig(backend=backend))
    reduced = Plant(robot, PlantConfig(backend=backend, formulation="reduced"))
    if backend == "compiled":
        assert reduced.compiled.chain._core.formulation == 1  # the core runs the reduced form
    worst = 0.0
    for q, v, f, acc in _states(robot, 8):
        if backend == "python":
            a_ref = oracle.acceleration(q, v, f, pin.Motion(acc))
            a = reduced.acceleration(q, v, f, pin.Motion(acc))
        else:
            a_ref = oracle.compiled.chain._core.acceleration(q, v, f, acc)
            a = reduced.compiled.chain._core.acceleration(q, v, f, acc)
        scale = max(1.0, np.abs(a_ref).max())
        worst = max(worst, np.abs(a - a_ref).max() / scale)
        root = oracle.chain.root_v
        np.testing.assert_allclose(a[root], acc, rtol=0, atol=1e-10 * scale)
    assert worst <= 1e-10, worst


def test_compiled_reduced_equals_python_reduced(robot):
    """The compiled reduced acceleration equals the Python reference's to 1e-12 relative."""
    py = Plant(robot, PlantConfig(backend="python", formulation="reduced"))
    cc = Plant(robot, PlantConfig(formulation="reduced"))
    assert cc.compiled.chain._core.formulation == 1
    for q, v, f, acc in _states(robot, 4, seed=11):
        a_py = py.acceleration(q, v, f, pin.Motion(acc))
        a_cc = cc.compiled.chain._core.acceleration(q, v, f, acc)
        np.testing.assert_allclose(a_cc, a_py, rtol=0, atol=1e-12 * max(1.0, np.abs(a_py).max()))


def test_reduced_tool_path_over_a_shaken_second(robot):
    """simulate()'s closed loop (PD + feed-forward, RK4 at 1 ms) over a second of a base
    shaken on six axes: the reduced plant's tool path stays within 1e-10 m of the oracle
    plant's, the sliders too, and its closure gap within the projection's tolerance."""
    motion = _shaking(np.random.default_rng(3), center=np.eye(4))
    tool = StaticPose(robot.params.tool_home_in_base)
    runs = {}
    for formulation in ("constraint_dynamics", "reduced"):
        config = PlantConfig(formulation=formulation)
        runs[formulation] = simulate(
            robot, motion, tool, ControllerConfig(), Sensors(BaseSensor(1e-3)), config, 1.0
        )
    ref, red = runs["constraint_dynamics"], runs["reduced"]
    # another path ran: the two agree to rounding, not bit for bit
    assert not np.array_equal(red.actuator_q, ref.actuator_q)
    assert red.time[-1] == pytest.approx(1.0) and ref.time.shape == red.time.shape
    assert np.ptp(ref.actuator_q, axis=0).max() > 1e-3  # the sliders move: the base is shaken
    gap = np.abs(red.tool_in_world[:, :3, 3] - ref.tool_in_world[:, :3, 3]).max()
    assert gap <= 1e-10, gap
    assert np.abs(red.actuator_q - ref.actuator_q).max() <= 1e-10
    assert red.closure_residual.max() <= 1e-12


def test_an_unknown_formulation_is_refused(robot):
    with pytest.raises(InvalidInputError, match="formulation"):
        PlantConfig(formulation="kane")
    plant = Plant(robot)
    with pytest.raises(InvalidInputError, match="formulation"):
        CompiledPlantCore(
            plant.model,
            plant.clm.constraint_models,
            root_joint=plant.chain.root_joint_id,
            actuated_v=plant.chain.actuated_v,
            step=1e-3,
            formulation="maggi",
        )


def test_the_cli_runs_the_reduced_formulation(monkeypatch, capsys):
    """``itd-pin simulate --formulation reduced`` builds its plant with it and prints the
    default's summary to every printed digit; an unknown value is refused (exit 2)."""
    from itd_pin.cli import main as cli_main
    from itd_pin.compiled import plant as compiled_plant

    built = []
    init = compiled_plant.CompiledPlantCore.__init__

    def spy(self, *args, **kwargs):
        init(self, *args, **kwargs)
        built.append(self.formulation)

    monkeypatch.setattr(compiled_plant.CompiledPlantCore, "__init__", spy)
    printed = {}
    for formulation in ("constraint_dynamics", "reduced"):
        built.clear()
        cli_main(["simulate", "--duration", "0.2", "--formulation", formulation])
        printed[formulation] = capsys.readouterr().out
        assert built and set(built) == {formulation}
    assert printed["reduced"] == printed["constraint_dynamics"]
    assert cli_main(["simulate", "--formulation", "kane"]) == 2
    assert "--formulation" in capsys.readouterr().err
