"""The crash fuzz's child (tests/fuzz/test_compiled_fuzz.py runs it in subprocesses).

``python -m tests.fuzz._child K,K,...``: records one valid call of every compiled entry
point (the workload below, through recording proxies), derives the fuzz cases from those
calls (every array argument made NaN, inf, too short, too long, of too many dimensions,
empty, of another dtype, zero-stride, non-contiguous, Fortran-ordered; every index out of
range; every scalar 0, -1, huge, NaN, inf, a string; every output read-only, non-contiguous,
zero-stride or of another dtype; the plant's calls before ``init_plant``) and runs the cases
numbered K. Before each case it prints ``CASE k name`` (flushed: a signal names its case),
after it ``DONE k verdict detail``. ``python -m tests.fuzz._child --inventory`` prints the
entry points found by introspection and those the workload called, as JSON.

Verdicts: ``ok``; ``accepted`` (an input that must be refused was not); ``untyped`` (refused
with an error that is neither an :class:`~itd_pin.exceptions.ItdError` nor the binding's own
``TypeError`` for an argument it cannot convert); ``differs`` (an input of the same values in
another layout gave another result); ``state`` (the valid call after the bad one did not give
the result it gave before).
"""

from __future__ import annotations

import collections
import inspect
import json
import re
import sys
import warnings

import numpy as np

import itd_pin.compiled as compiled
from itd_pin import _core
from itd_pin.compiled import closed_loop as _closed_loop
from itd_pin.compiled import extension as _extension
from itd_pin.compiled import plant as _plant
from itd_pin.exceptions import ItdError
from itd_pin.robots.itd2 import _fast, _kernels

warnings.simplefilter("ignore")  # the fuzz's NaN and inf: numpy's warnings

WRAPPER_MODULES = (_extension, _closed_loop, _plant)
RECORDED: dict[str, tuple] = {}
"""entry point -> (callable, args, output argument positions)"""

# ------------------------------------------------------------------ the inventory


def _raw_entry_points() -> dict[str, object]:
    """Every callable crossing into C++, by introspection: the modules' functions and
    every method of their classes (their constructors included); properties take no input."""
    out = {}
    for mod, label in ((_core, "_core"), (_kernels, "_kernels")):
        for name in dir(mod):
            if name.startswith("__"):
                continue
            obj = getattr(mod, name)
            if inspect.isclass(obj):
                out[f"{label}.{name}.__init__"] = obj
                for meth in dir(obj):
                    attr = inspect.getattr_static(obj, meth)
                    if not meth.startswith("__") and callable(attr):
                        out[f"{label}.{name}.{meth}"] = attr
            elif callable(obj):
                out[f"{label}.{name}"] = obj
    return out


def _wrapper_entry_points() -> dict[str, object]:
    """Every function and method defined in itd_pin/compiled/*, public and private (a
    Protocol's declarations excepted: they have no body)."""
    out = {}
    for mod in WRAPPER_MODULES:
        short = mod.__name__.rsplit(".", 1)[1]
        for name, obj in vars(mod).items():
            if getattr(obj, "__module__", None) != mod.__name__:
                continue
            if inspect.isfunction(obj):
                out[f"{short}.{name}"] = obj
            elif inspect.isclass(obj) and not getattr(obj, "_is_protocol", False):
                for meth, attr in vars(obj).items():
                    func = attr.__func__ if isinstance(attr, (classmethod, staticmethod)) else attr
                    if inspect.isfunction(func):
                        out[f"{short}.{name}.{meth}"] = func
    return out


# ------------------------------------------------------------------ recording


def _snap(value):
    if isinstance(value, np.ndarray):
        return np.array(value, copy=True, order="C")
    if isinstance(value, list):
        return [_snap(v) for v in value]
    if isinstance(value, tuple):
        return tuple(_snap(v) for v in value)
    return value


def _params(func) -> list[str]:
    """A compiled call's parameters (self excluded) as its nanobind signature writes them."""
    sig = (func.__doc__ or "").split("\n")[0]
    if "(" not in sig:
        return []  # a class: its constructor takes no arrays
    params = re.split(r",\s*(?=[a-z_0-9]+: )", sig[sig.index("(") + 1 : sig.rindex(")")])
    return [p for p in params if not p.startswith("self")]


def _raw_outputs(func, module: str) -> list[int]:
    """Positions of the array arguments a compiled call writes into: the core's ``*_out`` and
    ``out`` (``complete`` and ``project`` return their results), every writable array of the
    ITD's kernels."""
    out = []
    for i, p in enumerate(_params(func)):
        name = p.split(":")[0]
        if "ndarray" not in p or "writable=False" in p or "int64" in p:
            continue
        if module == "_kernels" or name == "out" or name.endswith("_out"):
            out.append(i)
    return out


def _shapeless(func) -> list[int]:
    """Positions of the arrays whose signature gives no shape (the kernel reads them as
    ``size // 16`` samples, any leading axes)."""
    return [i for i, p in enumerate(_params(func)) if "ndarray" in p and "shape=" not in p]


class _CoreProxy:
    """A compiled object (a ClosedLoopCore, the ITD's ItdForces) whose method calls are
    recorded (the first of each) under ``label.Class.method``."""

    def __init__(self, real, label="_core"):
        object.__setattr__(self, "_real", real)
        object.__setattr__(self, "_label", label)

    def __getattr__(self, name):
        attr = getattr(self._real, name)
        if not callable(attr):
            return attr
        key = f"{self._label}.{type(self._real).__name__}.{name}"
        static = inspect.getattr_static(type(self._real), name)

        def call(*args):
            if key not in RECORDED:
                RECORDED[key] = (
                    getattr(self._real, name),
                    _snap(args),
                    _raw_outputs(static, self._label),
                )
            return attr(*args)

        return call


class _ModuleProxy:
    def __init__(self, real, label):
        self._real, self._label = real, label

    def __getattr__(self, name):
        attr = getattr(self._real, name)
        key = f"{self._label}.{name}"
        if name in ("ClosedLoopCore", "ItdForces"):

            def make(*args):
                RECORDED.setdefault(f"{key}.__init__", (attr, _snap(args), []))
                return _CoreProxy(attr(*args), self._label)

            return make
        if not callable(attr):
            return attr

        def call(*args):
            RECORDED.setdefault(key, (attr, _snap(args), _raw_outputs(attr, self._label)))
            return attr(*args)

        return call


WRAPPER_OUTPUTS = {
    "closed_loop.CompiledClosedLoop.complete_and_solve_batch_into": [1, 2, 6, 7, 8, 9, 10],
    "closed_loop.CompiledClosedLoop.project_sequence": [8],
}
"""A wrapper's arguments written through (self excluded: after it)."""


def _record_wrappers() -> None:
    for key, func in WRAPPERS.items():
        parts = key.split(".")
        owner = vars(sys.modules[f"itd_pin.compiled.{parts[0]}"])[parts[1]]
        is_method = len(parts) == 3
        raw = vars(owner)[parts[2]] if is_method else func
        kind = type(raw) if isinstance(raw, (classmethod, staticmethod)) else None

        def wrap(*args, _f=func, _k=key, **kwargs):
            if _k not in RECORDED:
                outputs = [i + 1 for i in WRAPPER_OUTPUTS.get(_k, [])]
                RECORDED[_k] = (_f, _snap(args) + tuple(_snap(kwargs.values())), outputs)
            return _f(*args, **kwargs)

        if not is_method:
            setattr(sys.modules[f"itd_pin.compiled.{parts[0]}"], parts[1], wrap)
            for mod in (compiled, *WRAPPER_MODULES):  # names imported elsewhere too
                if vars(mod).get(parts[1]) is func:
                    setattr(mod, parts[1], wrap)
        else:
            setattr(owner, parts[2], kind(wrap) if kind else wrap)


def workload() -> None:
    """Valid calls of every entry point: the compiled paths of a closed chain, the plant
    and the closed loop on the Gough-Stewart, the ITD II's kernels (its forces and
    references), and the calls no path makes on its own."""
    _extension._core = _ModuleProxy(_core, "_core")
    _fast._KERNELS = _ModuleProxy(_kernels, "_kernels")
    _record_wrappers()

    from itd_pin import BodyState, motion
    from itd_pin.model.chain import ClosedChain
    from itd_pin.motion import StaticPose
    from itd_pin.robots.itd2 import Robot
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import Plant, PlantConfig

    chain = ClosedChain.example("gough-stewart")
    cc = compiled.CompiledClosedLoop.from_closed_loop_model(chain.clm)
    q0, v0 = chain.q_reference, np.zeros(chain.nv)
    root = chain.root_v
    cc.closure_residual(q0)
    cc.closure_jacobian(q0)
    cc.closure_drift(q0, v0)
    cc.frame_poses(np.stack([q0, q0]), [1, chain.model.nframes - 1])
    cc.complete(q0, v0, v0, chain.known_v)
    cc.project(q0, chain.known_v)
    cc.project_free(q0, cc.free_coordinates(chain.known_v), 1e-12, 50)
    cc._core.c_entry()  # the capsule the ITD's ItdForces takes from its core
    cc.inverse_dynamics(q0, v0, v0, chain.actuated_v, root)
    cc._core.inverse_dynamics(q0, v0, v0, chain.actuated_v, root)  # no wrapper calls it
    cc.inverse_dynamics_batch(
        np.stack([q0, q0]), np.zeros((2, chain.nv)), np.zeros((2, chain.nv)), chain.actuated_v, root
    )
    cc.singularity_error(q0, cc.free_coordinates(chain.known_v))
    compiled.check_residual(np.zeros(1), np.ones((1, chain.nv)), 1e-8)
    compiled.check_backend("compiled")
    compiled.log3_batch(np.stack([np.eye(3), np.eye(3)]))
    try:
        cc._raise_singular(q0, cc.free_coordinates(chain.known_v[:1]))
    except ItdError:
        pass
    _closed_loop._forces(np.zeros(6), np.zeros(18), np.zeros(6), np.zeros(chain.nv), 0.0)
    # the design load's sequence of projections: one-DOF free joints only (the five-bar's;
    # its q index is its v index), three samples, the extrapolation's weights of two points
    bar = ClosedChain.example("five-bar")
    bc = compiled.CompiledClosedLoop.from_closed_loop_model(bar.clm)
    held = np.asarray(bar.known_v, dtype=np.int64)
    free = bc.free_coordinates(bar.known_v).astype(np.int64)
    values = bar.q_reference[held] + np.array([[0.0, 0.0], [1e-3, 0.0], [2e-3, -1e-3]])
    weights = np.array([[1.0, 0.0], [-1.0, 2.0]])
    bc.project_sequence(
        bar.q_reference, values, held, free, free.copy(), weights, 1e-12, 50,
        np.empty((3, bar.model.nq)),
    )  # fmt: skip
    _extension._indices([1, 2], "idx", chain.nv)
    _extension._fast_indices([1, 2], "idx", chain.nv)

    plant = Plant(chain, PlantConfig(step=1e-3))
    hand = motion.sine("x", 1e-3, 5.0)
    plant.compiled.steps(q0, v0, np.ones(6), *plant.base_grid(hand, 0.5e-3 * np.arange(7)))
    plant.step(q0, v0, 0.0, np.zeros(6), hand)
    plant.compiled.chain._core.acceleration(q0, v0, np.zeros(6), np.zeros(6))
    tool = StaticPose(chain.tool_pose(q0))
    simulate(chain, hand, tool, duration=0.004, plant=plant)

    robot = Robot.itd2()
    rest = BodyState.at_rest(robot.params.tool_home_in_base)
    still = BodyState.at_rest(np.eye(4))
    moved = rest.pose.copy()
    moved[:3, 3] += 1e-3
    batch = BodyState(np.stack([rest.pose, moved]), np.zeros((2, 6)), np.ones((2, 6)))
    world = BodyState(np.stack([np.eye(4)] * 2), np.zeros((2, 6)), np.zeros((2, 6)))
    robot.actuator_forces(batch, world)  # the closed-form kernel on two samples
    robot.actuator_forces(rest, still)
    robot.actuator_forces(batch, world, "pinocchio_lumped")
    robot.actuator_forces(rest, still, "pinocchio_lumped")  # one sample: ItdForces, c_entry
    simulate(robot, hand, StaticPose(rest.pose), duration=0.004)


# ------------------------------------------------------------------ the cases


def _array_variants(x: np.ndarray, output: bool, shapeless: bool):
    """(kind, expectation, value): ``must`` (refused), ``may`` (no signal; a typed error if
    any), ``same`` (the same values in another layout: the contiguous array's result, or
    refused)."""
    out = []
    if x.dtype.kind == "f" and not output:
        if x.size:
            for kind, bad in (("nan", np.nan), ("inf", np.inf)):
                y = x.copy()
                y.flat[0] = bad
                out.append((kind, "may", y))
        out.append(("int32", "may", x.astype(np.int32)))
        out.append(("float32", "may", x.astype(np.float32)))
        out.append(("complex", "may", x.astype(complex)))
    if x.dtype.kind in "iu":
        if x.size:
            for kind, bad in (("index 10**6", 10**6), ("index -1", -1), ("index 2**40", 2**40)):
                y = x.copy()
                y.flat[0] = bad
                out.append((kind, "must", y))
        out.append(("float indices", "may", x.astype(float)))
        out.append(("int32 indices", "same", x.astype(np.int32)))
    else:
        if x.ndim and x.shape[-1]:
            out.append(("short", "must", np.ascontiguousarray(x[..., :-1])))
        if x.ndim:
            out.append(("long", "must", np.concatenate([x, x[..., :1]], axis=-1)))
        if x.ndim and x.size:
            out.append(("empty", "must", np.zeros((0,) * x.ndim)))
        out.append(("strings", "must", np.full(x.shape, "x")))
        if output:
            for kind, dtype in (("int64 output", np.int64), ("float32 output", np.float32)):
                out.append((kind, "must", np.zeros(x.shape, dtype)))
    if shapeless:  # the same memory read as more leading axes: the same samples
        out.append(("extra axis", "same", x[None]))
    else:
        out.append(("extra axis", "must" if x.dtype.kind == "f" or output else "may", x[None]))
    if x.ndim >= 2 and x.shape[0] > 1:
        out.append(("rows - 1", "must" if output else "may", np.ascontiguousarray(x[:-1])))
    if x.size > 1:  # (a single element is contiguous whatever its strides)
        wide = np.empty((*x.shape, 2), x.dtype)
        wide[..., 0] = x
        out.append(("non-contiguous", "must" if output else "same", wide[..., 0]))
        if x.ndim >= 2 and x.shape[0] > 1 and x.shape[1] > 1:
            out.append(("fortran", "must" if output else "same", np.asfortranarray(x)))
        if output:
            strided = np.lib.stride_tricks.as_strided(
                x.copy().reshape(-1)[:1], x.shape, (0,) * x.ndim, writeable=True
            )
            out.append(("zero-stride output", "must", strided))
        elif x.shape[0] > 1:
            out.append(("zero-stride", "same", np.broadcast_to(x[:1], x.shape)))
    if output and x.size:
        frozen = x.copy()
        frozen.setflags(write=False)
        out.append(("read-only output", "must", frozen))
    return out


def _scalar_variants(x):
    if isinstance(x, bool):
        return [("string", "must", "x")]
    if isinstance(x, int):
        return [(f"int {v}", "may", v) for v in (0, -1, 1000, 2**62)] + [("string", "must", "x")]
    if isinstance(x, float):
        floats = (np.nan, np.inf, -np.inf, -1.0, 0.0, 1e308)
        return [(f"float {v}", "may", v) for v in floats] + [("string", "must", "x")]
    if isinstance(x, bytes):
        return [("garbage", "must", b"\x00garbage"), ("empty", "must", b"")]
    if isinstance(x, (list, tuple)) and x:
        ints = all(isinstance(v, (int, np.integer)) for v in x)  # a list of ids: any length
        return [
            ("one item less", "may" if ints else "must", type(x)(x[:-1])),
            ("None item", "must", type(x)([None, *x[1:]])),
        ]
    return []


MAPPED = {"_core.ClosedLoopCore.__init__": ValueError}
"""A raw entry point's own error where it is not an ItdError: the wrapper maps it
(``CompiledClosedLoop`` turns the constructor's ``ValueError`` into
``InvalidInputError('model')``; its own cases check that)."""

ALLOWED = {
    ("_core.ClosedLoopCore.steps_into", 9, "long"): "residual_out holds at least n entries "
    "(src/plant.cpp: the closed loop's buffer holds n * substeps); the first n are written",
    ("_core.ClosedLoopCore.closed_loop_into", 20, "long"): "as steps_into's residual_out",
    ("plant.CompiledPlantCore.closed_loop_into", 21, "long"): "the raw closed_loop_into's",
    ("plant.CompiledPlantCore.__init__", 4, "None"): "no actuated joints: a passive chain "
    "(None is an empty index list everywhere in compiled/)",
    ("closed_loop.CompiledClosedLoop.free_coordinates", 1, "None"): "nothing fixed: all free",
    ("closed_loop.CompiledClosedLoop._free", 1, "None"): "free_coordinates'",
}
"""Inputs the fuzz would refuse that the entry point accepts by design (and why)."""

THREADS = {("_kernels.closed_form_batch", 12)}
"""Thread counts: any count gives the one-thread result (clamped) or a typed refusal."""

NOT_CROSSING = {
    "closed_loop._forces": "packs arrays the core returned into ClosedLoopForces",
    "closed_loop.check_residual": "compares the core's residuals to a tolerance (NumPy)",
    "extension._indices": "NumPy index checks (its callers' cases cover it)",
    "extension._fast_indices": "passes integer arrays on for the core to check (its callers')",
    "extension._require_core": "takes no input",
    "extension.check_backend": "a string membership test",
    "extension.check_extension": "compares version strings",
    "plant._butcher": "a Tableau's coefficients as arrays (NumPy)",
    "plant._number": "converts a scalar (its callers' cases cover it)",
}
"""The functions of itd_pin/compiled/* that pass nothing to C++ (no fuzz cases)."""


def cases() -> list[tuple]:
    """(name, callable, valid args, outputs, argument position, kind, expectation, value)."""
    out = []
    for key in sorted(RECORDED):
        if key in NOT_CROSSING:
            continue
        func, args, outputs = RECORDED[key]
        raw = key.startswith(("_core.", "_kernels."))
        method = key.count(".") == 2 and not raw
        shapeless = _shapeless(func) if raw else []
        defaults = {}
        if not raw:
            params = inspect.signature(WRAPPERS[key]).parameters.values()
            defaults = {
                i: p.default is None or "None" in str(p.annotation) for i, p in enumerate(params)
            }
        for pos, value in enumerate(args):
            if method and pos == 0:
                continue  # a wrapper method's self (or class)
            if isinstance(value, np.ndarray):
                variants = _array_variants(value, pos in outputs, pos in shapeless)
            else:
                variants = _scalar_variants(value)
            if value is not None:
                variants.append(("None", "may" if defaults.get(pos) else "must", None))
            for kind, expect, bad in variants:
                if (key, pos, kind) in ALLOWED:
                    expect = "may"
                if (key, pos) in THREADS and kind.startswith("int"):
                    expect = "equal"
                out.append(
                    (f"{key} arg {pos}: {kind}", func, args, outputs, pos, kind, expect, bad)
                )
        if not args:  # an entry point that takes nothing (c_entry): given something
            out.append((f"{key} arg 0: one too many", func, args, outputs, 0, "extra", "must", 1.0))
    # the plant's calls on a core that init_plant has not set up
    init = RECORDED.get("_core.ClosedLoopCore.__init__")
    for name in ("acceleration", "steps_into", "closed_loop_into"):
        rec = RECORDED.get(f"_core.ClosedLoopCore.{name}")
        if init and rec:
            out.append(
                (
                    f"_core.ClosedLoopCore.{name} before init_plant",
                    name,
                    rec[1],
                    rec[2],
                    None,
                    "order",
                    "order",
                    init,
                )
            )
    return out


def _fresh(args, outputs):
    return [np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args]


def _result(func, args, outputs):
    try:
        ret = func(*args)
    except Exception as exc:  # the valid call's own refusal is its result
        return ("raised", type(exc).__name__, str(exc))
    return (_plain(ret), [_plain(args[i]) for i in outputs if i < len(args)])


def _plain(value):
    if isinstance(value, np.ndarray):
        return np.array(value, copy=True)
    if isinstance(value, (tuple, list)):
        return tuple(_plain(v) for v in value)
    if isinstance(value, BaseException):
        return (type(value).__name__, str(value))
    if hasattr(value, "__dict__") and not callable(value) and not isinstance(value, type):
        return tuple(
            sorted((k, _plain(v)) for k, v in vars(value).items() if not k.startswith("_"))
        )
    if type(value).__name__ == "PyCapsule":  # a fresh capsule each call (c_entry)
        return "PyCapsule"
    if type(value).__module__.startswith(("itd_pin", "pinocchio")):
        return type(value).__name__
    return value


def same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return (
            a.shape == b.shape
            and a.dtype == b.dtype
            and np.array_equal(a, b, equal_nan=a.dtype.kind in "fc")
        )
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (a != a and b != b)
    return a == b


def _typed(exc: BaseException, key: str) -> bool:
    """An ItdError (the compiled modules' mapped errors included), the binding's own
    refusal of an argument it cannot convert (nanobind's TypeError), or the entry point's
    :data:`MAPPED` error."""
    return (
        isinstance(exc, ItdError)
        or (type(exc) is TypeError and "incompatible function arguments" in str(exc))
        or type(exc) is MAPPED.get(key)
    )


def run_case(case) -> tuple[str, str]:
    name, func, args, outputs, pos, _kind, expect, bad = case
    if expect == "order":
        core = _core.ClosedLoopCore(*_fresh(bad[1], []))
        try:
            getattr(core, func)(*_fresh(args, outputs))
        except compiled.CompiledCoreError:
            return "ok", "CompiledCoreError"
        except Exception as exc:
            return "untyped", f"{type(exc).__name__}: {exc}"
        return "accepted", "ran before init_plant"
    before = _result(func, _fresh(args, outputs), outputs)
    trial = _fresh(args, outputs)
    if pos == len(trial):
        trial.append(bad)
    else:
        trial[pos] = bad
    verdict, detail = "ok", ""
    try:
        got = (_plain(func(*trial)), [_plain(trial[i]) for i in outputs if i < len(trial)])
    except Exception as exc:
        if not _typed(exc, name.split(" ")[0]):
            verdict, detail = "untyped", f"{type(exc).__name__}: {str(exc)[:200]}"
        else:
            detail = f"{type(exc).__name__}: {str(exc)[:120]}"
    else:
        if expect == "must":
            verdict, detail = "accepted", "no error"
        elif expect == "equal" and not same(got, before):
            verdict, detail = "differs", "not the valid call's result"
        elif expect in ("same", "zero"):
            ref_args = _fresh(args, outputs)
            ref_args[pos] = np.ascontiguousarray(bad)
            ref = _result(func, ref_args, outputs)
            if not same(got, ref):
                verdict, detail = "differs", "not the contiguous array's result"
    after = _result(func, _fresh(args, outputs), outputs)
    if verdict == "ok" and not same(before, after):
        verdict, detail = "state", "the valid call after it gave another result"
    return verdict, detail.replace("\n", " ")


RAW, WRAPPERS = _raw_entry_points(), _wrapper_entry_points()  # before the recording wraps them


def main(argv: list[str]) -> int:
    workload()
    if argv[:1] == ["--inventory"]:
        print(
            json.dumps(
                {
                    "raw": sorted(RAW),
                    "wrappers": sorted(WRAPPERS),
                    "recorded": sorted(RECORDED),
                    "not_crossing": sorted(NOT_CROSSING),
                    "cases": collections.Counter(c[0].split(" ")[0] for c in cases()),
                }
            )
        )
        return 0
    todo = cases()
    for k in (int(i) for i in argv[0].split(",")):
        print(f"CASE {k} {todo[k][0]}", flush=True)
        verdict, detail = run_case(todo[k])
        print(f"DONE {k} {verdict} {detail}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
