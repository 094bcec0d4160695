"""One registry type for every family the toolkit looks members up in by name.

The families (feed-forward models, base sensings, plant integrators, robot file formats,
robots) each keep one :class:`Registry`: a name → member table in registration order,
whose :meth:`~Registry.add`, :meth:`~Registry.remove` and :meth:`~Registry.get` are the one
place that family's names are checked (a name that is empty, taken or unknown raises
:class:`~itd_pin.exceptions.InvalidInputError` naming the user's argument and the
registered choices). A family's public functions (``register``, ``names``, ...) are thin
wrappers that add what is the family's own (types, defaults, factories).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Generic, TypeVar

from itd_pin.exceptions import InvalidInputError

T = TypeVar("T")


class Registry(Generic[T]):
    """Named members of one family, in registration order.

    Args:
        family: what a member is, in the user's words (``"feed-forward"``, ``"robot"``):
            the errors say ``"feed-forward 'x' is not registered"``.
        argument: the argument name the lookup errors carry (``"feedforward"``,
            ``"method"``, ``"robot"``): the caller's, so the message names what the user
            typed.
    """

    def __init__(self, family: str, argument: str) -> None:
        self.family = family
        self.argument = argument
        self._members: dict[str, T] = {}

    def add(self, name: str, member: T, replace: bool = False, argument: str = "name") -> T:
        """Register ``member`` as ``name`` (after the ones before it) and return it.

        Args:
            name: a non-empty str.
            member: the family's entry (a factory, a dataclass, ...).
            replace: allow replacing a name registered before (it keeps its place).
            argument: the argument name an error carries (the family function's own).

        Raises:
            InvalidInputError: an empty or non-str ``name``, or a name registered before
                (without ``replace``).
        """
        if not isinstance(name, str) or not name:
            raise InvalidInputError(argument, f"expected a non-empty str name, got {name!r}")
        if name in self._members and not replace:
            raise InvalidInputError(
                argument,
                f"{self.family} {name!r} is registered already (replace=True replaces it)",
            )
        self._members[name] = member
        return member

    def remove(self, name: str) -> T:
        """Unregister ``name`` and return its member.

        Raises:
            InvalidInputError: ``name`` is not registered.
        """
        if not (isinstance(name, str) and name in self._members):
            raise InvalidInputError(
                "name",
                f"{self.family} {name!r} is not registered (registered: {self._choices()})",
            )
        return self._members.pop(name)

    def get(self, name: str, argument: str | None = None) -> T:
        """The member registered as ``name``.

        Raises:
            InvalidInputError: ``name`` is not registered (the message lists the names);
                it carries ``argument`` (default: the registry's).
        """
        member = self._members.get(name) if isinstance(name, str) else None
        if member is None:
            raise InvalidInputError(
                argument or self.argument, f"expected one of {self._choices()}, got {name!r}"
            )
        return member

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self._members)

    def names_view(self) -> NamesView:
        """The registered names as a live, read-only sequence: it reads the registry on
        every access, so a module constant built from it does not go stale when a member is
        registered later (``tuple(view)`` takes a snapshot)."""
        return NamesView(self)

    def values(self) -> tuple[T, ...]:
        """The registered members, in registration order."""
        return tuple(self._members.values())

    def items(self) -> tuple[tuple[str, T], ...]:
        """``(name, member)`` pairs, in registration order."""
        return tuple(self._members.items())

    def copy(self) -> Registry[T]:
        """A registry with the same family, argument and members (a scratch copy a test
        registers into and drops)."""
        twin: Registry[T] = Registry(self.family, self.argument)
        twin._members = dict(self._members)
        return twin

    def _choices(self) -> str:
        return ", ".join(map(repr, self._members)) or "none"

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._members

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(self._members))

    def __len__(self) -> int:
        return len(self._members)

    def __repr__(self) -> str:
        return f"Registry({self.family!r}: {self._choices()})"


class NamesView(Sequence[str]):
    """A live, read-only sequence of a :class:`Registry`'s names, in registration order
    (:meth:`Registry.names_view`); it compares equal to a tuple or list of the same names."""

    def __init__(self, registry: Registry) -> None:
        self._registry = registry

    def __getitem__(self, index: int | slice) -> str | tuple[str, ...]:  # type: ignore[override]
        return self._registry.names()[index]

    def __len__(self) -> int:
        return len(self._registry)

    def __contains__(self, name: object) -> bool:
        return name in self._registry

    def __eq__(self, other: object) -> bool:
        if isinstance(other, (NamesView, tuple, list)):
            return tuple(self) == tuple(other)
        return NotImplemented

    def __hash__(self) -> int:
        return id(self)

    def __repr__(self) -> str:
        return repr(self._registry.names())


__all__ = ["NamesView", "Registry"]
