"""Robot description formats that :meth:`ClosedChain.load <itd_pin.model.chain.ClosedChain.load>`
reads, found in one registry.

A format is a :class:`ChainFormat`: a name, a description in the user's words (the CLI's
``--robot PATH`` help and errors list them), a test that a path holds it and the loader
that builds the chain. :mod:`itd_pin.model.chain` registers the three it ships (the
extended-URDF folder, MJCF, a URDF with ``<loop>`` elements: docs/LOOPS.md) when it is
imported; :func:`register_format` adds another, and ``ClosedChain.load`` then reads it
with no edit of the package. The registry sits below the chain (it holds loaders, it
does not import them), so the chain's own constructors are its members.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from itd_pin.exceptions import InvalidInputError

HEAD_CHARS = 4096
"""How much of a file :func:`file_head` reads to recognise its format."""


@dataclass(frozen=True)
class ChainFormat:
    """One robot description format.

    Attributes:
        name: Short name (``"urdf"``, ``"mjcf"``, ``"extended-urdf"``).
        description: What the user points at, in their words ("a URDF with <loop>s").
        matches: ``matches(path) -> bool``: ``path`` (which may not exist) holds this format.
        load: ``load(path, actuated, root, **kwargs) -> ClosedChain`` (``actuated``
            may be ``None`` where the format names its motors).
        tag: The marker that recognises it, for the error when no format matches
            (``"<robot>"``); empty for a format recognised by its path.
    """

    name: str
    description: str
    matches: Callable[[Path], bool]
    load: Callable[..., object]
    tag: str = ""


_FORMATS: dict[str, ChainFormat] = {}


def register_format(fmt: ChainFormat, replace: bool = False) -> ChainFormat:
    """Add ``fmt`` to the registry (tried after the ones before it).

    Raises:
        InvalidInputError: ``fmt`` is not a :class:`ChainFormat`, or its name is taken
            (and ``replace`` is false).
    """
    if not isinstance(fmt, ChainFormat):
        raise InvalidInputError("fmt", f"expected a ChainFormat, got {type(fmt).__name__}")
    if fmt.name in _FORMATS and not replace:
        raise InvalidInputError("fmt", f"a format {fmt.name!r} is registered already")
    _FORMATS[fmt.name] = fmt
    return fmt


def chain_formats() -> tuple[ChainFormat, ...]:
    """The registered formats, in the order :func:`detect_format` tries them."""
    return tuple(_FORMATS.values())


def _phrase(items: list[str], conjunction: str) -> str:
    return items[0] if len(items) < 2 else f"{', '.join(items[:-1])} {conjunction} {items[-1]}"


def describe_formats(conjunction: str = "or") -> str:
    """The formats in the user's words, one phrase ("an extended-URDF folder ..., an MJCF
    file or a URDF with <loop>s")."""
    return _phrase([f.description for f in _FORMATS.values()], conjunction) if _FORMATS else ""


def file_head(path: Path) -> str:
    """The start of ``path`` as text (empty if it is not a readable file)."""
    if not path.is_file():
        return ""
    return path.read_text(encoding="utf-8", errors="replace")[:HEAD_CHARS]


def detect_format(path: str | os.PathLike) -> ChainFormat:
    """The first registered format that ``path`` holds.

    Raises:
        InvalidInputError: No such file or folder, or a file of none of the formats.
    """
    p = Path(path)
    for fmt in _FORMATS.values():
        if fmt.matches(p):
            return fmt
    if not p.is_file():
        raise InvalidInputError("path", f"no such file or folder: {p}")
    tagged = [f"{f.description} ({f.tag})" if f.tag else f.description for f in _FORMATS.values()]
    raise InvalidInputError("path", f"{p}: neither {_phrase(tagged, 'nor')}")


__all__ = [
    "ChainFormat",
    "chain_formats",
    "describe_formats",
    "detect_format",
    "file_head",
    "register_format",
]
