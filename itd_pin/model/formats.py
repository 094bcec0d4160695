"""Robot description formats that :meth:`ClosedChain.load <itd_pin.model.chain.ClosedChain.load>`
reads, found in one registry.

A format is a :class:`ChainFormat`: a name, a description in the user's words (the CLI's
``--robot PATH`` help and errors list them), a test that a path holds it and the loader
that builds the chain. The three shipped formats (the extended-URDF folder, MJCF, a URDF
with ``<loop>`` elements: docs/LOOPS.md) are registered here, their loaders named as the
``ClosedChain`` constructors they are; :func:`register_format` adds another, and
``ClosedChain.load`` then reads it with no edit of the package. The module imports
neither the chain nor Pinocchio, so that the formats can be listed cheaply (a CLI's
``--help``).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from itd_pin._registry import Registry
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
            may be ``None`` where the format names its motors), or the name of the
            ``ClosedChain`` constructor that reads it (``"from_mjcf"``).
        tag: The marker that recognises it, for the error when no format matches
            (``"<robot>"``); empty for a format recognised by its path.
        needs_actuated: The format does not name its motors: ``actuated`` is required.
    """

    name: str
    description: str
    matches: Callable[[Path], bool]
    load: Callable[..., object] | str
    tag: str = ""
    needs_actuated: bool = False


_FORMATS: Registry[ChainFormat] = Registry("format", "fmt")


def register_format(fmt: ChainFormat, replace: bool = False) -> ChainFormat:
    """Add ``fmt`` to the registry (tried after the ones before it).

    Raises:
        InvalidInputError: ``fmt`` is not a :class:`ChainFormat`, or its name is taken
            (and ``replace`` is false).
    """
    if not isinstance(fmt, ChainFormat):
        raise InvalidInputError("fmt", f"expected a ChainFormat, got {type(fmt).__name__}")
    return _FORMATS.add(fmt.name, fmt, replace, argument="fmt")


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


register_format(
    ChainFormat(
        "extended-urdf",
        "an extended-URDF folder (robot.urdf + robot.yaml)",
        lambda p: p.is_dir() or p.suffix in (".yaml", ".yml"),
        "from_extended_urdf",
    )
)
register_format(
    ChainFormat(
        "mjcf", "an MJCF file", lambda p: "<mujoco" in file_head(p), "from_mjcf", "<mujoco>"
    )
)
register_format(
    ChainFormat(
        "urdf",
        "a URDF with <loop>s",
        lambda p: "<robot" in file_head(p),
        "from_urdf",
        "<robot>",
        needs_actuated=True,
    )
)

__all__ = [
    "ChainFormat",
    "chain_formats",
    "describe_formats",
    "detect_format",
    "file_head",
    "register_format",
]
