"""The command line's contract as a table (issue 26's battery): each case a command line,
the exit status it must give and a fragment its one stderr line must hold. Every case is
refused before any work is done, in one line (``itd-pin: error: ...``, file descriptor
2 captured: a C++ library's output counts), never an internal error."""

from __future__ import annotations

import shlex

import pytest

from itd_pin.cli import main

CASES = [
    # (case, command line, exit status, fragment of the one stderr line)
    ("nyquist of a sine", "simulate --frequency 600", 2, "--frequency: the base motion's 600 Hz"),
    ("nyquist on a chain", "simulate --robot gough-stewart --frequency 501", 2, "--frequency: "),
]


@pytest.mark.parametrize(
    "command, status, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_the_cli_contract(command, status, fragment, capfd):
    assert main(shlex.split(command)) == status
    err = capfd.readouterr().err
    assert err.startswith("itd-pin: error: ") and err.count("\n") == 1, err
    assert fragment in err, err
    assert "internal error" not in err
