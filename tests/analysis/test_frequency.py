"""Linearised frequency response: Pinocchio's derivatives against finite differences of the
plant, the linear prediction against the nonlinear closed-loop simulation, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import InvalidInputError
from itd_pin.analysis import (
    UnstableLoopError,
    equilibrium,
    frequency_response,
    frequency_responses,
    linearise_plant,
)
from itd_pin.analysis.verification import compare
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.simulation.plant import Friction, Plant, PlantConfig
from tests.analysis._finite_differences import check_plant_linearisation


@pytest.fixture(scope="module")
def tilted(robot):
    """A pose off home, a tilted base, friction in the plant and perturbed true parameters."""
    pose = robot.params.tool_home_in_base.copy()
    pose[:3, 3] += [0.008, -0.005, 0.01]
    pose[:3, :3] = pose[:3, :3] @ pin.rpy.rpyToMatrix(0.02, -0.01, 0.03)
    base = np.eye(4)
    base[:3, :3] = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
    base[:3, 3] = [0.1, 0.2, 0.3]
    params = robot.params.perturbed(mass_rel=0.05, seed=3)
    plant = Plant(robot, PlantConfig(friction=Friction(), chain_options={"params": params}))
    ctrl = Controller(robot, ControllerConfig(feedforward="closed_form"))
    tool_in_world = base @ pose
    q = equilibrium(plant, ctrl, tool_in_world, base)
    return plant, q, linearise_plant(plant, q)


def test_plant_linearisation_matches_finite_differences_of_the_plant(tilted):
    plant, q, lin = tilted
    check_plant_linearisation(plant, q, lin)


@pytest.mark.parametrize(
    "axis, frequency, ff, delay",
    [
        ("x", 0.7, "none", 1e-3),
        ("y", 5.0, "closed_form", 0.0),
        ("rx", 9.0, "closed_form", 1e-3),  # the paper uses 1 Hz and 12 Hz only
        ("y", 30.0, "none", 0.0),
    ],
)
@pytest.mark.slow
def test_linear_prediction_matches_the_simulation_within_0_02_db(robot, axis, frequency, ff, delay):
    case = compare(robot, axis, frequency, ff, delay)
    # the issue asks for 0.5 dB; the model reaches ~1e-3 dB (benchmarks/verify_frequency.py), and
    # 0.5 dB would pass a model that forgot the hold's half-sample lag (~0.2-0.4 dB here)
    assert abs(case["difference_db"]) < 0.02, case


def test_shared_and_single_calls_agree(robot):
    home = robot.params.tool_home_in_base
    cfgs = [ControllerConfig(feedforward="none"), ControllerConfig(feedforward="closed_form")]
    f = [1.0, 10.0]
    both = frequency_responses(robot, home, cfgs, f)
    for cfg, fr in zip(cfgs, both, strict=True):
        single = frequency_response(robot, home, cfg, f)
        np.testing.assert_array_equal(single.tool, fr.tool)


def test_unsorted_frequencies_read_each_response_at_its_own_frequency(robot):
    """``frequencies_hz`` in any order: each row of the response is its own frequency's, the
    sorted call's rows permuted (python-control's response sorts the frequencies it is
    given; the loop's response is read in the order given, so the disturbance and reference
    paths, computed in that order, meet the loop's at the same frequency)."""
    home = robot.params.tool_home_in_base
    cfg = ControllerConfig(feedforward="closed_form")
    f = np.array([12.0, 1.0, 40.0, 6.0])
    order = np.argsort(f)
    mixed = frequency_response(robot, home, cfg, f)
    ordered = frequency_response(robot, home, cfg, f[order])
    np.testing.assert_array_equal(mixed.frequency_hz, f)
    np.testing.assert_array_equal(mixed.tool[order], ordered.tool)


@pytest.mark.parametrize("bad", [[0.0], [-1.0], [np.nan], [500.0], [1e3], []])
def test_bad_frequencies_are_refused(robot, bad):
    with pytest.raises(InvalidInputError) as err:
        frequency_response(robot, robot.params.tool_home_in_base, None, bad)
    assert err.value.argument == "frequencies_hz"


def test_pose_outside_the_workspace_is_refused(robot):
    pose = robot.params.tool_home_in_base.copy()
    pose[0, 3] += 1.5 * robot.params.workspace_translation[0]
    with pytest.raises(InvalidInputError, match="outside the workspace") as err:
        frequency_response(robot, pose, None, [1.0])
    assert err.value.argument == "tool_in_base"


def test_an_unstable_loop_is_refused_with_its_poles_and_the_stable_gain_range(robot):
    home = robot.params.tool_home_in_base
    with pytest.raises(UnstableLoopError) as err:
        frequency_response(robot, home, ControllerConfig(omega=990.0), [1.0])  # Ω·T < 1
    exc = err.value
    assert exc.argument == "omega" and np.all(np.abs(exc.poles) >= 1.0)
    lo, hi = exc.stable_omega
    assert lo < 60.0 < hi < 990.0
    with pytest.raises(UnstableLoopError):  # too soft to hold the mechanism against gravity
        frequency_response(robot, home, ControllerConfig(omega=0.9 * lo), [1.0])
    frequency_response(robot, home, ControllerConfig(omega=0.99 * hi), [1.0])
    with pytest.raises(UnstableLoopError):
        frequency_response(robot, home, ControllerConfig(omega=1.01 * hi), [1.0])


@pytest.mark.slow
def test_bode_cli_writes_the_issue_schema_and_agrees_with_the_library(robot, tmp_path):
    import json

    from itd_pin.cli import main

    out, png = tmp_path / "bode.json", tmp_path / "bode.png"
    argv = ["bode", "--axes", "x,rx", "--ff", "none,closed_form", "--n", "12"]
    assert (
        main([*argv, "--fmin", "0.5", "--fmax", "30", "--json", str(out), "--plot", str(png)]) == 0
    )
    data = json.loads(out.read_text())
    assert set(data) >= {"frequency_hz", "curves", "tremor_band"}
    assert len(data["frequency_hz"]) == 12 and len(data["curves"]) == 4
    curve = data["curves"][0]
    assert set(curve) == {"axis", "controller", "delay_s", "point", "transfer", "phase_deg"}
    band = data["tremor_band"]
    assert (band["f_lo_hz"], band["f_hi_hz"]) == (8.0, 12.0)
    fr = frequency_response(
        robot, robot.params.tool_home_in_base, ControllerConfig(feedforward="none"),
        data["frequency_hz"],
    )  # fmt: skip
    np.testing.assert_allclose(curve["transfer"], fr.transfer(curve["axis"]), rtol=1e-12)
    assert png.stat().st_size > 10_000
    # the band's worst case is the maximum over the band (12 Hz for this low-pass-like curve)
    worst = band["worst_transfer"]["none"]["x"]
    assert (
        worst["transfer"] >= fr.transfer("x")[np.argmin(abs(np.array(data["frequency_hz"]) - 10))]
    )


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--fmax", "600"], "--fmax"),
        (["--fmin", "0"], "--fmin"),
        (["--fmin", "nan"], "--fmin"),
        (["--axes", "x,q"], "--axes"),
        (["--ff", "magic"], "--ff"),
        (["--delay=-0.001"], "--delay"),
        (["--plot", "{tmp}/out.xyz"], "--plot"),
        (["--omega", "990", "--n", "2"], "unstable"),
    ],
)
def test_bode_cli_refuses_bad_flags_with_exit_2(argv, flag, capsys, tmp_path):
    from itd_pin.cli import main

    assert main(["bode", *[a.replace("{tmp}", str(tmp_path)) for a in argv]]) == 2
    err = capsys.readouterr().err
    assert err.startswith("itd-pin: error:") and flag in err and "Traceback" not in err


@pytest.mark.slow
def test_workspace_map_centre_equals_the_home_band_worst_and_delay_hurts_the_feedforward(robot):
    from itd_pin.experiments import frequency as study

    axes = ["x", "rz"]
    wmap = study.workspace_map(
        robot, n=3, axes=axes, feedforwards=["closed_form"], heights=[0.0], band_points=41
    )
    home = study.bode(robot, [1.0], axes=axes, feedforwards=["closed_form"])
    worst_home = max(
        w["transfer"] for w in home["tremor_band"]["worst_transfer"]["closed_form"].values()
    )
    centre = wmap["maps"][0]["worst_transfer"][0][1][1]
    assert centre == pytest.approx(worst_home, rel=1e-12)
    ds = study.delay_study(robot, delays=[0.0, 1e-3, 2e-3], axes=axes)
    pd, ff = ds["curves"]
    assert np.all(np.diff(ff["attenuation_db"]) < 0)  # the feed-forward loses with every ms
    assert ff["attenuation_db"][0] > pd["attenuation_db"][0] + 10.0


@pytest.mark.parametrize(
    "timing, axis, frequency",
    [
        ({"feedforward_delay": 2e-3, "gravity_path": "reference"}, "x", 7.0),
        ({"hold": "compensated", "delay_compensation": 1e-3, "reference_delay": 1e-3}, "ry", 3.0),
    ],
)
def test_the_controllers_timing_paths_map_onto_the_linear_model(robot, timing, axis, frequency):
    from itd_pin.analysis.verification import SMALL_AMPLITUDE, simulated_transfer

    cfg = ControllerConfig(feedforward="closed_form", **timing)
    plant = PlantConfig(step=1e-3)
    home = robot.params.tool_home_in_base
    lin = frequency_response(robot, home, cfg, [frequency], delay=1e-3, plant=plant)
    sim = simulated_transfer(robot, axis, SMALL_AMPLITUDE[axis], frequency, cfg, 1e-3, plant)
    assert abs(20 * np.log10(lin.transfer(axis)[0] / sim)) < 0.05


VERIFY_BOUND_DB = 0.5
"""[dB] linear prediction against simulation at 0.1 mm / 0.1° (issue 15's bound,
benchmarks/verify_frequency.py's BOUND_DB)."""


def _live_grid() -> list[tuple[float, str, str, float]]:
    """Every (delay, controller, axis) of the committed grid once, the frequency cycling over
    the grid's (0.5 Hz left to the benchmark: 12 s a case here)."""
    freqs = (2.0, 5.0, 9.0, 12.0, 30.0)
    combos = [
        (d, ff, ax)
        for d in (0.0, 1e-3)
        for ff in ("none", "closed_form")
        for ax in ("x", "y", "rx")
    ]
    return [(d, ff, ax, freqs[k % len(freqs)]) for k, (d, ff, ax) in enumerate(combos)]


@pytest.mark.slow
def test_the_linear_model_holds_over_the_grid_live(robot):
    """The verification recomputed now (12 of the 72 cases: every delay, controller and
    axis): within the bound, and equal to the committed case, so a stale
    verify_frequency.json fails because the code disagrees with it."""
    import json
    from pathlib import Path

    from itd_pin.analysis.verification import compare

    root = Path(__file__).resolve().parents[2]
    verify = json.loads((root / "benchmarks/results/verify_frequency.json").read_text())
    committed = {
        (c["delay_s"], c["feedforward"], c["axis"], c["frequency_hz"]): c for c in verify["cases"]
    }
    for delay, ff, axis, freq in _live_grid():
        now = compare(robot, axis, freq, ff, delay)
        assert abs(now["difference_db"]) <= VERIFY_BOUND_DB, now
        was = committed[(delay, ff, axis, freq)]
        # the same deterministic runs: equal but for floating-point order (README: 1e-12)
        assert now["linear"] == pytest.approx(was["linear"], rel=1e-9), now
        assert now["simulated"] == pytest.approx(was["simulated"], rel=1e-9), now


def test_frequency_doc_quotes_the_committed_results_and_the_curve_reproduces(robot):
    import json
    from pathlib import Path

    from itd_pin.experiments import frequency as study

    root = Path(__file__).resolve().parents[2]
    doc = (root / "docs" / "FREQUENCY.md").read_text(encoding="utf-8")
    verify = json.loads((root / "benchmarks/results/verify_frequency.json").read_text())
    # the committed cases themselves within the bound (not the committed flag saying so);
    # test_the_linear_model_holds_over_the_grid_live recomputes them
    assert len(verify["cases"]) == 72 and verify["bound_db"] == VERIFY_BOUND_DB
    assert max(abs(c["difference_db"]) for c in verify["cases"]) <= VERIFY_BOUND_DB
    assert f"worst of the 72 cases: {verify['worst_difference_db']:.4f} dB" in doc
    for p in verify["paper_points"]:
        assert f"| {p['linear']:.4g} | {p['simulated_at_amplitude']:.4g} |" in doc, p
    bench = json.loads((root / "benchmarks/results/bench_frequency.json").read_text())
    assert f"median {bench['curve_s']['median']:.3f} s" in doc
    committed = json.loads((root / "docs/frequency/bode.json").read_text())
    worst = committed["tremor_band"]["worst_transfer"]
    now = study.bode(robot, [1.0])["tremor_band"]["worst_transfer"]
    for ff, per_axis in worst.items():
        for axis, w in per_axis.items():
            # the linearisation's central differences (POSE_STEP 1e-6) divide the
            # references' rounding (~1e-17 m) by the step: 1e-9 relative between two
            # rounding-level variants of the same closed forms; a model change moves it far more
            assert now[ff][axis]["transfer"] == pytest.approx(w["transfer"], rel=1e-7)
            assert f"{axis} {w['transfer']:.3g} ({w['db']:.1f} dB" in doc


def test_the_analysis_refuses_a_robot_without_its_protocol():
    """The analysis imports nothing of the robot layer: it takes a chain, or a robot that
    provides one (``closed_chain``), and names the protocol otherwise."""
    from itd_pin.analysis import frequency_response

    with pytest.raises(InvalidInputError, match=r"closed_chain\(config\).*LinearisableRobot"):
        frequency_response(object(), np.eye(4), None, [1.0])


def test_delay_study_checks_its_delays():
    """The library refuses an empty, negative or non-finite delay (the CLI's --delays only
    restates the argument); good ones come back as floats."""
    from itd_pin.exceptions import InvalidInputError
    from itd_pin.experiments.frequency import check_delays, delay_study

    assert check_delays(["0", 1e-3]) == [0.0, 1e-3]
    for bad in ([], [-1e-3], [float("nan")], ["x"]):
        with pytest.raises(InvalidInputError, match="delays"):
            check_delays(bad)
    with pytest.raises(InvalidInputError, match="delays >= 0"):
        delay_study(None, delays=[0.0, -1.0], axes=["x"], feedforwards=["none"])


def test_the_itd2s_hooks_name_its_drill_tip_and_its_strut_model(robot):
    """The drill tip and the ``plant_strut_model`` settings key are the ITD II's own (its
    hooks), not the analysis'."""
    from itd_pin.analysis import hooks, output_points

    plant = Plant(robot, PlantConfig(chain_options={"strut_model": "lumped"}))
    assert hooks.point_names(plant) == ("tool", "drill_tip")
    assert output_points(robot) == output_points(robot, plant) == ("tool", "drill_tip")
    assert hooks.points(plant)["drill_tip"] == robot.indices.drill_tip_frame
    assert hooks.settings(plant) == {"plant_strut_model": "lumped"}
    assert hooks.settings(Plant(robot))["plant_strut_model"] == "distributed"
