"""File output: checked before the work, written atomically, committed together (and the
one check of an input file, :func:`check_input_path`: a plain file of bounded size).

Three layers, each usable alone:

* :func:`check_output_path` validates one output path *before* any work starts (the parent
  folder exists or can be created and is writable, the path is not a folder or a device, a plot
  has an extension matplotlib can write) and raises :class:`~itd_pin.exceptions.OutputPathError`
  naming the option and the path.
* :func:`write_bytes_atomic` (and the text / JSON wrappers) write one file through a temporary
  file in the target's folder and ``os.replace``: a symlink is written through to its target (the
  link stays), an existing device, FIFO or folder is refused, the new file gets the permissions
  of the file it replaces or ``0666 & ~umask`` (not ``mkstemp``'s ``0600``), ``"-"`` means
  standard output.
* :class:`OutputSet` makes a run's outputs appear together or not at all: inside ``with
  OutputSet():`` every atomic write is staged (written to its temporary file) and the renames
  happen only when the block ends without an exception; on an error or Ctrl-C the temporary
  files and every folder the run created are removed.

Using it in a command (the CLI does the ``OutputSet`` part for every command; see
``itd_pin.cli._common.output_option``)::

    outputs = OutputSet()
    outputs.expect("--json", args.json, "json")   # checked now, before the work
    outputs.expect("--plot", args.plot, "plot")
    with outputs:
        result = long_computation()
        write_json_atomic(args.json, result)      # staged
        save_figure_atomic(fig, args.plot)        # staged
    # both files now exist, or neither does
"""

from __future__ import annotations

import contextvars
import io
import json
import os
import signal
import stat
import sys
import tempfile
import threading
from pathlib import Path
from typing import IO

from itd_pin.exceptions import InvalidInputError, OutputPathError, OutputWriteError

#: Output kinds understood by :func:`check_output_path`.
KINDS = ("file", "json", "text", "plot", "dir")

_ACTIVE: contextvars.ContextVar[OutputSet | None] = contextvars.ContextVar(
    "itd_pin_output_set", default=None
)


MAX_INPUT_BYTES = 100_000_000
"""[B] the largest input file read (a recording, a robot file): 100 MB, about 1.2 million
rows of a base recording; a larger one is refused before it is read (a 2 GB file read whole
took 4-6 GB and 10-23 s)."""


def _size(size: float) -> str:
    return f"{size / 1e9:.3g} GB" if size >= 1e9 else f"{size / 1e6:.3g} MB"


def check_input_path(
    flag: str,
    path: str | os.PathLike,
    limit: int = MAX_INPUT_BYTES,
    folder: bool = False,
) -> Path:
    """An input ``path`` checked before it is read: it exists, is a regular file (or, with
    ``folder``, a folder, whose files are checked when read) and is at most ``limit``
    bytes (from ``os.stat``: nothing is read).

    Raises:
        InvalidInputError: About ``flag``: no such file, not a regular file, or too large.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InvalidInputError(flag, f"{path}: no such file") from None
    except OSError as exc:
        raise InvalidInputError(flag, f"{path}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode) and folder:
        return p
    if not stat.S_ISREG(st.st_mode):
        what = "a folder" if stat.S_ISDIR(st.st_mode) else _describe(st.st_mode)
        what = "" if what == "not a regular file" else f"{what}, "
        raise InvalidInputError(flag, f"{path}: {what}not a regular file")
    if st.st_size > limit:
        raise InvalidInputError(
            flag,
            f"{path} is {_size(st.st_size)}, larger than the {_size(limit)} an input file "
            "may be: refused before reading it (split or decimate it)",
        )
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def plot_formats() -> set[str]:
    """File extensions (lower case, no dot) matplotlib can write."""
    from matplotlib.backend_bases import FigureCanvasBase

    return set(FigureCanvasBase.get_supported_filetypes())


def _nearest_existing(path: Path) -> Path:
    p = path
    while not os.path.lexists(p):
        if p.parent == p:
            break
        p = p.parent
    return p


def _probe_writable(folder: Path) -> str | None:
    """Why files cannot be created in ``folder`` (None: they can). Tries for real: ``os.access``
    is wrong for root and for read-only mounts alike."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".itd-pin-probe.", dir=folder)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(tmp)
    return None


def check_output_path(
    path: str | os.PathLike, flag: str, kind: str = "file", allow_stdout: bool = False
) -> None:
    """Check that ``path`` can be written, before any work starts.

    Args:
        path: The output path as the user gave it (``"-"``: standard output).
        flag: The option or argument name used in the message (``"--json"``, ``"out_dir"``).
        kind: ``"file"``, ``"json"`` or ``"text"`` (a regular file), ``"plot"`` (a regular file
            with an extension matplotlib can write) or ``"dir"`` (a folder that may exist).
        allow_stdout: Whether ``"-"`` is accepted (one document written to standard output).

    Raises:
        OutputPathError: The path is a folder (or, for ``"dir"``, a file), a device or FIFO,
            its parent is a file, its folder is not writable or cannot be created, or a plot's
            extension is unknown.
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    text = os.fspath(path)
    if text == "-":
        if allow_stdout and kind != "dir":
            return
        raise OutputPathError(flag, "-", "standard output is not available for this option")
    if not text.strip():
        raise OutputPathError(flag, text, "empty path")
    p = Path(text).expanduser()
    if kind == "plot":
        ext = p.suffix.lower().lstrip(".")
        formats = plot_formats()
        if ext not in formats:
            raise OutputPathError(
                flag,
                text,
                f"matplotlib cannot write {'.' + ext if ext else 'a file without extension'};"
                f" use one of {', '.join('.' + f for f in sorted(formats))}",
            )
    target = Path(os.path.realpath(p))  # through symlinks, as the writer goes
    if os.path.lexists(target):
        st = os.stat(target)
        if kind == "dir":
            if not stat.S_ISDIR(st.st_mode):
                raise OutputPathError(flag, text, "exists and is not a folder")
            folder = target
        else:
            if stat.S_ISDIR(st.st_mode):
                raise OutputPathError(flag, text, "is a folder; give a file name")
            if not stat.S_ISREG(st.st_mode):
                raise OutputPathError(
                    flag, text, f"exists and is not a regular file ({_describe(st.st_mode)})"
                )
            folder = target.parent
    else:
        folder = target if kind == "dir" else target.parent
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise OutputPathError(flag, text, f"{existing} is not a folder")
    why = _probe_writable(existing)
    if why is not None:
        raise OutputPathError(flag, text, f"cannot create files in {existing} ({why})")


def _describe(mode: int) -> str:
    for test, name in (
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


class OutputSet:
    """A run's outputs, checked before the run and committed together after it.

    ``expect`` checks each output path at once (see :func:`check_output_path`) and remembers the
    option that named it, so that an error while writing names the option too. Inside ``with``,
    :func:`write_bytes_atomic` stages each file (written and fsynced under a temporary name in its
    target folder) and the block's end renames them all; an exception (Ctrl-C included) removes
    the temporary files and the folders the run created. Staging nests: an inner ``OutputSet``
    joins the outer one.

    Args:
        stdout: Stream for ``"-"``: text (written through its binary buffer where it has
            one) or binary (default: ``sys.stdout`` at commit time).
    """

    def __init__(self, stdout: IO | None = None) -> None:
        self._stdout = stdout
        self._flags: dict[Path, str] = {}
        self._staged: dict[Path, str] = {}  # target -> temporary file
        self._stdout_docs: list[bytes] = []
        self._created: list[Path] = []
        self._token = None
        self._outer: OutputSet | None = None

    def expect(
        self,
        flag: str,
        path: str | os.PathLike | None,
        kind: str = "file",
        allow_stdout: bool = False,
    ) -> None:
        """Check ``path`` (given by option ``flag``) now and remember it; ``None`` is skipped."""
        if path is None:
            return
        check_output_path(path, flag, kind, allow_stdout)
        if os.fspath(path) != "-":
            key = Path(os.path.realpath(Path(os.fspath(path)).expanduser()))
            if key in self._flags and kind != "dir":
                raise OutputPathError(flag, os.fspath(path), f"also given as {self._flags[key]}")
            self._flags[key] = flag

    def flag_for(self, path: Path) -> str | None:
        """The option that named ``path`` or one of its folders."""
        for p in (path, *path.parents):
            if p in self._flags:
                return self._flags[p]
        return self._outer.flag_for(path) if self._outer else None

    # staging, called by write_bytes_atomic
    def _stage(self, target: Path, tmp: str) -> None:
        old = self._staged.pop(target, None)
        if old is not None and os.path.exists(old):
            os.unlink(old)
        self._staged[target] = tmp

    def _makedirs(self, folder: Path) -> None:
        missing = []
        p = folder
        while not os.path.lexists(p):
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            try:
                d.mkdir()
            except FileExistsError:
                continue
            self._created.append(d)

    def __enter__(self) -> OutputSet:
        self._outer = _ACTIVE.get()
        self._token = _ACTIVE.set(self)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        _ACTIVE.reset(self._token)
        if self._outer is not None:  # hand everything to the enclosing set
            for target, tmp in self._staged.items():
                self._outer._stage(target, tmp)
            self._outer._stdout_docs += self._stdout_docs
            self._outer._created += self._created
            self._outer._flags = {**self._flags, **self._outer._flags}
            return
        if exc_type is None:
            self.commit()
        else:
            self.rollback()

    def commit(self) -> None:
        """Rename every staged file onto its target and write the standard-output documents;
        Ctrl-C is held back until the renames are done."""
        blocked = threading.current_thread() is threading.main_thread() and hasattr(
            signal, "pthread_sigmask"
        )
        if blocked:
            old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            staged, self._staged = self._staged, {}
            try:
                for target, tmp in staged.items():
                    os.replace(tmp, target)
            except OSError as exc:
                for tmp in staged.values():
                    if os.path.exists(tmp):
                        os.unlink(tmp)
                raise OutputWriteError(self.flag_for(target), str(target), exc) from None
            self._remove_empty_created()
        finally:
            if blocked:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
        if self._stdout_docs:
            _write_stdout(b"".join(self._stdout_docs), self._stdout)
        self._stdout_docs = []

    def rollback(self) -> None:
        """Remove the staged temporary files and the folders this run created."""
        for tmp in self._staged.values():
            if os.path.exists(tmp):
                os.unlink(tmp)
        self._staged = {}
        self._stdout_docs = []
        self._remove_empty_created()

    def _remove_empty_created(self) -> None:
        for d in sorted(self._created, key=lambda p: len(p.parts), reverse=True):
            try:
                d.rmdir()  # only if empty
            except OSError:
                pass
        self._created = []


def _write_stdout(data: bytes, stream: IO | None = None) -> None:
    """``data`` to ``stream`` (default: ``sys.stdout`` now): through a text stream's binary
    buffer where it has one; any other stream that is not a binary one (a notebook's,
    ``redirect_stdout``'s) gets it decoded as UTF-8; a binary stream gets the bytes."""
    target = stream if stream is not None else sys.stdout
    binary = getattr(target, "buffer", None)
    if binary is None and not isinstance(target, (io.RawIOBase, io.BufferedIOBase)):
        target.write(data.decode("utf-8"))
        target.flush()
        return
    out = binary if binary is not None else target
    out.write(data)
    out.flush()


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    The bytes go to a unique temporary file in the target's folder (created if missing), are
    fsynced, get the permissions of the file they replace (a new file: ``0666 & ~umask``) and
    are renamed onto the target; inside an :class:`OutputSet` the rename waits for the set's
    commit. A symlink is written through (its target is replaced, the link kept). ``"-"`` writes
    to standard output.

    Returns:
        The resolved path written (``Path("-")`` for standard output).

    Raises:
        OutputPathError: The target exists and is a folder, device, FIFO or socket.
        OutputWriteError: The operating system refused (read-only folder, disk full, ...).
    """
    out = open_atomic(path)
    with out as fh:
        fh.write(data)
    return out.target


class open_atomic:
    """``with open_atomic(path) as fh:`` a binary file to write ``path`` incrementally, as
    :func:`write_bytes_atomic` writes it whole: the bytes go to a temporary file beside the
    target, which replaces the target when the block ends without an exception (inside an
    :class:`OutputSet`, at its commit); on an exception (a failure, Ctrl-C) the temporary
    file is removed and an existing target is left as it was. ``"-"``: the bytes are
    collected and written to standard output at the end. Its ``target``: the resolved
    path written (``Path("-")``).

    Raises:
        OutputPathError: The target exists and is a folder, device, FIFO or socket.
        OutputWriteError: The operating system refused (read-only folder, disk full, ...).
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = path
        self._fh: IO | None = None
        self._tmp: str | None = None
        self.target: Path | None = None

    def __enter__(self) -> IO:
        self._active = active = _ACTIVE.get()
        self._flag = None
        if os.fspath(self.path) == "-":
            self._fh = io.BytesIO()
            self.target = Path("-")
            return self._fh
        target = self._target = Path(os.path.realpath(Path(self.path).expanduser()))
        self._flag = active.flag_for(target) if active is not None else None
        self._mode = None
        if os.path.lexists(target):
            st = os.stat(target)
            if not stat.S_ISREG(st.st_mode):
                what = "is a folder" if stat.S_ISDIR(st.st_mode) else _describe(st.st_mode)
                raise OutputPathError(
                    self._flag or "path", os.fspath(self.path), f"exists and {what}"
                )
            self._mode = stat.S_IMODE(st.st_mode)
        try:
            if active is not None:
                active._makedirs(target.parent)
            else:
                target.parent.mkdir(parents=True, exist_ok=True)
            fd, self._tmp = tempfile.mkstemp(
                prefix=f".{target.name}.", suffix=".tmp", dir=target.parent
            )
            self._fh = os.fdopen(fd, "wb")
        except BaseException as exc:
            self._discard()
            self._raise(exc)
        self.target = target
        return self._fh

    def __exit__(self, exc_type, exc, tb) -> None:
        fh, active = self._fh, self._active
        if isinstance(fh, io.BytesIO):
            if exc_type is None:
                data = fh.getvalue()
                if active is not None:
                    active._stdout_docs.append(data)
                else:
                    _write_stdout(data)
            return
        if exc_type is not None:
            self._discard()
            if isinstance(exc, OSError):  # the write refused (disk full, ...)
                self._raise(exc)
            return
        try:
            fh.flush()
            os.fchmod(fh.fileno(), self._mode if self._mode is not None else 0o666 & ~_umask())
            os.fsync(fh.fileno())
            fh.close()
            if active is not None:
                active._stage(self._target, self._tmp)
            else:
                os.replace(self._tmp, self._target)
        except BaseException as err:
            self._discard()
            self._raise(err)

    def _discard(self) -> None:
        """Close and remove the temporary file (the target untouched)."""
        if self._fh is not None and not self._fh.closed:
            try:
                self._fh.close()
            except OSError:
                pass
        if self._tmp is not None and os.path.exists(self._tmp):
            os.unlink(self._tmp)

    def _raise(self, exc: BaseException):
        """An OS error as :class:`OutputWriteError` naming the flag and the path, else as is."""
        if isinstance(exc, OSError):
            raise OutputWriteError(self._flag, os.fspath(self.path), exc) from None
        raise exc


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`write_bytes_atomic`)."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def jsonable(obj: object) -> object:
    """``obj`` with numpy scalars as Python numbers, non-finite floats as ``None`` (JSON's
    ``null``), tuples as lists and keys as strings, recursively: what results files hold."""
    import numpy as np  # here, not at the top: the CLI imports this module before numpy

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not np.isfinite(obj) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_json_atomic(path: str | os.PathLike, obj: object) -> Path:
    """Write ``obj`` as indented JSON, atomically (see :func:`write_text_atomic`)."""
    return write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")
