"""The feed-forward registry: names → factories of :class:`FeedForward` members.

Every name a controller, the CLI or an experiment accepts is looked up here, and
nowhere else: :func:`register` adds a member (for every robot, or for robots of some
types), :func:`names` lists what a robot offers, :func:`default_name` its default, and
:func:`build` is the one validation (a name this robot does not offer, or an object that
is no feed-forward, raises :class:`~itd_pin.exceptions.InvalidInputError`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from itd_pin._registry import Registry
from itd_pin.control.feedforward.protocol import FeedForward, is_feedforward
from itd_pin.exceptions import InvalidInputError

Factory = Callable[[object, object], FeedForward]
"""``factory(robot, config) -> FeedForward``: the member bound to the controller's robot
(as given to the controller) and its ``ControllerConfig`` (for options, e.g.
``identified``)."""


@dataclass(frozen=True)
class _Entry:
    factory: Factory
    robots: tuple[type, ...]
    feeds_forward: bool = True


_ENTRIES: Registry[_Entry] = Registry("feed-forward", "feedforward")
_DEFAULTS: dict[type, str] = {}


def register(
    name: str,
    factory: Factory,
    robots: type | tuple[type, ...] = object,
    default: bool = False,
    replace: bool = False,
    feeds_forward: bool = True,
) -> None:
    """Make ``name`` a feed-forward that robots of the types ``robots`` offer.

    Args:
        name: the member's name (a non-empty str; the CLI's ``--ff`` choice).
        factory: ``factory(robot, config) -> FeedForward``, e.g. the member's class.
        robots: the types (``isinstance``) of the robots that offer it; ``object``
            (the default): every robot the controller takes.
        default: make it the default of ``robots`` (``ControllerConfig(feedforward=None)``).
        replace: allow replacing a name already registered.
        feeds_forward: false for a member that feeds nothing forward but the gravity
            forces (``"none"``: the PD alone; :func:`feeds_forward`).

    Raises:
        InvalidInputError: an empty name, a factory that is not callable, or a name
            registered before (without ``replace``).
    """
    if not callable(factory):
        raise InvalidInputError("factory", f"expected a callable, got {type(factory).__name__}")
    types = robots if isinstance(robots, tuple) else (robots,)
    if not types or not all(isinstance(t, type) for t in types):
        raise InvalidInputError("robots", f"expected a type or a tuple of types, got {robots!r}")
    _ENTRIES.add(name, _Entry(factory, types, bool(feeds_forward)), replace)
    if default:
        for t in types:
            _DEFAULTS[t] = name


def unregister(name: str) -> None:
    """Remove ``name`` (and its default marks).

    Raises:
        InvalidInputError: ``name`` is not registered.
    """
    _ENTRIES.remove(name)
    for t in [t for t, n in _DEFAULTS.items() if n == name]:
        del _DEFAULTS[t]


def _offers(robot: object, types: tuple[type, ...]) -> bool:
    """Whether ``robot`` (an instance, or a class) is of one of ``types``."""
    return issubclass(robot, types) if isinstance(robot, type) else isinstance(robot, types)


def names(robot: object = None) -> tuple[str, ...]:
    """The feed-forward names ``robot`` (a robot, or its class) offers, in registration
    order (``None``: every registered name)."""
    entries = _ENTRIES.items()
    return tuple(name for name, e in entries if robot is None or _offers(robot, e.robots))


def feeds_forward(feedforward: str | FeedForward | None) -> bool:
    """Whether ``feedforward`` (a registered name, a member, or ``None``: the robot's
    default) feeds the dynamics forward, or only the gravity forces (``"none"``: the PD
    alone); a member says so by a ``feeds_forward`` attribute (default true).

    Raises:
        InvalidInputError: an unregistered name.
    """
    if feedforward is None:
        return True
    if isinstance(feedforward, str):
        return _ENTRIES.get(feedforward).feeds_forward
    return bool(getattr(feedforward, "feeds_forward", True))


def default_name(robot: object) -> str:
    """The name ``ControllerConfig(feedforward=None)`` picks for ``robot`` (a robot, or its
    class): the default of the most specific of its types (the class's method resolution
    order).

    Raises:
        InvalidInputError: no default is registered for it.
    """
    for t in (robot if isinstance(robot, type) else type(robot)).__mro__:
        if t in _DEFAULTS:
            return _DEFAULTS[t]
    raise InvalidInputError(
        "feedforward", f"no default feed-forward is registered for {type(robot).__name__}"
    )


def build(feedforward: str | FeedForward | None, robot: object, config: object) -> FeedForward:
    """The member ``feedforward`` names, bound to ``robot``: the one validation.

    Args:
        feedforward: a registered name ``robot`` offers, ``None`` (its
            :func:`default_name`), or a :class:`FeedForward` (returned as it is).
        robot: the controller's robot.
        config: the controller's ``ControllerConfig`` (passed to the factory).

    Raises:
        InvalidInputError: a name ``robot`` does not offer, or an object that is no
            :class:`FeedForward`.
    """
    if feedforward is None:
        feedforward = default_name(robot)
    if isinstance(feedforward, str):
        offered = names(robot)
        if feedforward not in offered:
            raise InvalidInputError(
                "feedforward",
                f"expected one of {offered} (what this robot offers; the default: "
                f"{default_name(robot)!r}), got {feedforward!r}",
            )
        member = _ENTRIES.get(feedforward).factory(robot, config)
    else:
        member = feedforward
    if not is_feedforward(member):
        raise InvalidInputError(
            "feedforward",
            "expected a registered name or a FeedForward (a str name, forces(tool, base) and "
            f"gravity(tool, base)), got {type(member).__name__}",
        )
    return member


__all__ = [
    "Factory",
    "build",
    "default_name",
    "feeds_forward",
    "names",
    "register",
    "unregister",
]
