"""The crash fuzz of the compiled boundary (issue 26, "Memory safety"): every entry point of
:mod:`itd_pin._core` and :mod:`itd_pin.robots.itd2._kernels` (found by introspection,
public and private, constructors included) and every wrapper in itd_pin/compiled/ that
passes arrays to them, called with NaN, inf, wrong sizes, dimensions and dtypes, empty,
zero-stride, non-contiguous and Fortran-ordered arrays, out-of-range indices, scalars 0,
-1, huge, NaN and inf, thread counts 0 and 1000, outputs it cannot write, and the plant's
calls before ``init_plant`` (tests/fuzz/_child.py makes the cases from one recorded valid
call of each). Batches of cases run in child interpreters; a signal names its case.

What must hold: no signal, ever; an input that cannot be right is refused with a typed
error (an :class:`~itd_pin.exceptions.ItdError`, the core's mapped errors, or the binding's
own ``TypeError`` for an argument it cannot convert); the same values in another layout give
the same result; and the valid call after each bad one returns what it returned before.
(tests/test_compiled_boundary.py holds the issue's reproducers one by one.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SIGNALS = {134: "SIGABRT", 139: "SIGSEGV", 137: "SIGKILL"}


def _child(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    return subprocess.run(
        [sys.executable, "-m", "tests.fuzz._child", *args],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env, check=False,
    )  # fmt: skip


def run_cases(start: int, stop: int, step: int = 1) -> tuple[int, list[str], list[str]]:
    """Cases ``start:stop:step`` in as few children as crashes allow: (cases run, failures,
    crashes). A child that dies is restarted after the case it was running."""
    failures, crashes, ran = [], [], 0
    todo = list(range(start, stop, step))
    while todo:
        run = _child(",".join(map(str, todo)))
        names, done = {}, set()
        for line in run.stdout.splitlines():
            word, _, rest = line.partition(" ")
            k, _, text = rest.partition(" ")
            if word == "CASE":
                names[int(k)] = text
            elif word == "DONE":
                done.add(int(k))
                ran += 1
                if not text.startswith("ok"):
                    failures.append(f"{names[int(k)]}: {text}")
        if run.returncode == 0:
            break
        started = [k for k in names if k not in done]
        code = run.returncode
        how = f"signal {-code}" if code < 0 else SIGNALS.get(code, f"exit {code}")
        if not started:  # died outside a case: the workload or the harness
            raise AssertionError(f"the fuzz child failed ({how}): {run.stderr[-3000:]}")
        crashes.append(f"{names[started[0]]}: {how}")
        todo = todo[todo.index(started[0]) + 1 :]
    return ran, failures, crashes


@pytest.fixture(scope="module")
def inventory() -> dict:
    run = _child("--inventory")
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout)


def test_every_compiled_entry_point_has_fuzz_cases(inventory):
    """Introspection finds 15 methods of ClosedLoopCore (its constructor included), log3_into,
    the ITD's three kernels and the compiled package's wrappers; each one that takes input
    has a recorded valid call and cases (a new entry point without them fails here)."""
    raw, wrappers = set(inventory["raw"]), set(inventory["wrappers"])
    assert {
        "_core.ClosedLoopCore.steps_into",
        "_core.log3_into",
        "_kernels.itd_known_states",
    } <= raw
    assert "closed_loop.CompiledClosedLoop.frame_poses" in wrappers
    crossing = (raw | wrappers) - set(inventory["not_crossing"])
    assert set(inventory["not_crossing"]) <= wrappers
    missing = sorted(name for name in crossing if inventory["cases"].get(name, 0) == 0)
    assert not missing, f"no fuzz cases (add a valid call to _child.py's workload()): {missing}"
    assert sum(inventory["cases"].values()) > 2000


def _total(inventory) -> int:
    return sum(inventory["cases"].values())  # the three calls before init_plant included


def test_a_sample_of_the_fuzz_gives_no_signal_and_typed_errors(inventory):
    """Every 9th case (the quick suite's share; all of them: the slow test below)."""
    ran, failures, crashes = run_cases(0, _total(inventory), 9)
    assert not crashes, crashes
    assert not failures, failures
    assert ran == len(range(0, _total(inventory), 9))


@pytest.mark.slow
def test_the_whole_fuzz_gives_no_signal_and_typed_errors(inventory):
    ran, failures, crashes = run_cases(0, _total(inventory))
    assert not crashes, crashes
    assert not failures, failures
    assert ran == _total(inventory)


HUGE = """
import numpy as np
from itd_pin import BodyState
from itd_pin.compiled import CompiledClosedLoop, log3_batch
from itd_pin.model.chain import ClosedChain
from itd_pin.robots.itd2 import Robot, _fast

n = 100_000
chain = ClosedChain.example("gough-stewart")
cc = CompiledClosedLoop.from_closed_loop_model(chain.clm)
q0, z = chain.q_reference, np.zeros(chain.nv)
a0 = np.linspace(-1.0, 1.0, chain.nv)
held = (chain.actuated_v, chain.root_v)
one = cc.inverse_dynamics_batch(q0[None], z[None], a0[None], *held)
many = cc.inverse_dynamics_batch(
    np.broadcast_to(q0, (n, chain.nq)), np.broadcast_to(z, (n, chain.nv)),
    np.broadcast_to(a0, (n, chain.nv)), *held)
def rows_equal(one, many):
    return np.array_equal(np.broadcast_to(one, many.shape), many)
print("inverse_dynamics_batch", all(rows_equal(x, y) for x, y in zip(one, many)))
turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
wide = np.broadcast_to(turn, (n, 3, 3))
print("log3_batch", rows_equal(log3_batch(turn[None]), log3_batch(wide)))
robot = Robot.itd2()
rest = BodyState.at_rest(robot.params.tool_home_in_base)
ones = np.broadcast_to(np.ones(6), (n, 6))
tool = BodyState(np.broadcast_to(rest.pose, (n, 4, 4)), np.zeros((n, 6)), ones)
base = BodyState(np.broadcast_to(np.eye(4), (n, 4, 4)), np.zeros((n, 6)), np.zeros((n, 6)))
still = BodyState.at_rest(np.eye(4))
first = robot.actuator_forces(BodyState(rest.pose, np.zeros(6), np.ones(6)), still).total
for threads in (1, 1000):
    _fast.set_threads(threads)
    got = robot.actuator_forces(tool, base).total
    print("closed_form threads", threads, rows_equal(first, got))
"""


@pytest.mark.slow
def test_huge_zero_stride_batches_give_every_row_the_one_row_result():
    """1e5 rows broadcast from one (zero-stride, 8 bytes of data per array): the batched
    inverse dynamics, log3 and the ITD's closed-form forces (one thread and a thousand)
    give each row the one-row result, bit for bit, and no signal."""
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    run = subprocess.run(
        [sys.executable, "-c", HUGE], capture_output=True, text=True, timeout=600, env=env,
        check=False,
    )  # fmt: skip
    assert run.returncode == 0, (run.returncode, run.stderr[-3000:])
    assert run.stdout.split("\n")[:-1] == [
        "inverse_dynamics_batch True",
        "log3_batch True",
        "closed_form threads 1 True",
        "closed_form threads 1000 True",
    ], run.stdout
