"""The ITD II's built models, shared by robots of equal parameters (issue 24: the set-up of
``simulate()``).

Building a :class:`~itd_pin.robots.itd2.robot.Robot`'s Pinocchio model (the URDF generated,
parsed, its closures read) and its home configuration (the closed-form IK polished onto
the closures) costs milliseconds, and every ``itd-pin simulate`` builds a fresh robot of
the same parameters. This module keeps the last :data:`MAX_ENTRIES` built, keyed by
everything they are a function of (:func:`key`: the parameters' every field, bit for bit,
the gravity and the strut model), and hands out **copies** (its own ``pin.Model`` each,
:meth:`~itd_pin.model.loader.ClosedLoopModel.copy`), so a robot that changes its model
changes no other robot's and none built later; the entries themselves are never handed
out. A robot of other parameters, another gravity or strut model misses and builds its
own: equal keys mean equal inputs, so a hit gives the same numbers a fresh build does, bit
for bit (``tests/robots/itd2/test_built_cache.py``).
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Callable

import numpy as np

from itd_pin.model.loader import ClosedLoopModel

MAX_ENTRIES = 8
"""Built models kept (the least recently used goes first)."""

_ENTRIES: OrderedDict[tuple, dict] = OrderedDict()
_LOCK = threading.Lock()


def key(params: object, gravity_world: np.ndarray, strut_model: str) -> tuple:
    """What a built model is a function of: the parameters' type and every field's value
    (the bytes of each array and number: ``-0.0`` and ``0.0`` differ, a miss, never a
    wrong hit), the gravity [m/s^2] and the strut model."""
    fields = tuple(
        (f.name, np.asarray(getattr(params, f.name), dtype=float).tobytes())
        for f in dataclasses.fields(params)
    )
    gravity = np.asarray(gravity_world, dtype=float).tobytes()
    return (type(params), fields, gravity, str(strut_model))


def _entry(k: tuple) -> dict | None:
    with _LOCK:
        entry = _ENTRIES.get(k)
        if entry is not None:
            _ENTRIES.move_to_end(k)
        return entry


def closed_loop(k: tuple, build: Callable[[], ClosedLoopModel]) -> ClosedLoopModel:
    """The model of key ``k``: a copy of the one kept, else ``build()``'s (a copy of it
    kept for the next robot of the same key)."""
    entry = _entry(k)
    if entry is not None:
        return entry["clm"].copy()
    clm = build()
    with _LOCK:
        _ENTRIES[k] = {"clm": clm.copy()}
        _ENTRIES.move_to_end(k)
        while len(_ENTRIES) > MAX_ENTRIES:
            _ENTRIES.popitem(last=False)
    return clm


def home_configuration(k: tuple, solve: Callable[[], np.ndarray]) -> np.ndarray:
    """(nq,) the home configuration of key ``k`` (a copy of the one kept, else
    ``solve()``'s, kept beside its model when that is still kept)."""
    entry = _entry(k)
    if entry is not None and "q_home" in entry:
        return entry["q_home"].copy()
    q = solve()
    if entry is not None:
        with _LOCK:
            entry["q_home"] = np.array(q, dtype=float)
    return q


def clear() -> None:
    """Forget every built model (tests: a fresh build's cost and numbers)."""
    with _LOCK:
        _ENTRIES.clear()
