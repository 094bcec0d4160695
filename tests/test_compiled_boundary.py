"""The compiled modules' boundary (src/checks.hpp, src/bindings.hpp): no input from Python
reads or writes out of bounds or crashes the interpreter (issue 26, "Memory safety").

Each case was a crash or a silent out-of-bounds access before the checks: a segmentation
fault, an abort from a corrupted heap, or reading past an array's end. Each runs in its own
interpreter, so that a regression kills the child, not the test run: the child prints the
typed error it got (or the comparison it made) and exits 0; a signal fails the test.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

PRELUDE = """
import numpy as np
from itd_pin.compiled import CompiledClosedLoop, CompiledCoreError
from itd_pin.robots.itd2 import _kernels  # both modules' error translations, the ITD's last
from itd_pin import motion
from itd_pin.exceptions import ItdError
from itd_pin.model.chain import ClosedChain
from itd_pin.simulation.plant import Plant, PlantConfig

chain = ClosedChain.example("gough-stewart")
nq, nv = chain.model.nq, chain.model.nv
q0, v0 = chain.q_reference, np.zeros(nv)

def plant():
    return Plant(chain, PlantConfig(step=1e-3))

def grid(n=1, q_cols=7, v_cols=6, acc_cols=6):
    root_q = np.zeros((2 * n + 1, q_cols))
    root_q[:, min(6, q_cols - 1)] = 1.0
    return root_q, np.zeros((2 * n + 1, v_cols)), np.zeros((2 * n + 1, acc_cols))

def refused(call):
    try:
        call()
    except ItdError as exc:
        print(type(exc).__name__, getattr(exc, "argument", "-"), "|", exc)
    else:
        print("accepted")
"""


def _child(body: str) -> str:
    """``body`` after the prelude in a fresh interpreter: its output (exit 0 required)."""
    code = PRELUDE + textwrap.dedent(body)
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert run.returncode == 0, (run.returncode, run.stdout[-2000:], run.stderr[-2000:])
    return run.stdout


def _lines(body: str) -> list[str]:
    return _child(body).strip().splitlines()


def test_a_plant_step_with_a_short_q_is_refused_and_the_next_step_is_unchanged():
    """Issue 26's first reproducer (``Plant.step`` with ``q[:5]`` on the hand-held
    Gough-Stewart: the root's 7 coordinates were written past the vector's end, then an
    abort): an ``InvalidInputError`` naming ``q``, three times, and a valid step afterwards
    returns the same bits as one taken before the bad calls."""
    out = _lines(
        """
        p = plant()
        base = motion.sine("x", 1e-3, 5.0)
        forces = np.zeros(6)
        before = p.step(q0, v0, 0.0, forces, base)
        for _ in range(3):
            refused(lambda: p.step(q0[:5], v0, 0.0, forces, base))
        after = p.step(q0, v0, 0.0, forces, base)
        print(all(np.array_equal(x, y) for x, y in zip(before, after)))
        """
    )
    assert out[:3] == [out[0]] * 3 and out[0].startswith("InvalidInputError q |"), out
    assert "expected 32 entries, got 5" in out[0]
    assert out[3] == "True"


@pytest.mark.parametrize(
    ("args", "argument"),
    [
        ("np.zeros(0), v0, np.zeros(6), *grid()", "q"),
        ("q0, np.zeros(0), np.zeros(6), *grid()", "v"),
        ("q0, v0, np.zeros(2), *grid()", "forces"),
        ("q0, v0, np.zeros(6), *grid(q_cols=5)", "root_q"),
        ("q0, v0, np.zeros(6), *grid(v_cols=3)", "root_v"),
        ("q0, v0, np.zeros(6), *grid(acc_cols=3)", "root_acc"),
    ],
)
def test_compiled_plant_steps_refuse_what_they_would_read_out_of_bounds(args, argument):
    """``CompiledPlantCore.steps`` with an empty ``q`` or ``v`` (a segmentation fault), forces
    shorter than the actuators, a root grid of too few columns (read out of bounds, "ok"):
    each an ``InvalidInputError`` naming the argument."""
    out = _lines(f"refused(lambda: plant().compiled.steps({args}))")
    assert out[0].startswith(f"InvalidInputError {argument} |"), out


def test_the_closed_loop_block_checks_its_root_grid_and_actuators():
    """``closed_loop_into`` (the engine's native block) with a root grid of 5 columns (it
    did not check ``root_q``) and with fewer actuator indices than the plant's forces."""
    out = _lines(
        """
        core = plant().compiled
        n, na = 2, 6
        plan = lambda rows: np.zeros((rows, na))
        Q, V, res = np.empty((n, nq)), np.empty((n, nv)), np.empty(n)
        F, FPD = plan(n + 1), plan(n + 1)
        act_q = np.arange(na, dtype=np.int64)
        def call(root_q, act):
            k = act.size
            core.closed_loop_into(
                q0, v0, 0, n + 1, n, 1, np.zeros(((n + 1) * k, k)), plan(n + 1)[:, :k],
                plan(n + 1)[:, :k], plan(n + 1)[:, :k], 1.0, 0.1, np.full(na, np.inf), act, act,
                root_q, *grid(n)[1:], Q, V, res, F[:, :k].copy(), FPD[:, :k].copy())
        refused(lambda: call(grid(n, q_cols=5)[0], act_q))
        refused(lambda: call(grid(n)[0], act_q[:2]))
        """
    )
    assert out[0].startswith("InvalidInputError root_q |"), out
    assert out[1].startswith("InvalidInputError act_q |"), out


def test_zero_stride_and_transposed_inputs_are_read_as_what_they_are():
    """Broadcast (zero-stride) and Fortran-ordered inputs to the batch calls were read as if
    contiguous (poses off by 0.17 m, a false SingularityError; with 1e5 rows a segmentation
    fault): they are copied at the boundary and give the contiguous array's results."""
    out = _lines(
        """
        cc = CompiledClosedLoop(chain.model, chain.clm.constraint_models)
        frames = [1, 2, chain.model.nframes - 1]
        wide = np.broadcast_to(q0, (100000, nq))
        poses = cc.frame_poses(wide, frames)
        one = cc.frame_poses(q0[None], frames)
        print("poses", np.array_equal(poses, np.broadcast_to(one, poses.shape)))
        root = chain.model.joints[chain._root_joint_id]
        held = (chain.actuated_v, np.arange(root.idx_v, root.idx_v + 6))
        Q = np.broadcast_to(q0, (6, nq))
        zero = np.zeros((6, nv))
        got = cc.inverse_dynamics_batch(Q, np.broadcast_to(v0, (6, nv)), zero, *held)
        ref = cc.inverse_dynamics_batch(np.ascontiguousarray(Q), zero, zero, *held)
        print("batch", all(np.array_equal(x, y) for x, y in zip(got, ref)))
        fortran = np.asfortranarray(np.ascontiguousarray(Q))
        got = cc.inverse_dynamics_batch(fortran, zero, zero, *held)
        print("fortran", all(np.array_equal(x, y) for x, y in zip(got, ref)))
        """
    )
    assert out == ["poses True", "batch True", "fortran True"]


def test_outputs_that_are_not_c_contiguous_are_refused_not_copied():
    """An output the core writes into must be C-contiguous float64: a Fortran-ordered or
    zero-stride writable one is refused (a ``TypeError`` from the binding), never silently
    copied (the caller would not see the results) nor written through its strides."""
    out = _lines(
        """
        from numpy.lib.stride_tricks import as_strided
        core = plant().compiled
        root = grid(1)
        good = (np.empty((1, nq)), np.empty((1, nv)), np.empty(1))
        for name, Q in [
            ("fortran", np.asfortranarray(np.empty((3, nq)))),
            ("zero-stride", as_strided(np.empty(nq), (3, nq), (0, 8), writeable=True)),
        ]:
            try:
                core.steps_into(q0, v0, np.zeros(6), *root, 1, Q, np.empty((3, nv)), np.empty(3))
            except TypeError:
                print(name, "refused")
        print(core.steps_into(q0, v0, np.zeros(6), *root, 1, *good)[:2])
        """
    )
    assert out == ["fortran refused", "zero-stride refused", "(0, 1)"]


def test_plant_calls_before_init_plant_are_a_typed_error():
    """``ClosedLoopCore.acceleration`` (and ``steps_into``) before ``init_plant`` was a
    segmentation fault: a ``CompiledCoreError``."""
    out = _lines(
        """
        core = CompiledClosedLoop(chain.model, chain.clm.constraint_models)._core
        refused(lambda: core.acceleration(q0, v0, np.zeros(6), np.zeros(6)))
        refused(lambda: core.steps_into(
            q0, v0, np.zeros(6), *grid(1), 1, np.empty((1, nq)), np.empty((1, nv)), np.empty(1)))
        """
    )
    assert (
        out == ["CompiledCoreError - | the compiled plant is not set up: call init_plant first"] * 2
    )


def test_the_unchecked_entry_points_check_their_indices_and_sizes():
    """The non-``_into`` calls accepted out-of-range indices (a segmentation fault in
    ``inverse_dynamics``); ``complete`` and ``project`` their ``free`` coordinates."""
    out = _lines(
        """
        core = CompiledClosedLoop(chain.model, chain.clm.constraint_models)._core
        none = np.zeros(0, dtype=np.int64)
        bad = np.array([10**6, -5])
        refused(lambda: core.inverse_dynamics(q0, v0, v0, bad, none))
        refused(lambda: core.inverse_dynamics(q0, v0, v0, none, bad))
        refused(lambda: core.inverse_dynamics(q0[:3], v0, v0, none, none))
        refused(lambda: core.complete(q0, v0, v0, bad))
        refused(lambda: core.complete(q0, v0[:2], v0, none))
        refused(lambda: core.project(q0, bad, 1e-12, 10))
        refused(lambda: core.project(q0, none, 1e-12, -1))
        refused(lambda: core.residual(q0[:2]))
        refused(lambda: core.drift(q0, v0[:1]))
        refused(lambda: core.frame_poses_into(q0[None], np.array([10**9]), np.empty((1, 1, 4, 4))))
        one = np.zeros((1, 6))
        refused(lambda: _kernels.closed_form_batch(
            np.zeros(3), np.eye(4), one, one, np.eye(4), one, one, 0.1, 1e-10,
            np.empty((1, 7, 6)), np.empty((1, 6)), np.empty((1, 3)), 1))
        """
    )
    arguments = [line.split(" |")[0] for line in out]
    assert arguments == [
        "InvalidInputError actuated_v",
        "InvalidInputError root_v",
        "InvalidInputError q",
        "InvalidInputError free",
        "InvalidInputError v",
        "InvalidInputError free",
        "InvalidInputError max_iter",
        "InvalidInputError q",
        "InvalidInputError v",
        "InvalidInputError frames",
        "InvalidInputError pack",
    ], out
    assert "index 1000000 out of range [0, 30)" in out[0]


def test_a_thousand_closed_form_threads_under_a_memory_limit_give_the_one_thread_result():
    """``closed_form_batch(..., threads=1000)`` (also ``_fast.set_threads(1000)``) aborted
    under a memory limit (a thread the system refused ended the process): the count is
    bounded by the machine's cores and a refused thread leaves the work to the others; the
    forces are those of one thread."""
    out = _lines(
        """
        import resource
        from itd_pin import BodyState
        from itd_pin.robots.itd2 import Robot, _fast
        robot = Robot.itd2()
        n = 4096
        rng = np.random.default_rng(3)
        rest = BodyState.at_rest(robot.params.tool_home_in_base)
        poses = np.broadcast_to(rest.pose, (n, 4, 4)).copy()
        poses[:, :3, 3] += rng.uniform(-1e-3, 1e-3, (n, 3))
        tool = BodyState(poses, np.zeros((n, 6)), np.zeros((n, 6)))
        base = BodyState(np.broadcast_to(np.eye(4), (n, 4, 4)), np.zeros((n, 6)), np.zeros((n, 6)))
        _fast.set_threads(1)
        one = robot.actuator_forces(tool, base).total
        with open("/proc/self/status") as f:
            size = next(int(l.split()[1]) for l in f if l.startswith("VmSize")) * 1024
        resource.setrlimit(resource.RLIMIT_AS, (size + 512 * 2**20, resource.RLIM_INFINITY))
        _fast.set_threads(1000)
        many = robot.actuator_forces(tool, base).total
        print(np.array_equal(one, many))
        """
    )
    assert out == ["True"]


def test_a_second_thread_on_a_running_core_is_refused_and_the_first_call_is_unharmed():
    """The plant's steps release the GIL and share the core's work space: a call from another
    thread while they run raced them (corrupted state). It is refused with a
    ``CompiledCoreError``, and the running call's states are those of a call alone."""
    out = _lines(
        """
        import threading
        core = plant().compiled
        n = 400
        root = grid(n)
        def run():
            Q, V, res = np.empty((n, nq)), np.empty((n, nv)), np.empty(n)
            status = core.steps_into(q0, v0, np.ones(6), *root, n, Q, V, res)
            return status, Q, V
        alone = run()
        got = {}
        worker = threading.Thread(target=lambda: got.setdefault("run", run()))
        refusals = other = 0
        worker.start()
        while worker.is_alive():
            try:
                core.chain._core.acceleration(q0, v0, np.zeros(6), np.zeros(6))
            except CompiledCoreError as exc:
                refusals += "another thread" in str(exc)
            except Exception:
                other += 1
        worker.join()
        same = all(np.array_equal(x, y) for x, y in zip(alone[1:], got["run"][1:]))
        print(alone[0] == got["run"][0], same, refusals > 0, other)
        """
    )
    assert out == ["True True True 0"]
