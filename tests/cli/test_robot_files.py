"""Options of a robot file on the command line: ``--spherical-named`` (issue 27) re-types an
extended URDF's revolute joints by name, the convention's naming rule."""

from __future__ import annotations

import shutil
from pathlib import Path

from itd_pin.cli import main

ZOO = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"


def test_spherical_named_re_types_the_joints_so_named(tmp_path, capsys):
    """Gepetto's iso3d five-bar with its passive joint ``free1`` renamed
    ``free1_spherical``: read as written, five revolute joints and mobility 2; with
    ``--spherical-named spherical`` that joint is spherical (two more passive freedoms:
    mobility 4 for the two motors)."""
    folder = tmp_path / "five"
    shutil.copytree(ZOO / "5bar_linkage_iso3d", folder)
    urdf = folder / "robot.urdf"
    urdf.write_text(urdf.read_text().replace('"free1"', '"free1_spherical"'))
    assert main(["summary", "--robot", str(folder), "--samples", "0"]) == 0
    plain = capsys.readouterr().out
    assert "[JointModelRZ x5]" in plain and "mobility = 2 " in plain
    argv = ["summary", "--robot", str(folder), "--samples", "0", "--spherical-named", "spherical"]
    assert main(argv) == 0
    typed = capsys.readouterr().out
    assert "[JointModelSpherical x1, JointModelRZ x4]" in typed and "mobility = 4 " in typed
