"""Re-typed joints of the extended URDF (``joint_name``/``joint_type``, issue 27)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from itd_pin import ClosedChain, UrdfLoopError
from itd_pin.exceptions import ItdWarning
from itd_pin.model.extended_urdf import load_extended_urdf

ZOO = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"


def _frames_at_neutral(model: pin.Model) -> dict[str, np.ndarray]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return {f.name: data.oMf[i].homogeneous for i, f in enumerate(model.frames)}


@pytest.mark.parametrize("name", ["battobot_6d", "digit_like_2legs", "digit_like_2legs_6D"])
def test_the_retyped_tree_is_the_urdfs_at_neutral(name):
    """Re-typing changes the joints' freedom, not the mechanism: at the neutral
    configuration every frame sits where the plain URDF puts it, and the mass is the same."""
    folder = ZOO / name
    plain = pin.buildModelFromUrdf(str(folder / "robot.urdf"))
    clm, _ = load_extended_urdf(folder)
    spec = yaml.safe_load((folder / "robot.yaml").read_text())
    before, after = _frames_at_neutral(plain), _frames_at_neutral(clm.model)
    kinds = dict(zip(spec["joint_name"], spec["joint_type"], strict=True))
    for frame, pose in before.items():
        if kinds.get(frame, "").startswith("UJOINT_"):  # its two halves carry it
            for axis in kinds[frame][-2:]:
                np.testing.assert_allclose(after[f"{frame}_{axis}"], pose, atol=1e-12)
        else:
            np.testing.assert_allclose(after[frame], pose, atol=1e-12)
    mass = sum(i.mass for i in plain.inertias)
    assert sum(i.mass for i in clm.model.inertias) == pytest.approx(mass, rel=1e-12)
    model = clm.model
    for joint, kind in kinds.items():
        if kind == "SPHERICAL":
            assert model.joints[model.getJointId(joint)].shortname() == "JointModelSpherical"
        elif kind == "FIXED":
            assert not model.existJointName(joint)
        else:
            a, b = kind[-2:]
            first = model.getJointId(f"{joint}_{a}")
            second = model.getJointId(f"{joint}_{b}")
            assert model.joints[first].shortname() == f"JointModelR{a}"
            assert model.joints[second].shortname() == f"JointModelR{b}"
            assert model.parents[second] == first
            # the body rides on the second half: the cross between them is massless
            body = plain.inertias[plain.getJointId(joint)]
            assert model.inertias[first].mass == 0.0
            assert model.inertias[second].mass == body.mass


def test_the_retyped_chains_are_fully_actuated():
    """With its spherical and universal joints battobot's 12 motors fix its 12 degrees of
    freedom (the plain URDF's revolute joints would lock the loops)."""
    chain = ClosedChain.load(ZOO / "battobot_6d")
    assert (chain.mobility, chain.n_actuated, chain.fully_actuated) == (12, 12, True)


def _with_yaml(tmp_path: Path, **keys) -> Path:
    folder = tmp_path / "bot"
    shutil.copytree(ZOO / "battobot_6d", folder)
    spec = yaml.safe_load((folder / "robot.yaml").read_text())
    spec.update(keys)
    (folder / "robot.yaml").write_text(yaml.safe_dump(spec))
    return folder


def test_an_unknown_type_is_refused_naming_it_and_the_file(tmp_path):
    spec = yaml.safe_load((ZOO / "battobot_6d" / "robot.yaml").read_text())
    types = list(spec["joint_type"])
    types[2] = "UJOINT_XX"
    folder = _with_yaml(tmp_path, joint_type=types)
    with pytest.raises(UrdfLoopError, match=r"joint_type\[2\] = 'UJOINT_XX'") as err:
        ClosedChain.load(folder)
    assert str(folder / "robot.yaml") in str(err.value)
    assert spec["joint_name"][2] in str(err.value)


def test_mismatched_lists_and_multi_dof_joints_are_refused(tmp_path):
    folder = _with_yaml(tmp_path, joint_type=["SPHERICAL"])
    with pytest.raises(UrdfLoopError, match="joint_name has 12 entries but joint_type 1"):
        ClosedChain.load(folder)
    folder = _with_yaml(tmp_path / "b", joint_name=["free_knee_left", "free_knee_left"],
                        joint_type=["SPHERICAL", "SPHERICAL"])  # fmt: skip
    with pytest.raises(UrdfLoopError, match="names a joint twice"):
        ClosedChain.load(folder)


def test_a_name_that_is_no_joint_is_skipped_with_a_warning():
    """Gepetto's disney_robot names 'left_spherical_free_foot'; its URDF spells the joint
    'left_sĥerical_free_foot'. Their loader skips the name; ours says so."""
    with pytest.warns(ItdWarning, match="left_spherical_free_foot"):
        chain = ClosedChain.load(ZOO / "disney_robot")
    assert (chain.mobility, chain.n_actuated) == (14, 12)


def test_spherical_by_name_follows_the_generators_naming_rule():
    """``spherical_named``: every revolute joint whose name contains the text becomes
    ``SPHERICAL`` (the convention's yaml generator's rule), of any axis; what the yaml
    re-types itself is kept, a prismatic joint so named is not a rotation and stays, an
    empty text is refused by the argument's name."""
    from itd_pin.exceptions import InvalidInputError
    from itd_pin.model.extended_urdf import spherical_by_name

    model = pin.Model()
    for name, joint in [
        ("a_spherical", pin.JointModelRZ()),
        ("b_spherical", pin.JointModelRevoluteUnaligned(np.array([0.6, 0.0, 0.8]))),
        ("c_spherical", pin.JointModelPZ()),
        ("d_spherical", pin.JointModelRX()),
        ("e", pin.JointModelRY()),
    ]:
        model.addJoint(0, joint, pin.SE3.Identity(), name)
    out = spherical_by_name(model, "spherical", {"d_spherical": "FIXED"})
    assert out == {"a_spherical": "SPHERICAL", "b_spherical": "SPHERICAL", "d_spherical": "FIXED"}
    with pytest.raises(InvalidInputError, match="spherical_named"):
        spherical_by_name(model, "", {})
