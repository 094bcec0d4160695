"""The design space: a family's bounded box of :class:`Parameter` s and the robot of each
point (:class:`Family`, :class:`Member`); the families themselves and their registry are
:mod:`itd_pin.design.families`."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain


@dataclass(frozen=True)
class Parameter:
    """One design parameter: a named coordinate of the design box.

    Attributes:
        name: identifier (``"strut_length"``).
        lower: smallest value, in ``unit``.
        upper: largest value, in ``unit`` (``lower < upper``).
        unit: ``"m"`` or ``"rad"``.
        doc: what it is, in a designer's words.
    """

    name: str
    lower: float
    upper: float
    unit: str
    doc: str

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lower) and np.isfinite(self.upper) and self.lower < self.upper):
            raise InvalidInputError(
                "lower",
                f"parameter {self.name!r}: expected finite lower < upper, got "
                f"[{self.lower!r}, {self.upper!r}] {self.unit}",
            )


@dataclass(frozen=True, eq=False)
class Member:
    """A family's robot at one design point: what the criteria need beyond its chain.

    Attributes:
        chain: the robot (hand-held root, its actuators and tool frame, its workspace).
        urdf: its URDF (with ``<loop>`` elements).
        tip_in_tool: (3,) [m] the working tip in the tool frame (the ITD II's drill tip;
            the tool frame's origin for the examples).
        length_scale_m: [m] the length that makes a twist's rotation rows commensurate
            with its translation rows (the platform joint circle's radius), for the
            conditioning of the closure-reduced Jacobian.
        strut_links: the links whose URDF cylinders are the struts (the clearances'
            capsules: the ITD II's struts, the Gough–Stewart's leg parts, the Delta's arms
            and forearm rods).
        housing_radius_m: [m] the radius of the housing's wall about the handle's axis that
            encloses the struts (the ITD II's), or ``None`` (no housing around them).
        controlled: what the loop's analysis and ``simulate()`` take as the robot: the ITD
            II's ``Robot`` (its closed-form control model, the shipped default) or ``None``
            (the chain itself, Pinocchio's closed-loop ID as the controller's model).
    """

    chain: ClosedChain
    urdf: str
    tip_in_tool: np.ndarray
    length_scale_m: float
    strut_links: tuple[str, ...] = ()
    housing_radius_m: float | None = None
    controlled: object | None = None

    @property
    def loop_robot(self) -> object:
        """The robot the loop's criteria analyse: :attr:`controlled`, else the chain."""
        return self.chain if self.controlled is None else self.controlled


class Family:
    """A parametrised family of robots: a bounded box of designs and the robot of each.

    Args:
        name: the family's registered name.
        parameters: its :class:`Parameter` s, in design-vector order.
        default: (n,) the shipped robot's design vector (inside the box).
        build: ``values -> Member`` (``values``: ``{parameter name: value}``).
        doc: one line on what the family is.
    """

    def __init__(
        self,
        name: str,
        parameters: Sequence[Parameter],
        default: Sequence[float],
        build: Callable[[dict[str, float]], Member],
        doc: str = "",
        outer: Sequence[Parameter] | None = None,
    ) -> None:
        self.name = name
        self.parameters = tuple(parameters)
        self._outer = self.parameters if outer is None else tuple(outer)
        self._default = np.array(default, dtype=float)
        self._build = build
        self.doc = doc

    # ------------------------------------------------------------------ box
    @property
    def names(self) -> tuple[str, ...]:
        """The parameters' names, in design-vector order."""
        return tuple(p.name for p in self.parameters)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)``: (n,) arrays of the box, in the parameters' units."""
        return (
            np.array([p.lower for p in self.parameters]),
            np.array([p.upper for p in self.parameters]),
        )

    def default(self) -> np.ndarray:
        """(n,) the shipped robot's design vector (a copy); inside the family's own box
        (a box narrowed by :meth:`with_bounds` may exclude it)."""
        return self._default.copy()

    def check(self, x: Sequence[float] | np.ndarray, argument: str = "x") -> np.ndarray:
        """``x`` as a float array, checked against the box.

        Raises:
            InvalidInputError: wrong length, a non-finite entry, or an entry outside its
                parameter's range (the message names the parameter, the value and the range).
        """
        try:
            arr = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(
                argument, f"expected {len(self.parameters)} numbers ({', '.join(self.names)})"
            ) from None
        if arr.shape != (len(self.parameters),):
            raise InvalidInputError(
                argument,
                f"expected {len(self.parameters)} values ({', '.join(self.names)}) for family "
                f"{self.name!r}, got shape {arr.shape}",
            )
        for value, p in zip(arr, self.parameters, strict=True):
            if not np.isfinite(value):
                raise InvalidInputError(argument, f"parameter {p.name!r} is {value} (not finite)")
            if not (p.lower <= value <= p.upper):
                raise InvalidInputError(
                    argument,
                    f"parameter {p.name!r} = {value:.6g} {p.unit} is outside its range "
                    f"[{p.lower:.6g}, {p.upper:.6g}] {p.unit}",
                )
        return arr

    def with_bounds(
        self,
        lower: Sequence[float] | np.ndarray | None = None,
        upper: Sequence[float] | np.ndarray | None = None,
    ) -> Family:
        """This family on a narrower box (the same robots; ``None`` keeps a side of this
        box), inside the family's own (registered) box.

        Raises:
            InvalidInputError: a side of the wrong length or not finite, outside the
                family's own range, or a parameter whose lower bound exceeds its upper one
                (an empty, inverted box): the message names the parameter and both values.
        """
        lo0, hi0 = self.bounds()
        lo = lo0 if lower is None else self._side(lower, "lower")
        hi = hi0 if upper is None else self._side(upper, "upper")
        params = []
        for p, outer, a, b in zip(self.parameters, self._outer, lo, hi, strict=True):
            if not a < b:
                raise InvalidInputError(
                    "lower",
                    f"parameter {p.name!r}: empty or inverted bounds, lower {a:.6g} {p.unit} "
                    f">= upper {b:.6g} {p.unit} (expected lower < upper within "
                    f"[{outer.lower:.6g}, {outer.upper:.6g}] {p.unit})",
                )
            for side, v in (("lower", a), ("upper", b)):
                if not (outer.lower <= v <= outer.upper):
                    raise InvalidInputError(
                        side,
                        f"parameter {p.name!r}: {side} bound {v:.6g} {p.unit} is outside the "
                        f"family's range [{outer.lower:.6g}, {outer.upper:.6g}] {p.unit}",
                    )
            params.append(dataclasses.replace(p, lower=float(a), upper=float(b)))
        return Family(self.name, params, self._default, self._build, self.doc, self._outer)

    def _side(self, values, argument: str) -> np.ndarray:
        try:
            arr = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(argument, f"expected {len(self.parameters)} numbers") from None
        if arr.shape != (len(self.parameters),) or not np.all(np.isfinite(arr)):
            raise InvalidInputError(
                argument,
                f"expected {len(self.parameters)} finite values ({', '.join(self.names)}), "
                f"got {np.array2string(np.atleast_1d(arr), precision=6)}",
            )
        return arr

    # --------------------------------------------------------------- robots
    def values(self, x: Sequence[float] | np.ndarray) -> dict[str, float]:
        """``{parameter name: value}`` of a design vector (checked by :meth:`check`)."""
        return dict(zip(self.names, map(float, self.check(x)), strict=True))

    def member(self, x: Sequence[float] | np.ndarray) -> Member:
        """The robot at ``x`` with what the criteria need (:class:`Member`).

        Raises:
            InvalidInputError: ``x`` is not in the box (:meth:`check`).
            InvalidParameterError: the geometry cannot be built (it does not assemble at
                home, or its actuators do not control every tool direction there).
        """
        return self._build(self.values(x))

    def robot(self, x: Sequence[float] | np.ndarray) -> ClosedChain:
        """The :class:`~itd_pin.model.chain.ClosedChain` of design ``x`` (hand-held root).

        Raises:
            InvalidInputError, InvalidParameterError: as :meth:`member`.
        """
        return self.member(x).chain

    def urdf(self, x: Sequence[float] | np.ndarray) -> str:
        """The URDF (with ``<loop>`` elements) of design ``x``."""
        return self.member(x).urdf

    def actuated(self, x: Sequence[float] | np.ndarray) -> list[str]:
        """The actuated joints' names of design ``x``, in actuator order."""
        return list(self.robot(x).actuated)

    @property
    def force_unit(self) -> str:
        """The unit of the family's actuator forces (``peak_force_N``): ``"N"`` for
        prismatic actuators (sliders, legs), ``"N m"`` for revolute ones (the Delta's
        motors), read from its default design's chain (:func:`force_unit`; kept)."""
        unit = self.__dict__.get("_force_unit")
        if unit is None:
            unit = self.__dict__["_force_unit"] = force_unit(self.robot(self._default))
        return unit

    def __repr__(self) -> str:
        return f"Family({self.name!r}, parameters={list(self.names)})"


def force_unit(chain: ClosedChain) -> str:
    """The unit of ``chain``'s actuator forces: ``"N"`` where every actuated joint is
    prismatic, ``"N m"`` where every one is revolute, ``"N or N m"`` for a mix (or for an
    actuated joint of another kind, a user family's multi-DOF one: its generalised forces
    mix both)."""
    units = {"prismatic": "N", "revolute": "N m"}
    kinds = {units.get(chain.joint_kind(a), "N or N m") for a in chain.actuated}
    return kinds.pop() if len(kinds) == 1 else "N or N m"


__all__ = ["Family", "Member", "Parameter", "force_unit"]
