"""The plant's integrators: explicit Runge–Kutta tableaux on the half-step grid, by name.

``PlantConfig(method=name)`` picks one (``--integrator`` on the command line); both plants
run any of them in their Lie-group (Munthe-Kaas) form: the Python plant
(:meth:`Plant.step <itd_pin.simulation.plant.Plant.step>`) and the compiled core, which takes
the tableau's coefficients (``src/plant.cpp``'s ``steps``: one generic explicit Runge–Kutta,
no scheme of its own). :func:`register_integrator` adds a tableau (Heun's, the midpoint rule,
Shu and Osher's SSP RK3 lie on the grid; Ralston's do not); :func:`integrator` is the one
validation of a name.

A tableau's coefficients are kept as the hand-written schemes they replace wrote them (the
weights as small integers over a common denominator) so that both plants form the sums in
their order and with their roundings: ``h * (a_i1 x_1 + a_i2 x_2 + ...)`` with zeros skipped, and
``(h / d) * (b_1 x_1 + b_2 x_2 + ...)`` for the weights.

The module sits below the plant and the compiled core (:mod:`itd_pin.numerics`); the plant's
own path for it is :mod:`itd_pin.simulation.integrators`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, MutableMapping, Sequence
from dataclasses import dataclass

import numpy as np

from itd_pin._registry import Registry
from itd_pin._validation import finite_real
from itd_pin.exceptions import InvalidInputError

_CONSISTENCY = 1e-12
"""Tolerance of the consistency conditions (``c_i = sum_j a_ij``, ``sum_j b_j = d``)."""


@dataclass(frozen=True, eq=False)
class Tableau:
    """An explicit Runge–Kutta scheme (Butcher tableau) whose stages lie on the plant's
    half-step grid.

    Attributes:
        name: the registry's key.
        c: (s,) stage times as fractions of the step: each 0, 1/2 or 1 (the grid's rows:
            the base motion is sampled there), ``c[0] = 0``.
        a: (s - 1) rows: ``a[i - 1]`` the coefficients (length ``i``) of stage ``i``; each
            row sums to its ``c[i]`` (explicit: stage ``i`` uses the stages before it only).
        b: (s,) weights, over ``b_denominator``; they sum to it.
        b_denominator: the weights' common denominator (non-zero).
        order: the scheme's order (``tests/simulation/test_plant_method.py`` measures it).
        summary: one line for help texts.

    Raises:
        InvalidInputError: (argument ``tableau``) rows of the wrong lengths, a coefficient
            that is not a finite real number, a stage time off the grid, or a row or the
            weights that do not sum as above.
    """

    name: str
    c: tuple[float, ...]
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    b_denominator: float
    order: int
    summary: str

    def __post_init__(self) -> None:
        def bad(why: str) -> InvalidInputError:
            return InvalidInputError("tableau", f"{self.name!r}: {why}")

        try:
            rows_ok = len(self.a) == len(self.c) - 1 and all(
                len(row) == i for i, row in enumerate(self.a, start=1)
            )
            shape_ok = bool(self.c) and rows_ok and len(self.b) == len(self.c)
        except TypeError:
            shape_ok = False
        if not shape_ok:
            raise bad("s stage times c, a row of i coefficients per stage i, s weights b")
        numbers = (*self.c, *(x for row in self.a for x in row), *self.b, self.b_denominator)
        if any(finite_real(x) is None for x in numbers) or self.b_denominator == 0:
            raise bad("coefficients must be finite real numbers, b_denominator non-zero")
        if self.c[0] != 0 or not set(self.c) <= {0.0, 0.5, 1.0}:
            raise bad(
                f"stage times must lie on the half-step grid (0, 1/2, 1; c[0] = 0), got {self.c}"
            )
        for i, row in enumerate(self.a, start=1):
            if not math.isclose(math.fsum(row), self.c[i], rel_tol=0.0, abs_tol=_CONSISTENCY):
                raise bad(f"row {i} of a sums to {math.fsum(row):g}, not c[{i}] = {self.c[i]:g}")
        if not math.isclose(
            math.fsum(self.b), self.b_denominator, rel_tol=_CONSISTENCY, abs_tol=0.0
        ):
            raise bad(f"the weights b sum to {math.fsum(self.b):g}, not b_denominator")
        if not (isinstance(self.order, int) and self.order >= 1):
            raise bad(f"order must be a positive integer, got {self.order!r}")

    @property
    def stages(self) -> int:
        """Dynamics evaluations per step."""
        return len(self.c)


_TABLEAUX: Registry[Tableau] = Registry("integrator", "method")
"""The plant integrators by name, in registration order (the first is the default)."""

_TABLEAUX.add(
    "rk4",
    Tableau(
        "rk4",
        c=(0.0, 0.5, 0.5, 1.0),
        a=((0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
        b=(1.0, 2.0, 2.0, 1.0),
        b_denominator=6.0,
        order=4,
        summary="classical Runge-Kutta 4 (4 constraintDynamics calls a step)",
    ),
)
_TABLEAUX.add(
    "rk3",
    Tableau(
        "rk3",
        c=(0.0, 0.5, 1.0),
        a=((0.5,), (-1.0, 2.0)),
        b=(1.0, 4.0, 1.0),
        b_denominator=6.0,
        order=3,
        summary="Kutta's third-order Runge-Kutta (3 constraintDynamics calls a step)",
    ),
)


class IntegratorTable(MutableMapping[str, Tableau]):
    """A live name → :class:`Tableau` view of the integrators' registry (what
    :data:`INTEGRATORS` is): it reads the registry on every access, so it never goes
    stale; assigning ``table[name] = tableau`` registers (replacing) and ``del table[name]``
    unregisters, through the registry's own checks."""

    def __getitem__(self, name: str) -> Tableau:
        if name not in _TABLEAUX:
            raise KeyError(name)
        return _TABLEAUX.get(name)

    def __setitem__(self, name: str, tableau: Tableau) -> None:
        if not (isinstance(tableau, Tableau) and tableau.name == name):
            raise InvalidInputError(
                "tableau", f"expected a Tableau named {name!r}, got {tableau!r}"
            )
        register_integrator(tableau, replace=True)

    def __delitem__(self, name: str) -> None:
        if name not in _TABLEAUX:
            raise KeyError(name)
        _TABLEAUX.remove(name)

    def __iter__(self) -> Iterator[str]:
        return iter(_TABLEAUX.names())

    def __len__(self) -> int:
        return len(_TABLEAUX)

    def __repr__(self) -> str:
        return repr(dict(_TABLEAUX.items()))


INTEGRATORS: MutableMapping[str, Tableau] = IntegratorTable()
"""The plant integrators by name (the first is the default; a live view of the registry):
classical Runge–Kutta 4, and Kutta's third order (three dynamics evaluations instead of
four; docs/PLANT.md has the error of each). :func:`register_integrator` adds one."""


METHODS = _TABLEAUX.names_view()
"""The registered integrators' names, in registration order (a live, read-only sequence:
a tableau registered later is among them)."""


def integrator_names() -> tuple[str, ...]:
    """The registered integrators' names, in registration order (the first is the
    default): read when asked, so a tableau registered later is among them."""
    return _TABLEAUX.names()


def register_integrator(tableau: Tableau, replace: bool = False) -> Tableau:
    """Make ``tableau`` a plant integrator, ``PlantConfig(method=tableau.name)`` on either
    backend (the compiled core takes its coefficients: no C++ to write).

    Raises:
        InvalidInputError: ``tableau`` is not a :class:`Tableau`, or its name is taken (and
            ``replace`` is false).
    """
    if not isinstance(tableau, Tableau):
        raise InvalidInputError("tableau", f"expected a Tableau, got {type(tableau).__name__}")
    return _TABLEAUX.add(tableau.name, tableau, replace=replace, argument="tableau")


def combine(coefficients: Sequence[float], terms: Sequence[np.ndarray]) -> np.ndarray:
    """``sum_j coefficients[j] * terms[j]`` in order, zero coefficients skipped (a tableau
    row on the stages' rates or accelerations; ``src/plant.cpp``'s ``combine`` forms the same
    sums); zeros where every coefficient is zero."""
    out = None
    for c, x in zip(coefficients, terms, strict=False):
        if c:
            out = c * x if out is None else out + c * x
    return np.zeros_like(terms[0]) if out is None else out


def integrator(name: str) -> Tableau:
    """The registered integrator ``name``.

    Raises:
        InvalidInputError: not a name in :data:`INTEGRATORS`.
    """
    return _TABLEAUX.get(name)
