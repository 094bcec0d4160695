"""The stepping engine's block checks against a check after every sample.

The engine (``itd_pin.simulation.engine.Stepper``) writes the plant's steps into arrays
allocated once per run and checks the states (the ITD II's strut assembly mode, the
stroke) in blocks of samples; a block of one sample (``engine.BLOCK_CHECKS = False``, the
stepwise reference) checks every sample as it ends. On the same compiled plant and base
grid both must give the same run bit for bit, and the same error, at the same time, when
a check or a step fails; the native loop (a block in one compiled call) the same run to
rounding.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.sensors import ActuatorSensor, BaseSensor, Sensors
from itd_pin.exceptions import InvalidInputError, SingularityError, StrokeLimitError
from itd_pin.simulation import engine, loop
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import IntegrationError, PlantConfig

FIELDS = (
    "time",
    "tool_in_world",
    "base_in_world",
    "tool_error",
    "actuator_q",
    "actuator_qd",
    "force",
    "force_pd",
    "closure_residual",
    "q",
)


MODES = {  # engine.BLOCK_CHECKS, loop._NATIVE_LOOP
    "native": (True, True),  # blocks of samples in one compiled call each
    "compiled": (True, False),  # sample by sample from Python on the compiled plant
    "stepwise": (False, False),  # the reference: the checks after every sample
}


def runs(monkeypatch, *args, **kwargs):
    """The run (or its error) in each of the loop's modes."""
    out = {}
    for mode, (compiled, native) in MODES.items():
        monkeypatch.setattr(engine, "BLOCK_CHECKS", compiled)
        monkeypatch.setattr(loop, "_NATIVE_LOOP", native)
        try:
            out[mode] = simulate(*args, **kwargs)
        except Exception as exc:  # compared below
            out[mode] = exc
    return out


def assert_same_run(a, b):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and np.array_equal(x, y), name
    assert a.metrics() == b.metrics()
    assert a.settings == b.settings


def assert_close_run(a, b):
    """Equal to rounding: the PD's sums in another order (1e-16), through the closed loop."""
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        # the projection's residual (<= 1e-12 m) is rounding itself, and the tool error is a
        # difference of poses (rounding ~1e-17 m of a 0.2 m pose): both compared absolutely
        absolute = name in ("closure_residual", "tool_error")
        tol = 1e-15 if absolute else 1e-12 * np.abs(y).max()
        assert x.shape == y.shape and np.abs(x - y).max() <= tol, name
    ma, mb = a.metrics(), b.metrics()
    assert ma.keys() == mb.keys()
    assert a.rms_m() == pytest.approx(b.rms_m(), rel=1e-9)
    assert a.max_m() == pytest.approx(b.max_m(), rel=1e-9)
    assert a.settings == b.settings


def assert_same_error(a, b, kind):
    assert isinstance(a, kind) and isinstance(b, kind), (a, b)
    assert type(a) is type(b) and str(a) == str(b)


def tool_at_home(robot):
    return motion.StaticPose(robot.params.tool_home_in_base)


def _case(robot, name: str):
    """``(plant, controller, sensors, saturate)`` of a comparison run."""
    if name == "cli_defaults":  # 1 ms plant step, closed-form feed-forward, 1 ms delay
        return PlantConfig(step=1e-3), ControllerConfig(), Sensors(BaseSensor(1e-3)), False
    if name == "substeps_saturated":  # 4 plant steps per sample, 3.5 N motors, lumped
        weak = dataclasses.replace(robot.params, actuator_force_limit=3.5)
        plant = PlantConfig(chain_options={"strut_model": "lumped", "params": weak}, step=2.5e-4)
        ctrl = ControllerConfig(feedforward="none", omega=40.0)
        return plant, ctrl, Sensors(BaseSensor.paper(1e-3)), True
    # noisy quantised encoders: sample by sample from Python ("native" falls back)
    encoders = ActuatorSensor(1e-6, 1e-4, 1e-7, 0.0)
    return PlantConfig(step=1e-3), ControllerConfig(), Sensors(BaseSensor(1e-3), encoders), False


@pytest.mark.filterwarnings("ignore::itd_pin.exceptions.ActuatorLimitWarning")
@pytest.mark.parametrize("case", ["cli_defaults", "substeps_saturated", "noisy_encoders"])
def test_compiled_loops_are_the_stepwise_loop(robot, monkeypatch, case):
    """Sample by sample on the compiled plant: bit for bit the stepwise loop; in blocks
    of compiled calls: equal to rounding."""
    plant, ctrl, sensors, saturate = _case(robot, case)
    base = motion.sine("x", 1e-3, 12.0)
    out = runs(
        monkeypatch, robot, base, tool_at_home(robot), ctrl, sensors, plant, 0.12,
        seed=3, saturate=saturate,
    )  # fmt: skip
    assert_same_run(out["compiled"], out["stepwise"])
    assert_close_run(out["native"], out["stepwise"])
    assert out["native"].force.shape[0] == 121
    if saturate:  # the clip was exercised
        assert 0.1 < out["native"].saturated_fraction() < 0.9


@pytest.mark.parametrize("every", [engine.CHECK_EVERY, 37])
def test_a_singularity_is_reported_at_the_same_state(robot, monkeypatch, every):
    """Ω = 5 1/s lets a 20 mm, 1 Hz disturbance push a strut across its guide (as in
    test_loop): the block check raises the stepwise loop's error, time and strut (the
    state in the middle of a block of the default size, and after many small blocks)."""
    monkeypatch.setattr(engine, "CHECK_EVERY", every)
    ctrl = ControllerConfig(feedforward="none", omega=5.0)
    plant = PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3)
    out = runs(
        monkeypatch, robot, motion.sine("x", 20e-3, 1.0), tool_at_home(robot), ctrl,
        Sensors(BaseSensor(0.0)), plant, 2.0,
    )  # fmt: skip
    for mode in ("native", "compiled"):
        assert_same_error(out[mode], out["stepwise"], SingularityError)
    assert "t = 0.817000 s: strut 5 reached its singularity" in str(out["native"])


def test_a_stroke_end_is_reported_at_the_same_sample(robot, monkeypatch):
    """A plant whose sliders have 0.2 mm of stroke (the controller's have their own):
    the pure PD lets the 1 mm disturbance push one past it."""
    p = robot.params
    short = dataclasses.replace(p, stroke_min=np.full(6, -2e-4), stroke_max=np.full(6, 2e-4))
    plant = PlantConfig(chain_options={"strut_model": "lumped", "params": short}, step=1e-3)
    ctrl = ControllerConfig(feedforward="none")
    out = runs(
        monkeypatch, robot, motion.sine("x", 1e-3, 12.0), tool_at_home(robot), ctrl,
        Sensors(BaseSensor(0.0)), plant, 0.3,
    )  # fmt: skip
    for mode in ("native", "compiled"):
        assert_same_error(out[mode], out["stepwise"], StrokeLimitError)
    assert "at t = 0.0070 s in closed loop" in str(out["native"])


def test_a_failed_step_is_reported_at_the_same_time(robot, monkeypatch):
    """A drift limit no step meets: the compiled loop checks the states before it, then
    raises the stepwise loop's IntegrationError (same time, same message)."""
    plant = PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3, max_drift=1e-13)
    out = runs(
        monkeypatch, robot, motion.sine("x", 1e-3, 12.0), tool_at_home(robot),
        ControllerConfig(), Sensors(BaseSensor(0.0)), plant, 0.1,
    )  # fmt: skip
    for mode in ("native", "compiled"):
        assert_same_error(out[mode], out["stepwise"], IntegrationError)


def test_translational_sines_skip_only_scipys_zero_rotations():
    """``MultiSine.states`` without rotation takes scipy's matrix for zero angles once:
    the same matrices, zero signs included, as converting every sample's zero angles."""
    from scipy.spatial.transform import Rotation

    from itd_pin.motion._euler import _zero_euler

    batch = Rotation.from_euler("ZYX", np.zeros((500, 3))).as_matrix()
    once = np.broadcast_to(_zero_euler(), batch.shape)
    assert np.array_equal(batch, once) and np.array_equal(np.signbit(batch), np.signbit(once))
    # and a rotating sine still rotates
    rz = motion.sine("rz", 0.01, 5.0).states(np.array([0.0, 0.05]))
    assert not np.allclose(rz.pose[1, :3, :3], np.eye(3))


def test_cli_integrator_flag(tmp_path, capsys):
    """``simulate --integrator rk3`` runs the RK3 plant (recorded in the settings); an
    unknown integrator is refused on the command line."""
    import json

    from itd_pin.cli import main

    out = tmp_path / "run.json"
    assert main(["simulate", "--duration", "0.05", "--integrator", "rk3", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["settings"]["plant_method"] == "rk3"
    capsys.readouterr()
    assert main(["simulate", "--duration", "0.05", "--integrator", "rk5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error:") and "--integrator" in err and "rk3" in err


# ------------------------------------------------- Plant.simulate on the compiled plant
def plant_runs(monkeypatch, plant, *args, **kwargs):
    """``Plant.simulate`` (or its error) checked in blocks of steps and after every step."""
    out = {}
    for mode in (True, False):
        monkeypatch.setattr(engine, "BLOCK_CHECKS", mode)
        try:
            out[mode] = plant.simulate(*args, **kwargs)
        except Exception as exc:  # compared below
            out[mode] = exc
    return out[True], out[False]


def assert_same_plant_result(a, b):
    for name in ("time", "q", "v", "actuator_q", "actuator_v", "tool_in_world", "forces"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and np.array_equal(x, y), name
    assert np.array_equal(a.closure_residual, b.closure_residual)
    assert (a.status, a.message) == (b.status, b.message)


@pytest.mark.parametrize("every", [1, 7])
def test_plant_simulate_on_the_grid_is_the_step_loop(robot, monkeypatch, every):
    """A force callback of time and state, a shaking base: the same records bit for bit."""
    from itd_pin import BodyState
    from itd_pin.simulation.plant import Plant

    plant = Plant(robot, PlantConfig(step=1e-3))
    base = motion.sine("y", 1e-3, 9.0)
    q0, v0 = plant.initial_state(BodyState.at_rest(robot.params.tool_home_in_base), base.state(0))
    idx = robot.indices

    def forces(t, q, v):
        return np.sin(40.0 * t) - 50.0 * v[idx.slider_v]

    a, b = plant_runs(monkeypatch, plant, base, forces, 0.25, q0, v0, record_every=every)
    assert_same_plant_result(a, b)
    assert a.ok and a.time[-1] == pytest.approx(0.25)


def test_plant_simulate_on_the_grid_stops_where_the_step_loop_does(robot, monkeypatch):
    """Forces past the stroke (test_plant's push, 3 N; the block of CHECK_EVERY steps
    overshoots it) and a drift limit no step meets: the same error, the same records up to it."""
    from itd_pin import BodyState
    from itd_pin.simulation.plant import Plant

    base = motion.StaticPose()
    rest = BodyState.at_rest(robot.params.tool_home_in_base)
    plant = Plant(robot, PlantConfig(step=1e-3))
    q0, v0 = plant.initial_state(rest, base.state(0))
    push = np.full(6, 3.0)  # reaches the stroke end inside a block of steps
    a, b = plant_runs(monkeypatch, plant, base, push, 1.0, q0, v0, on_error="stop", record_every=3)
    assert a.status == "StrokeLimitError" and 0.2 < a.time[-1] < 1.0
    assert_same_plant_result(a, b)
    a, b = plant_runs(monkeypatch, plant, base, push, 1.0, q0, v0)
    assert_same_error(a, b, StrokeLimitError)
    tight = Plant(robot, PlantConfig(step=1e-3, max_drift=1e-15))
    tool = BodyState(robot.params.tool_home_in_base, np.r_[0.05, 0, 0, 0, 0, 1.0], np.zeros(6))
    q0, v0 = tight.initial_state(tool, base.state(0))
    a, b = plant_runs(monkeypatch, tight, base, np.zeros(6), 0.01, q0, v0)
    assert_same_error(a, b, IntegrationError)
    a, b = plant_runs(monkeypatch, tight, base, np.zeros(6), 0.01, q0, v0, on_error="stop")
    assert_same_plant_result(a, b)
    # a non-finite force from the callback: the callback's error, not the step's
    a, b = plant_runs(
        monkeypatch, plant, base, lambda t, q, v: push * (np.nan if t > 0.01 else 1.0), 0.1, q0, v0
    )
    assert type(a) is type(b) and str(a) == str(b) and "forces" in str(a)


def test_the_mass_matrix_conditioning_check_is_the_svd_check():
    """``_check_conditioning(J, J⁻¹)`` (the SVD only where the Frobenius bound exceeds
    1e10) refuses the same first sample, with the same number, as the SVD of every sample;
    one conditioned just inside the bound (cond 8e9, Frobenius bound above 1e10) passes."""
    from itd_pin.robots.itd2.dynamics import MAX_JACOBIAN_CONDITION, _check_conditioning

    rng = np.random.default_rng(2)
    u, _ = np.linalg.qr(rng.normal(size=(40, 6, 6)))
    w, _ = np.linalg.qr(rng.normal(size=(40, 6, 6)))
    s = np.tile(np.linspace(1.0, 2.0, 6), (40, 1))
    s[7, -1] = 2.0 / 8e9  # cond 8e9: inside, though |J|_F |J^-1|_F > 1e10
    jac = u @ (s[..., None] * w)
    assert np.linalg.norm(jac[7]) * np.linalg.norm(np.linalg.inv(jac[7])) > MAX_JACOBIAN_CONDITION
    _check_conditioning(jac, np.linalg.inv(jac))
    _check_conditioning(jac)
    for k in (31, 12):  # two samples beyond: the first is named
        s[k, -1] = 2.0 / 3e10
    jac = u @ (s[..., None] * w)
    errors = []
    for jinv in (None, np.linalg.inv(jac)):
        with pytest.raises(SingularityError) as err:
            _check_conditioning(jac, jinv)
        errors.append(str(err.value))
    assert errors[0] == errors[1] and "sample 12" in errors[0]


def test_core_md_quotes_the_committed_simulate_figures():
    """docs/CORE.md's two ``simulate()`` goal rows are what ``bench_core.py --doc-rows``
    prints from the committed ``benchmarks/results/bench_core.json``."""
    import importlib.util
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("bench_core", root / "benchmarks/bench_core.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    res = json.loads((root / "benchmarks/results/bench_core.json").read_text())
    doc = (root / "docs/CORE.md").read_text()
    for row in bench.simulate_doc_rows(res):
        assert row in doc, row


def test_compiled_loops_on_a_generic_chain(monkeypatch):
    """The hand-held Gough–Stewart example (Pinocchio feed-forward, generic chain, no
    robot-specific checks): the three modes agree as on the ITD II."""
    from itd_pin.model.chain import ClosedChain

    chain = ClosedChain.example("gough-stewart")
    assert chain.root == "free"
    tool = motion.StaticPose(chain.workspace.home)
    out = runs(
        monkeypatch, chain, motion.sine("x", 1e-3, 5.0), tool, ControllerConfig(),
        Sensors(BaseSensor(1e-3)), PlantConfig(step=1e-3), 0.08,
    )  # fmt: skip
    assert_same_run(out["compiled"], out["stepwise"])
    assert_close_run(out["native"], out["stepwise"])


def test_batched_log3_is_pinocchios_bit_for_bit():
    """The tool error's rotation vectors in one compiled call against ``pin.log3`` matrix by
    matrix: small, large and nearly half-turn rotations, the identity and a half turn."""
    import pinocchio as pin

    from itd_pin.compiled import log3_batch

    rng = np.random.default_rng(8)
    scales = np.repeat([1e-9, 1e-3, 1.0, 3.14], 400)
    rot = [pin.exp3(rng.normal(size=3) * s) for s in scales]
    rot += [np.eye(3), np.diag([1.0, -1.0, -1.0])]
    ref = np.array([pin.log3(r) for r in rot])
    assert np.array_equal(log3_batch(np.array(rot)), ref)
    assert np.abs(ref).max() > 3.0  # the near-pi branch was exercised
    with pytest.raises(InvalidInputError, match="rotations"):
        log3_batch(np.eye(4)[None])


def test_a_failed_step_after_an_unchecked_stroke_end_reports_the_stroke_end(robot, monkeypatch):
    """300 N on every slider: a stroke end at 11 ms, then (the block of 100 steps not yet
    checked) a step drifts off the closures at ~58 ms. The engine checks the states before
    a failed step first: the stroke end is reported, as a check after every step does."""
    from itd_pin.simulation.plant import Plant

    base = motion.sine("x", 1e-3, 12.0)
    plant = Plant(robot, PlantConfig(step=1e-3))
    q0, v0 = plant.initial_state(tool_at_home(robot).state(0.0), base.state(0.0))
    a, b = plant_runs(monkeypatch, plant, base, np.full(6, 300.0), 0.3, q0, v0, on_error="stop")
    assert a.status == "StrokeLimitError" and "t = 0.011000 s" in a.message
    assert_same_plant_result(a, b)


def test_both_plants_read_the_grid_only_the_compiled_offers_its_closed_loop(robot):
    """The loop asks the plant: either backend's steps read the half-step grid; only the
    compiled plant offers its block call (the Python plant steps sample by sample)."""
    from itd_pin.model.chain import ClosedChain
    from itd_pin.simulation.engine import Stepper
    from itd_pin.simulation.plant import Plant

    for backend, offers in (("compiled", True), ("python", False)):
        pl = Plant(robot, PlantConfig(step=1e-3, backend=backend))
        times = pl.grid_times(4)
        assert np.array_equal(times, 5e-4 * np.arange(9))
        grid = pl.base_grid(motion.StaticPose(), times)
        run = Stepper(pl, 2, 2, 2e-3, 1, str, motion.StaticPose(), grid)
        na = pl.n_actuated
        kp, zeros = np.ones(na), np.zeros((3, na))
        plan = SimpleNamespace(
            q_d=zeros, qd_d=zeros, feedforward=zeros, mass_matrix=np.zeros((3, na, na))
        )
        block = pl.closed_loop_block(run, plan, (kp, kp), None, np.empty((3, na)))
        assert (block is not None) is offers
    five = Plant(ClosedChain.example("five-bar"), PlantConfig(step=1e-3))
    assert five.grid_times(4) is None  # a fixed root: no hand, no grid
