"""What a URDF means beyond urdfdom's reading: joints without ``lower``/``upper`` are
unlimited, a reference assembly outside the actuators' limits is refused at load, and
unphysical inertias are refused naming the link and the file (issues 26 and 27)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from itd_pin import ClosedChain, StrokeLimitError
from itd_pin.exceptions import InertialError, UrdfLoopError
from itd_pin.model.urdf_inputs import check_inertials, unlimited_joints
from itd_pin.simulation.plant import Plant, PlantConfig

ZOO = Path(__file__).resolve().parents[1] / "data" / "example-parallel-robots"
ISO6D = ZOO / "5bar_linkage_iso6d"


def _edited(tmp_path: Path, edit) -> Path:
    """A copy of the iso6d five-bar folder with its URDF's XML edited by ``edit(root)``."""
    folder = tmp_path / "iso6d"
    shutil.copytree(ISO6D, folder)
    root = etree.parse(str(folder / "robot.urdf")).getroot()
    edit(root)
    (folder / "robot.urdf").write_bytes(etree.tostring(root))
    return folder


def _joint(root, name):
    return next(j for j in root.findall("joint") if j.get("name") == name)


def _inertial(root, link):
    return next(k for k in root.findall("link") if k.get("name") == link).find("inertial")


def test_joints_without_lower_and_upper_are_unlimited_and_the_plant_runs():
    """Before: StrokeLimitError one step in ('stroke is [0, 0]'); the file means no limit."""
    chain = ClosedChain.load(ISO6D)
    assert "mot1" in chain.clm.unlimited_joints and "mot2" in chain.clm.unlimited_joints
    assert np.all(np.isinf(chain.limits.position))
    plant = Plant(chain, PlantConfig(step=1e-3))
    run = plant.simulate(None, np.zeros(chain.n_actuated), 0.05, chain.q_reference, np.zeros(8))
    assert run.status == "ok" and run.time[-1] == pytest.approx(0.05)
    assert np.ptp(run.actuator_q, axis=0).max() > 1e-3  # it fell: the motors moved


def test_one_given_bound_keeps_the_files_limits(tmp_path):
    def edit(root):
        _joint(root, "mot1").find("limit").attrib.update({"lower": "-2", "upper": "2"})
        _joint(root, "mot2").find("limit").set("upper", "1")  # lower: urdfdom's 0

    folder = _edited(tmp_path, edit)
    xml = (folder / "robot.urdf").read_text()
    assert "mot1" not in unlimited_joints(xml) and "mot2" not in unlimited_joints(xml)
    chain = ClosedChain.load(folder, actuated=["mot1", "mot2"])
    np.testing.assert_array_equal(chain.limits.position, [[-2.0, 2.0], [0.0, 1.0]])


def test_a_reference_outside_a_joints_limits_is_refused_at_load(tmp_path):
    folder = _edited(
        tmp_path,
        lambda r: _joint(r, "mot1").find("limit").attrib.update({"lower": "1", "upper": "2"}),
    )
    with pytest.raises(
        StrokeLimitError, match=r"revolute joint `mot1` at q = [-0-9.e]+ rad"
    ) as err:
        ClosedChain.load(folder)
    assert err.value.actuator == "mot1" and err.value.stroke == (1.0, 2.0)
    assert "reference assembly" in str(err.value) and str(folder) in str(err.value)


@pytest.mark.parametrize(
    ("mass", "inertia", "reason"),
    [
        ("-2.0", None, "mass -2.0 kg"),
        ("nan", None, "mass nan kg"),
        ("inf", None, "mass inf kg"),
        ("1.0", {"ixx": "1", "iyy": "1", "izz": "-0.5"}, "not positive semi-definite"),
        ("1.0", {"ixx": "0.1", "iyy": "0.1", "izz": "0.5"}, "triangle inequality"),
        ("1.0", {"ixy": "nan"}, "must be finite"),
        ("0", None, "mass 0 with a rotational inertia"),
        ("one", None, "is not a number"),
    ],
)
def test_unphysical_inertials_are_refused_naming_link_and_file(
    tmp_path, capfd, mass, inertia, reason
):
    def edit(root):
        inertial = _inertial(root, "part_2")
        inertial.find("mass").set("value", mass)
        if inertia:
            inertial.find("inertia").attrib.update(inertia)

    folder = _edited(tmp_path, edit)
    with pytest.raises(InertialError, match=reason) as err:
        ClosedChain.load(folder)
    assert err.value.link == "part_2" and err.value.source == str(folder / "robot.urdf")
    assert isinstance(err.value, UrdfLoopError)
    assert "link 'part_2'" in str(err.value) and str(folder / "robot.urdf") in str(err.value)
    assert capfd.readouterr().err == ""  # refused before urdfdom prints anything


def test_the_loaders_urdf_path_checks_too(tmp_path):
    """A URDF with <loop>s (ClosedChain.from_urdf) goes through the same check."""
    xml = ClosedChain.example("five-bar").clm.xml
    root = etree.fromstring(xml.encode())
    link = next(k for k in root.findall("link") if k.find("inertial") is not None)
    link.find("inertial").find("mass").set("value", "-1")
    path = tmp_path / "bad.urdf"
    path.write_bytes(etree.tostring(root))
    with pytest.raises(InertialError, match=str(path)):
        ClosedChain.from_urdf(path, ["motor_0", "motor_1"])


def test_massless_and_point_links_are_physical():
    """The exporters' anchor frames (mass 0 or 1e-9, zero inertia) are accepted: all the
    zoo's URDFs pass."""
    for folder in sorted(p for p in ZOO.iterdir() if p.is_dir()):
        check_inertials((folder / "robot.urdf").read_text(), str(folder))


@pytest.mark.parametrize(
    ("inertial", "reason"),
    [
        ('<inertial pos="0 0 0.03" mass="-1" diaginertia="1e-4 1e-4 1e-4"/>', "mass"),  # read as 0
        ('<inertial pos="0 0 0.03" mass="0.1" diaginertia="1e-4 1e-4 5e-4"/>', "triangle"),
    ],
)
def test_an_mjcf_bodys_inertia_is_checked_too(tmp_path, inertial, reason):
    """MJCF goes through Pinocchio's reader; its bodies are checked on the built model."""
    from tests.model.test_chain import FOUR_BAR_MJCF

    text = FOUR_BAR_MJCF.replace(
        '<joint name="rocker_hinge" type="hinge" axis="0 1 0"/>',
        '<joint name="rocker_hinge" type="hinge" axis="0 1 0"/>' + inertial,
    ).replace('size="0.004" mass="0.03"/>', 'size="0.004" mass="0" contype="0"/>')
    path = tmp_path / "bad.xml"
    path.write_text(text)
    with pytest.raises(InertialError, match=reason) as err:
        ClosedChain.from_mjcf(path)
    assert err.value.link == "rocker" and err.value.source == str(path)
    (tmp_path / "good.xml").write_text(FOUR_BAR_MJCF)
    ClosedChain.from_mjcf(tmp_path / "good.xml")  # the file as it was: accepted


def test_the_batched_inertial_check_agrees_with_inertia_problem():
    """check_inertials' batch (urdf_inputs._all_physical) accepts a link exactly where
    :func:`inertia_problem` finds nothing: 4000 links drawn on and around each refusal's edge
    (a negative moment, the triangle inequality I1 + I2 >= I3 met with equality or broken by
    a few relative 1e-9, zero mass with and without inertia, a negative or non-finite mass),
    each alone and all of them in one batch."""
    from itd_pin.model.urdf_inputs import INERTIA_RTOL, _all_physical, inertia_problem

    rng = np.random.default_rng(7)

    def link(mass, t):
        inertia = " ".join(
            f'{k}="{float(t[i, j])!r}"'
            for k, (i, j) in zip(
                ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
                ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)),
                strict=True,
            )
        )
        inertial = f'<inertial><mass value="{mass!r}"/><inertia {inertia}/></inertial>'
        return etree.fromstring(f'<link name="l">{inertial}</link>')

    cases, accepted = [], 0
    for _ in range(4000):
        a, b = rng.uniform(0.0, 1.0, size=2)
        kind = rng.integers(5)
        edge = rng.choice([-3e-9, -1e-12, 0.0, 1e-12, 3e-9]) * INERTIA_RTOL / 1e-9
        if kind == 0:  # the triangle inequality's edge: c = a + b (+ a relative nudge)
            moments = np.array([a, b, (a + b) * (1.0 + edge)])
        elif kind == 1:  # a moment at or just below zero
            moments = np.array([edge * max(a, b), a, b])
        else:
            moments = rng.uniform(0.0, 1.0, size=3)
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        t = q @ np.diag(moments) @ q.T
        t = 0.5 * (t + t.T)
        mass = float(rng.choice([0.0, 1.0, 2.5, -1e-3, np.inf])) if kind == 4 else 1.0
        if kind == 4 and rng.random() < 0.3:
            t = np.zeros((3, 3))
        ok = inertia_problem(mass, t) is None
        assert _all_physical([link(mass, t)]) is ok, (mass, np.linalg.eigvalsh(t))
        cases.append((mass, t, ok))
        accepted += ok
    assert 0 < accepted < len(cases)  # both sides of the edge drawn
    good = [link(m, t) for m, t, ok in cases if ok]
    assert _all_physical(good)
    bad = next(link(m, t) for m, t, ok in cases if not ok)
    assert not _all_physical([*good[:50], bad, *good[50:100]])
