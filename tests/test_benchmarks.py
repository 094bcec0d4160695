"""The benchmarks' harness (benchmarks/_harness.py): every results JSON is written the same
way (its measurements, then the load, machine, versions and date), timings as median,
minimum and number of repeats, and every benchmark script goes through it."""

from __future__ import annotations

import ast
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = [
    *sorted((ROOT / "benchmarks").glob("bench_*.py")),
    ROOT / "benchmarks/verify_frequency.py",
]


@pytest.fixture(scope="module")
def harness():
    spec = importlib.util.spec_from_file_location("_harness", ROOT / "benchmarks/_harness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_spread_and_stats_give_the_median_the_minimum_and_the_count(harness):
    assert harness.spread([3.0, 1.0, 2.0, 10.0]) == {"median": 2.5, "min": 1.0, "repeats": 4}
    tick = harness.spread([5.0, 4.0, 6.0], "_us", case="a")
    assert tick == {"median_us": 5.0, "min_us": 4.0, "repeats": 3, "case": "a"}
    calls = []
    stats = harness.stats_us(lambda: calls.append(1), 10, 3)
    assert (
        len(calls) == 30
        and stats["repeats"] == 3
        and set(stats)
        == {
            "median_us",
            "min_us",
            "repeats",
        }
    )
    assert 0 < stats["min_us"] <= stats["median_us"]


def test_the_provenance_dates_the_start_when_the_command_line_is_made(harness, monkeypatch):
    """``date_start`` is the date of the script's parser() call (its start, before it
    measures), ``date`` the date of the provenance call (its end)."""
    stamps = iter(["2026-01-01T00:00:00+00:00", "2026-01-01T00:05:00+00:00"])
    monkeypatch.setattr(harness, "utc_now", lambda: next(stamps))
    harness.parser("doc")
    got = harness.provenance({})
    assert (got["date_start"], got["date"]) == ("2026-01-01T00:00:00+00:00",
                                                "2026-01-01T00:05:00+00:00")  # fmt: skip


def test_finish_writes_the_results_and_their_provenance(harness, tmp_path, capsys):
    import itd_pin

    results = {"measured": {"median_us": 1.5}, **harness.provenance(harness.load_average(), x="1")}
    assert list(results) == ["measured", "load_average", "machine", "versions", "date_start",
                             "date"]  # fmt: skip
    assert results["date_start"] <= results["date"]
    assert set(results["load_average"]) == {"before", "after"}
    assert results["versions"]["itd_pin"] == itd_pin.__version__
    assert results["versions"]["x"] == "1"
    path = tmp_path / "out" / "bench.json"
    path.parent.mkdir()
    harness.finish(results, str(path))
    assert json.loads(path.read_text(encoding="utf-8")) == results
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("load average (1 min) before") and out[1] == f"wrote {path}"
    harness.finish({"measured": 1}, None)  # no --json: nothing written, nothing said
    assert capsys.readouterr().out == ""


def test_the_command_line_is_the_same_for_every_benchmark(harness):
    args = harness.parser("Doc.\n\nMore.", quick="fewer").parse_args(["--quick"])
    assert (args.quick, args.json) == (True, None)
    with_default = harness.parser("Doc.", json_default="benchmarks/results/x.json")
    assert with_default.parse_args([]).json == "benchmarks/results/x.json"
    assert not hasattr(with_default.parse_args([]), "quick")


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_benchmark_writes_through_the_harness(script):
    """Each script takes its provenance, command line and JSON ending from the harness
    (never its own copy of the machine, versions or date, nor a JSON write of its own)."""
    tree = ast.parse(script.read_text(encoding="utf-8"))
    from_harness = {
        a.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module == "_harness"
        for a in node.names
    }
    assert {"provenance", "parser", "finish"} <= from_harness, script.name
    called = {
        node.func.id
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
    }
    assert not called & {"machine", "versions", "utc_now", "write_json_atomic"}, script.name


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / f"benchmarks/{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_scaling_family_is_n_independent_loops_of_mobility_one():
    """bench_scaling's generated tower (and its fan, bench_step_profile's: the loops side by
    side on the base): N loops, three independent closure rows each (so
    that the compiled plant takes it), mobility N, closed at its reference assembly, and
    its closed-loop ID undone by the forward dynamics."""
    import numpy as np

    from itd_pin import BodyState, ClosedChain
    from itd_pin.simulation.plant import Plant, PlantConfig

    bench = _script("bench_scaling")
    for n, stacked in ((1, True), (3, True), (3, False)):  # the tower, then the fan
        urdf, actuated = bench.ladder_urdf(n, stacked=stacked)
        chain = ClosedChain.from_urdf(urdf, actuated, root="free")
        assert len(chain.constraint_models) == n and chain.mobility == n
        model = chain.model
        parents = {model.names[model.parents[model.getJointId(a)]] for a in actuated}
        # each crank on the coupler below it (the tower), or all on the root (the fan)
        assert len(parents) == (n if stacked else 1)
        assert chain.closure_rank == chain.clm.n_constraints == 3 * n
        assert chain.nv == 6 + 4 * n
        assert np.abs(chain.closure_residual(chain.q_reference)).max() < 1e-12
        assert Plant(chain, PlantConfig(step=1e-3)).backend == "compiled"
        rng = np.random.default_rng(n)
        v, a = chain.complete(
            chain.q_reference, rng.standard_normal(n), rng.standard_normal(n),
            BodyState.at_rest(np.eye(4)),
        )  # fmt: skip
        f = chain.inverse_dynamics(chain.q_reference, v, a)
        back = chain.forward_dynamics(
            chain.q_reference, v, f.actuator, root_acceleration=np.zeros(6)
        )
        assert np.abs(back - a).max() < 1e-8


def _committed(script: Path) -> Path:
    """The committed results JSON a script writes (its ``json_default``, else its name's)."""
    default = ast.parse(script.read_text(encoding="utf-8"))
    for node in ast.walk(default):
        if isinstance(node, ast.keyword) and node.arg == "json_default":
            return ROOT / node.value.value
    return ROOT / "benchmarks/results" / f"{script.stem}.json"


def _has_quick(script: Path) -> bool:
    """Whether the script's command line (the harness's ``parser``) takes ``--quick``."""
    return any(
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "parser"
        and any(k.arg == "quick" for k in node.keywords)
        for node in ast.walk(ast.parse(script.read_text(encoding="utf-8")))
    )


QUICK = [s for s in SCRIPTS if _has_quick(s)]


def test_the_quick_scripts_are_the_ones_with_a_quick_mode():
    names = ("core", "design", "dynamics", "estimation", "identification", "kinematics", "lcaba")
    assert {s.name for s in QUICK} == {f"bench_{n}.py" for n in (*names, "plant", "scaling")}


@pytest.mark.slow
@pytest.mark.parametrize("script", QUICK, ids=lambda p: p.name)
def test_every_quick_mode_runs_and_writes_the_committed_results_shape(script, tmp_path):
    """Each script's ``--quick`` run (issue 24: never executed by a test before) exits 0 and
    writes a JSON with the committed results' top-level entries, in their order, and the
    harness's provenance last; its own checks (each script raises where its measurement
    disagrees with its reference) run on the way."""
    import subprocess
    import sys

    out = tmp_path / "results.json"
    argv = [sys.executable, str(script), "--quick", "--json", str(out)]
    if script.stem == "bench_scaling":
        argv += ["--plot", str(tmp_path / "scaling.png")]
    run = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(out.read_text(encoding="utf-8"))
    committed = json.loads(_committed(script).read_text(encoding="utf-8"))
    provenance = ["load_average", "machine", "versions", "date_start", "date"]
    assert list(got)[-5:] == provenance, script.name
    assert got["date_start"] <= got["date"], script.name
    # an older committed JSON may predate the harness (its provenance named otherwise) or
    # its start date (date_start)
    older = {*provenance, "load_average_1_5_15"}
    assert [k for k in got if k not in older] == [k for k in committed if k not in older], (
        script.name
    )
    if script.stem == "bench_scaling":
        assert (tmp_path / "scaling.png").stat().st_size > 0
