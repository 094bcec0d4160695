"""``python -m itd_pin.cli``: the ``itd-pin`` command."""

from itd_pin.cli import main

raise SystemExit(main())
