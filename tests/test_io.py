"""Output files: atomic, through symlinks, umask-respecting, checked first, committed together."""

from __future__ import annotations

import os
import stat

import pytest

from itd_pin._io import OutputSet, check_output_path, write_json_atomic, write_text_atomic
from itd_pin.exceptions import ItdError, OutputPathError, OutputWriteError


def test_new_file_gets_the_umask_not_0600(tmp_path):
    old = os.umask(0o022)
    try:
        p = write_text_atomic(tmp_path / "a.txt", "x")
        assert stat.S_IMODE(p.stat().st_mode) == 0o644
        os.umask(0o027)
        q = write_text_atomic(tmp_path / "b.txt", "x")
        assert stat.S_IMODE(q.stat().st_mode) == 0o640
    finally:
        os.umask(old)


def test_replacing_a_file_keeps_its_permissions(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    p.chmod(0o600)
    write_text_atomic(p, "new")
    assert p.read_text() == "new" and stat.S_IMODE(p.stat().st_mode) == 0o600


def test_symlink_is_written_through_and_kept(tmp_path):
    target = tmp_path / "real" / "data.json"
    target.parent.mkdir()
    target.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    write_json_atomic(link, {"a": 1})
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text().strip().startswith("{") and '"a": 1' in target.read_text()
    assert not [f for f in target.parent.iterdir() if f.name.endswith(".tmp")]


@pytest.mark.parametrize("make", ["fifo", "dir", "device"])
def test_non_regular_targets_are_refused_and_left_alone(tmp_path, make):
    if make == "fifo":
        target = tmp_path / "pipe"
        os.mkfifo(target)
    elif make == "dir":
        target = tmp_path / "folder"
        target.mkdir()
    else:
        target = "/dev/full"
    before = os.stat(target).st_mode
    with pytest.raises(OutputPathError, match="--json"):
        check_output_path(target, "--json", "json")
    with pytest.raises(OutputPathError):
        write_text_atomic(target, "x")
    assert os.stat(target).st_mode == before  # still a FIFO / folder / device


def test_checks_name_the_flag_and_the_path(tmp_path):
    afile = tmp_path / "file"
    afile.write_text("")
    cases = [
        (afile / "x.json", "json", "is not a folder"),
        (tmp_path / "fig.xyz", "plot", "matplotlib cannot write .xyz"),
        (tmp_path / "fig", "plot", "without extension"),
        (afile, "dir", "not a folder"),
        ("-", "plot", "standard output"),
        ("/proc/itd-pin-test/x.json", "json", "cannot create files in /proc"),
    ]
    for path, kind, words in cases:
        with pytest.raises(OutputPathError) as exc:
            check_output_path(path, "--flag", kind)
        assert str(exc.value).startswith(f"--flag {path}") and words in str(exc.value)
    check_output_path(tmp_path / "new" / "deeper" / "fig.pdf", "--plot", "plot")
    check_output_path("-", "--json", "json", allow_stdout=True)
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_an_output_set_commits_together_or_not_at_all(tmp_path):
    out = tmp_path / "run" / "sub"
    keep = tmp_path / "keep.json"
    keep.write_text("user data")
    with pytest.raises(RuntimeError), OutputSet():
        write_text_atomic(out / "a.txt", "a")
        write_json_atomic(keep, {"replaced": True})
        assert not (out / "a.txt").exists() and keep.read_text() == "user data"  # staged
        raise RuntimeError("the run failed")
    assert not (tmp_path / "run").exists()  # folders this run created are gone
    assert keep.read_text() == "user data"  # nothing the user had is replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.json"]  # no temporary files
    with OutputSet():
        write_text_atomic(out / "a.txt", "a")
        write_text_atomic(out / "b.txt", "b")
    assert (out / "a.txt").read_text() == "a" and (out / "b.txt").read_text() == "b"


def test_a_write_failure_names_the_flag(tmp_path):
    outputs = OutputSet()
    outputs.expect("--out", tmp_path / "d", "dir")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "x").mkdir()
    with pytest.raises(ItdError, match=r"^--out .*x: exists and is a folder"), outputs:
        write_text_atomic(tmp_path / "d" / "x", "a")
    err = OutputWriteError("--json", "/some/path", OSError(28, "No space left on device"))
    assert str(err) == "--json /some/path: cannot write (No space left on device)"


def test_the_same_path_twice_is_refused(tmp_path):
    outputs = OutputSet()
    outputs.expect("--json", tmp_path / "a", "json")
    with pytest.raises(OutputPathError, match="also given as --json"):
        outputs.expect("--csv", tmp_path / "a", "text")


def test_stdout_documents_wait_for_the_commit(capsysbinary):
    with pytest.raises(RuntimeError), OutputSet():
        write_text_atomic("-", "partial")
        raise RuntimeError
    assert capsysbinary.readouterr().out == b""
    with OutputSet():
        write_text_atomic("-", "whole\n")
    assert capsysbinary.readouterr().out == b"whole\n"


def test_a_text_stdout_without_a_buffer_gets_the_documents(monkeypatch):
    """A notebook's or ``redirect_stdout``'s stdout has no binary buffer: the commit with no
    document must not touch it, a document for ``-`` arrives decoded, and the CLI runs."""
    import contextlib
    import io
    import json

    from itd_pin.cli import main

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        with OutputSet():
            pass
        with OutputSet():
            write_text_atomic("-", "whole ±\n")
        write_text_atomic("-", "direct\n")
    assert text.getvalue() == "whole ±\ndirect\n"
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        assert main(["simulate", "--duration", "0.01", "--json", "-"]) == 0
    assert json.loads(text.getvalue()[text.getvalue().index("{") :])["settings"]


def test_a_text_like_stdout_that_is_not_an_io_text_stream_gets_text():
    """A duck-typed text stream (a write(str) object, not an io.TextIOBase) gets str."""
    import contextlib

    class Sink:
        def __init__(self):
            self.parts = []

        def write(self, text):
            assert isinstance(text, str)
            self.parts.append(text)

        def flush(self):
            pass

    sink = Sink()
    with contextlib.redirect_stdout(sink):
        write_text_atomic("-", "doc\n")
    assert "".join(sink.parts) == "doc\n"
