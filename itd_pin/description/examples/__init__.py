"""Three example parallel robots, each generated from a frozen, validated parameter set.

* :class:`GoughStewartParams` — a 6-UPS Gough–Stewart platform on a hand-held
  base (the layout of hand-held micromanipulators such as Micron's 6-DOF
  version): universal joint on the base, actuated prismatic leg, spherical
  joint on the platform;
* :class:`DeltaParams` — a 3-DOF Delta: three actuated revolute arms on a
  fixed base, parallelogram forearms (two rods each, universal joint at the
  elbow, spherical joint at the platform);
* :class:`FiveBarParams` — a planar 2-DOF five-bar on a fixed base (its one
  loop closed by a 3-D point constraint: one redundant row).

Every joint's zero is the home assembly (joint origins carry the home
orientations; the platforms' floating joints sit at their home poses), so
``pin.neutral`` is an exact assembly. Each robot is one module here (its parameters, generator and
:class:`~itd_pin.description.examples.spec.ExampleSpec`). The URDFs (lxml, ``<loop>`` elements as
in :mod:`itd_pin.robots.itd2.urdf`) are committed under ``urdf/``; a test
fails when they drift (``itd-pin urdf --robot NAME --out urdf/NAME.urdf``
regenerates them). The numbers are plausible designs, not published robots.
"""

from __future__ import annotations

from collections.abc import Callable

from itd_pin.description.examples.delta import DeltaParams, delta_spec, delta_urdf
from itd_pin.description.examples.five_bar import FiveBarParams, five_bar_spec, five_bar_urdf
from itd_pin.description.examples.gough_stewart import (
    GoughStewartParams,
    gough_stewart_spec,
    gough_stewart_urdf,
)
from itd_pin.description.examples.spec import ExampleSpec
from itd_pin.exceptions import InvalidInputError

_MEMBERS: dict[str, tuple[Callable[[], str], Callable[[], ExampleSpec]]] = {
    "gough-stewart": (gough_stewart_urdf, gough_stewart_spec),
    "delta": (delta_urdf, delta_spec),
    "five-bar": (five_bar_urdf, five_bar_spec),
}

EXAMPLES: tuple[str, ...] = tuple(_MEMBERS)
"""Names accepted by :func:`example_spec` and ``ClosedChain.example``."""


def _member(name: str) -> tuple[Callable[[], str], Callable[[], ExampleSpec]]:
    if name not in _MEMBERS:
        raise InvalidInputError("name", f"no example robot {name!r}; choose one of {EXAMPLES}")
    return _MEMBERS[name]


def example_urdf(name: str) -> str:
    """The generated URDF of an example robot (:data:`EXAMPLES`).

    Raises:
        InvalidInputError: ``name`` is not one of :data:`EXAMPLES`.
    """
    return _member(name)[0]()


def example_spec(name: str) -> ExampleSpec:
    """The URDF, actuated joints, root, tool and workspace of an example robot.

    Raises:
        InvalidInputError: ``name`` is not one of :data:`EXAMPLES`.
    """
    return _member(name)[1]()


__all__ = [
    "EXAMPLES",
    "DeltaParams",
    "ExampleSpec",
    "FiveBarParams",
    "GoughStewartParams",
    "delta_spec",
    "delta_urdf",
    "example_spec",
    "example_urdf",
    "five_bar_spec",
    "five_bar_urdf",
    "gough_stewart_spec",
    "gough_stewart_urdf",
]
