"""itd_pin/model/mjcf_reader.py: ``load_mjcf`` read directly, the loops' anchor frames in
MuJoCo's convention (a connect's second anchor where the first sits at qpos0, a weld's
``relpose`` as w x y z) and the inputs it refuses. (tests/model/test_chain.py checks the
connect residual against MuJoCo's away from qpos0, and the chain built on it.)"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin.exceptions import InvalidInputError, UrdfLoopError
from itd_pin.model.mjcf_reader import load_mjcf
from tests.model.test_chain import FOUR_BAR_MJCF


def _write(tmp_path, text, name="m.xml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _world(clm, name):
    model = clm.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return data.oMf[model.getFrameId(name)]


def test_connect_anchors_meet_at_qpos0_and_the_actuators_are_read(tmp_path):
    clm, actuated = load_mjcf(_write(tmp_path, FOUR_BAR_MJCF))
    assert actuated == ["crank_hinge"]
    assert clm.model.nq == 3  # the root body fixed
    (loop,) = clm.loops
    assert loop.name == "coupler_rocker"
    a1, a2 = _world(clm, "coupler_rocker_anchor1"), _world(clm, "coupler_rocker_anchor2")
    # the anchor on the coupler: its frame (0 0 0.05 from the crank at qpos0) + (0.09 0 0.02)
    np.testing.assert_allclose(a1.translation, [0.09, 0.0, 0.07], atol=1e-15)
    np.testing.assert_allclose(a2.translation, a1.translation, atol=1e-15)
    free, _ = load_mjcf(_write(tmp_path, FOUR_BAR_MJCF, "free.xml"), root_joint="free_flyer")
    assert free.model.nq == 3 + 7


def test_a_weld_reads_relpose_as_w_x_y_z_or_takes_qpos0(tmp_path):
    """A quarter turn about y (w x y z = c 0 s 0): anchor1's frame on the rocker turned by
    [[0 0 1] [0 1 0] [-1 0 0]], placed at its pos and the anchor (in body2); no relpose:
    body2 in body1 at qpos0."""
    c = np.sqrt(0.5)
    weld = (
        f'<weld name="w" body1="rocker" body2="coupler" relpose="0.01 0 0.02 {c} 0 {c} 0" '
        'anchor="0.03 0 0"/>'
    )
    clm, _ = load_mjcf(_write(tmp_path, FOUR_BAR_MJCF.replace("</equality>", weld + "</equality>")))
    assert [loop.name for loop in clm.loops] == ["coupler_rocker", "w"]  # connects, then welds
    a1 = _world(clm, "w_anchor1")
    np.testing.assert_allclose(a1.rotation, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)
    # the rocker's frame at (0.1 0 0), unturned at qpos0, plus pos, plus the turned anchor
    np.testing.assert_allclose(a1.translation, [0.11, 0.0, 0.02 - 0.03], atol=1e-15)
    bare = FOUR_BAR_MJCF.replace("</equality>", '<weld body1="rocker" body2="coupler"/></equality>')
    clm, _ = load_mjcf(_write(tmp_path, bare, "bare.xml"))
    a1, a2 = _world(clm, "weld_0_anchor1"), _world(clm, "weld_0_anchor2")  # its default name
    np.testing.assert_allclose(a1.homogeneous, a2.homogeneous, atol=1e-15)  # closed at qpos0
    np.testing.assert_allclose(a2.translation, [0.0, 0.0, 0.05], atol=1e-15)  # the coupler's


@pytest.mark.parametrize(
    "equality, match",
    [
        ('<connect body1="coupler" body2="rocker" anchor="0 0 0" active="false"/>', "inactive"),
        ('<weld body1="rocker" relpose="0 0 0 1 0 0"/>', "relpose='0 0 0 1 0 0'.*7 finite"),
        ('<connect body1="coupler" body2="rocker" anchor="0 0 nan"/>', "3 finite"),
    ],
)
def test_equalities_it_refuses_name_the_element_and_its_line(tmp_path, equality, match):
    text = FOUR_BAR_MJCF.replace("</equality>", equality + "</equality>")
    path = _write(tmp_path, text)
    with pytest.raises(UrdfLoopError, match=match) as err:
        load_mjcf(path)
    line = text[: text.index(equality)].count("\n") + 1
    assert f"{path}:{line}: <" in str(err.value)  # the element's line (20)


def test_bad_files_and_arguments(tmp_path):
    with pytest.raises(InvalidInputError, match="not found"):
        load_mjcf(tmp_path / "none.xml")
    with pytest.raises(UrdfLoopError, match="not valid XML"):
        load_mjcf(_write(tmp_path, "<mujoco><worldbody>", "broken.xml"))
    with pytest.raises(InvalidInputError, match="root_joint"):
        load_mjcf(_write(tmp_path, FOUR_BAR_MJCF), root_joint="planar")
