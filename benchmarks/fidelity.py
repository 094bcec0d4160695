"""Model-fidelity benchmark (issue 7): the feed-forward model ladder against an ideal and a
realistic plant. Same as ``itd-pin fidelity``; see ``itd_pin/experiments/fidelity.py``.

Usage: ``python benchmarks/fidelity.py [--out DIR] [--quick] [--json PATH] [--report PATH]``
"""

from __future__ import annotations

import sys

from itd_pin.cli import main

if __name__ == "__main__":
    sys.exit(main(["fidelity", *sys.argv[1:]]))
