"""``simulate --q-guess`` (the assembly branch of a chain) and ``simulate --tool csv
--tool-csv`` (a tool trajectory read from a file); their bad inputs are cases of
``test_contract.py``."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.cli import main
from itd_pin.simulation.loop import SimulationResult


def test_q_guess_starts_the_run_on_the_assembly_nearest_it(tmp_path):
    """The five-bar from ``--q-guess 0,1.5,0,-1.5`` (its elbows folded in) starts on the
    assembly the chain finds from that start, not on the neutral one: its actuators at
    the library's assembly from it (1e-9), its tool held there; a file of the values
    does the same."""
    from itd_pin.model.chain import AXES, ClosedChain

    guess = np.array([0.0, 1.5, 0.0, -1.5])
    c = ClosedChain.example("five-bar")
    want = ClosedChain(
        c.clm, c.actuated, c.root, c.tool, [AXES[i] for i in c.task_axes], q_guess=guess
    )
    runs = {}
    (tmp_path / "q.txt").write_text("# the five-bar's four joints\n0 1.5\n0 -1.5\n")
    for name, value in (("default", None), ("values", "0,1.5,0,-1.5"), ("file", "q.txt")):
        argv = ["simulate", "--robot", "five-bar", "--duration", "0.05"]
        argv += [] if value is None else ["--q-guess", str(tmp_path / value) if name == "file"
                                          else value]  # fmt: skip
        assert main([*argv, "--npz", str(tmp_path / f"{name}.npz")]) == 0
        runs[name] = SimulationResult.load_npz(tmp_path / f"{name}.npz")
    for name in ("values", "file"):
        np.testing.assert_allclose(
            runs[name].actuator_q[0], want.actuator_positions(want.q_reference), atol=1e-9
        )
        np.testing.assert_allclose(
            runs[name].tool_desired[0][:3, 3], want.tool_pose(want.q_reference)[:3, 3], atol=1e-12
        )
    assert np.abs(runs["default"].actuator_q[0] - runs["values"].actuator_q[0]).max() > 0.05


def _trajectory(path, t, x, y, z, quaternion=None):
    cols = [t, x, y, z] + ([] if quaternion is None else list(np.broadcast_to(
        quaternion, (t.size, 4)).T))  # fmt: skip
    header = "t,x,y,z" + ("" if quaternion is None else ",qx,qy,qz,qw")
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=header, comments="")


@pytest.mark.parametrize("robot", ["five-bar", "itd2"])
def test_the_tool_follows_its_trajectory_file(robot, tmp_path):
    """The desired tool motion is the file's (at its samples, 1e-12 m) and the loop follows
    it: a 5 mm x, 3 mm z motion of the five-bar (x z controlled, its orientation held) and
    of the ITD II (with its orientation, a turn about z), tracked to a fraction of it."""
    from itd_pin.cli._robot import registered

    entry = registered(robot)
    home = entry.tool_home(entry.system())
    t = np.arange(0.0, 0.41, 0.01)
    x = home[0, 3] + 0.005 * np.sin(2 * np.pi * 2 * t)
    z = home[2, 3] + 0.003 * (1 - np.cos(2 * np.pi * 2 * t))
    quaternion = None
    if robot == "itd2":
        import pinocchio as pin

        quaternion = pin.Quaternion(home[:3, :3]).coeffs()  # x y z w, the home orientation
    _trajectory(tmp_path / "tool.csv", t, x, np.full_like(t, home[1, 3]), z, quaternion)
    argv = ["simulate", "--robot", robot, "--tool", "csv", "--tool-csv", str(tmp_path / "tool.csv")]
    argv += ["--duration", "0.4", "--npz", str(tmp_path / "run.npz")]
    if robot == "itd2":
        argv += ["--stimulus", "none"]
    assert main(argv) == 0
    run = SimulationResult.load_npz(tmp_path / "run.npz")
    for k in (0, 100, 250, 400):  # the file's samples (every 10 ms) at the controller's 1 ms
        i = int(np.argmin(np.abs(run.time - k * 1e-3)))
        np.testing.assert_allclose(run.tool_desired[i][:3, 3], [x[k // 10], home[1, 3],
                                   z[k // 10]], atol=1e-12)  # fmt: skip
    err = np.linalg.norm(run.tool_in_world[:, :3, 3] - run.tool_desired[:, :3, 3], axis=1)
    assert err.max() < 0.1 * 0.005, err.max()  # followed to within a tenth of its 5 mm
