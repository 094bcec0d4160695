"""The plant's integrators: explicit Runge–Kutta tableaux on the half-step grid, by name.

``PlantConfig(method=name)`` picks one (``--integrator`` on the command line); the
Python plant runs any of them in their Lie-group (Munthe-Kaas) form
(:meth:`Plant.step <itd_pin.simulation.plant.Plant.step>`), and the compiled plant
receives a tableau's ``compiled_stages`` (``src/plant.cpp`` implements the two schemes
registered here, by their number of stages; a tableau without one runs on the Python
plant only). :func:`integrator` is the one validation of a name.

A tableau's coefficients are kept as small integers over a common denominator per row
so that the sums are formed in the order, and with the roundings, of the hand-written
schemes they replace: ``h * (a_i1 x_1 + a_i2 x_2 + ...)`` with zeros skipped, and
``(h / d) * (b_1 x_1 + b_2 x_2 + ...)`` for the weights.
"""

from __future__ import annotations

from dataclasses import dataclass

from itd_pin.exceptions import InvalidInputError


@dataclass(frozen=True, eq=False)
class Tableau:
    """An explicit Runge–Kutta scheme (Butcher tableau) whose stages lie on the plant's
    half-step grid.

    Attributes:
        name: the registry's key.
        c: (s,) stage times as fractions of the step: each 0, 1/2 or 1 (the grid's rows).
        a: (s - 1) rows: ``a[i - 1]`` the coefficients (length ``i``) of stage ``i``.
        b: (s,) weights, over ``b_denominator``.
        b_denominator: the weights' common denominator.
        order: the scheme's order (``tests/test_plant_method.py`` measures it).
        summary: one line for help texts.
        compiled_stages: the compiled core's scheme that is this tableau (its number of
            stages, ``src/plant.cpp``), or ``None``: the Python plant only.
    """

    name: str
    c: tuple[float, ...]
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    b_denominator: float
    order: int
    summary: str
    compiled_stages: int | None = None

    def __post_init__(self) -> None:
        rows_ok = len(self.a) == len(self.c) - 1 and all(
            len(row) == i for i, row in enumerate(self.a, start=1)
        )
        if not (self.c and self.c[0] == 0.0 and rows_ok and len(self.b) == len(self.c)):
            raise InvalidInputError(
                "tableau",
                f"{self.name!r}: c[0] = 0, a row of i coefficients per stage i, s weights",
            )
        if not set(self.c) <= {0.0, 0.5, 1.0}:
            raise InvalidInputError(
                "tableau",
                f"{self.name!r}: stage times must lie on the half-step grid, got {self.c}",
            )

    @property
    def stages(self) -> int:
        """Dynamics evaluations per step."""
        return len(self.c)


INTEGRATORS: dict[str, Tableau] = {
    "rk4": Tableau(
        "rk4",
        c=(0.0, 0.5, 0.5, 1.0),
        a=((0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
        b=(1.0, 2.0, 2.0, 1.0),
        b_denominator=6.0,
        order=4,
        summary="classical Runge-Kutta 4 (4 constraintDynamics calls a step)",
        compiled_stages=4,
    ),
    "rk3": Tableau(
        "rk3",
        c=(0.0, 0.5, 1.0),
        a=((0.5,), (-1.0, 2.0)),
        b=(1.0, 4.0, 1.0),
        b_denominator=6.0,
        order=3,
        summary="Kutta's third-order Runge-Kutta (3 constraintDynamics calls a step)",
        compiled_stages=3,
    ),
}
"""The plant integrators by name (the first is the default): classical Runge–Kutta 4, and
Kutta's third order (three dynamics evaluations instead of four; docs/PLANT.md has the
error of each)."""


def combine(coefficients, terms):
    """``sum_j coefficients[j] * terms[j]`` in order, zero coefficients skipped (a tableau
    row on the stages' rates or accelerations)."""
    out = None
    for c, x in zip(coefficients, terms, strict=False):
        if c:
            out = c * x if out is None else out + c * x
    return out


def integrator(name: str) -> Tableau:
    """The registered integrator ``name``.

    Raises:
        InvalidInputError: not a name in :data:`INTEGRATORS`.
    """
    if not (isinstance(name, str) and name in INTEGRATORS):
        raise InvalidInputError(
            "method", f"expected one of {', '.join(map(repr, INTEGRATORS))}, got {name!r}"
        )
    return INTEGRATORS[name]
