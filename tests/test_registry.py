"""The robot registry (itd_pin.registry) and the file formats (itd_pin.model.formats):
every registered robot's facts agree with the chain it builds; a robot and a format
join by registration alone; the ITD II registers itself from the robot layer."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import itd_pin.robots  # noqa: F401  (registers the ITD II)
from itd_pin import registry
from itd_pin._registry import Registry
from itd_pin.description import examples
from itd_pin.exceptions import InvalidInputError
from itd_pin.model import formats
from itd_pin.model.chain import ClosedChain
from itd_pin.robots.itd2.robot import Robot


@pytest.fixture
def scratch_registries(monkeypatch):
    """Registrations made in a test vanish after it."""
    monkeypatch.setattr(registry, "_ROBOTS", registry._ROBOTS.copy())
    monkeypatch.setattr(formats, "_FORMATS", formats._FORMATS.copy())


def test_the_shipped_robots_are_registered():
    assert set(registry.robot_names()) == {*examples.EXAMPLES, "itd2"}


@pytest.mark.parametrize("name", [*examples.EXAMPLES, "itd2"])
def test_an_entrys_facts_agree_with_its_chain(name):
    """Hand-held exactly when the chain's root is free; the default feed-forward is one
    the control model offers; the home pose is the tool's at the reference assembly."""
    entry = registry.robot_entry(name)
    system = entry.system()
    chain = entry.chain(system)
    assert isinstance(chain, ClosedChain)
    assert entry.hand_held == (chain.root == "free")
    offered = entry.feedforward_models(system)
    assert entry.default_feedforward(system) in offered and "none" in offered
    home = entry.tool_home(system)
    assert home.shape == (4, 4)
    np.testing.assert_allclose(chain.tool_pose(chain.q_reference), home, atol=1e-9)


@pytest.mark.parametrize("name", examples.EXAMPLES)
def test_an_example_entry_is_the_shipped_example(name):
    entry = registry.robot_entry(name)
    chain, shipped = entry.chain(), ClosedChain.example(name)
    assert (chain.source, chain.actuated, chain.root, chain.tool_frame, chain.task_axes) == (
        shipped.source,
        shipped.actuated,
        shipped.root,
        shipped.tool_frame,
        shipped.task_axes,
    )
    assert entry.urdf_text() == examples.example_urdf(name)
    assert entry.default_feedforward() == "pinocchio" and entry.variants == ()


def test_the_itd2_entry_is_the_robot_with_its_closed_forms():
    entry = registry.robot_entry("itd2")
    robot = entry.system()
    assert isinstance(robot, Robot)
    assert entry.default_feedforward(robot) == "closed_form"
    np.testing.assert_array_equal(entry.tool_home(robot), robot.params.tool_home_in_base)
    assert entry.urdf_text() == robot.urdf_string("distributed")
    assert entry.urdf_text("lumped") == robot.urdf_string("lumped")
    with pytest.raises(InvalidInputError, match=r"'variant'.*offers the strut models .*rigid"):
        entry.urdf_text("rigid")
    assert entry.variants == ("distributed", "lumped") and entry.variant() == "distributed"


def test_the_strut_model_names_are_deprecated_aliases_of_the_variants():
    """``strut_models``, ``strut_model()``, ``urdf_text(strut_model=)`` and
    ``RobotEntry(strut_models=)`` still work and warn, naming the new name."""
    entry = registry.robot_entry("itd2")
    with pytest.warns(DeprecationWarning, match="variants"):
        assert entry.strut_models == entry.variants
    with pytest.warns(DeprecationWarning, match=r"variant\(\)"):
        assert entry.strut_model("lumped") == entry.variant("lumped") == "lumped"
    with pytest.warns(DeprecationWarning, match="pass the variant"):
        assert entry.urdf_text(strut_model="lumped") == entry.urdf_text("lumped")
    with pytest.warns(DeprecationWarning, match="variants="):
        old = registry.RobotEntry("x", "x", lambda: None, False, strut_models=("a", "b"))
    assert old.variants == ("a", "b") and old.variant() == "a"


def test_an_example_entry_reads_its_root_from_its_spec_when_asked():
    """Whether an example is hand-held is its spec's ``root`` (one source), read when first
    asked, not when the registry is imported."""
    calls = []
    entry = registry.RobotEntry("x", "x", lambda: None, lambda: calls.append(1) or True)
    assert calls == []
    assert entry.hand_held and entry.hand_held and calls == [1]
    for name in examples.EXAMPLES:
        spec = examples.example_spec(name)
        assert registry.robot_entry(name).hand_held == (spec.root == "free")


def test_the_core_registers_no_itd_robot_and_the_robot_layer_does():
    """``import itd_pin.registry`` alone knows the examples only: the ITD II joins when the
    robot layer is imported (the core does not import it); both cheaply (no Pinocchio,
    no chain, no module of the ITD II)."""
    code = (
        "import sys\nfrom itd_pin import registry\nprint(registry.robot_names())\n"
        "print(any(m.startswith('itd_pin.robots') for m in sys.modules))\n"
        "import itd_pin.robots\nprint(registry.robot_names())\n"
        "heavy = ('pinocchio', 'itd_pin.model.chain', 'itd_pin.robots.itd2', 'lxml')\n"
        "print(sorted(m for m in sys.modules if m.startswith(heavy)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout.splitlines()
    assert out == [
        repr(tuple(examples.EXAMPLES)),
        "False",
        repr((*examples.EXAMPLES, "itd2")),
        "[]",
    ]


def test_resolve_robot_takes_a_name_or_a_path(tmp_path):
    assert registry.resolve_robot("delta") is registry.robot_entry("delta")
    urdf = tmp_path / "five.urdf"
    urdf.write_text(examples.five_bar_urdf())
    entry = registry.resolve_robot(
        str(urdf), actuated=["motor_0", "motor_1"], tool="end_effector", task_axes=["x", "z"]
    )
    assert entry.name == str(urdf) and not entry.hand_held
    chain = entry.chain()
    assert chain.actuated == ("motor_0", "motor_1") and chain.task_axes == (0, 2)
    assert entry.system() is chain  # loaded once, when resolved
    with pytest.raises(InvalidInputError, match="actuated"):
        registry.resolve_robot(str(urdf))  # a URDF names no motors: refused now
    with pytest.raises(InvalidInputError) as err:
        registry.resolve_robot(str(tmp_path / "nowhere.urdf"))
    message = str(err.value)
    for word in (*registry.robot_names(), "MJCF", "extended-URDF", "<loop>"):
        assert word in message, word
    with pytest.raises(InvalidInputError, match="no robot 'hexapod'; choose one of"):
        registry.robot_entry("hexapod")


def test_a_robot_joins_by_registration_alone(scratch_registries):
    entry = registry.RobotEntry(
        "my-five-bar",
        "a five-bar of my own",
        lambda: ClosedChain.example("five-bar"),
        hand_held=False,
    )
    assert registry.register_robot(entry) is entry
    assert registry.robot_names()[-1] == "my-five-bar"
    assert registry.resolve_robot("my-five-bar").chain().mobility == 2
    with pytest.raises(InvalidInputError, match="registered already"):
        registry.register_robot(entry)
    registry.register_robot(entry, replace=True)
    with pytest.raises(InvalidInputError, match="no generated URDF"):
        entry.urdf_text()
    with pytest.raises(InvalidInputError, match="RobotEntry"):
        registry.register_robot("five-bar")
    with pytest.raises(InvalidInputError, match="build"):
        registry.RobotEntry("x", "x", None, hand_held=False)


def test_a_format_joins_by_registration_alone(scratch_registries, tmp_path):
    """A new format (a file naming a shipped example) is read by ``ClosedChain.load``
    and listed in the formats' description, without an edit of the package."""
    fmt = formats.ChainFormat(
        "example-name",
        "a .example file naming a shipped robot",
        lambda p: p.suffix == ".example",
        lambda p, actuated, root, **kw: ClosedChain.example(p.read_text().strip()),
    )
    formats.register_format(fmt)
    path = tmp_path / "mine.example"
    path.write_text("delta\n")
    assert ClosedChain.load(path).source == "example 'delta'"
    assert formats.detect_format(path) is fmt
    assert formats.describe_formats().endswith("or a .example file naming a shipped robot")
    with pytest.raises(InvalidInputError, match="registered already"):
        formats.register_format(fmt)


def test_detect_format_recognises_each_shipped_format_and_refuses_the_rest(tmp_path):
    urdf, mjcf, other = tmp_path / "a.urdf", tmp_path / "a.xml", tmp_path / "a.txt"
    urdf.write_text(examples.five_bar_urdf())
    mjcf.write_text("<mujoco model='x'/>")
    other.write_text("hello")
    assert [formats.detect_format(p).name for p in (tmp_path, urdf, mjcf)] == [
        "extended-urdf",
        "urdf",
        "mjcf",
    ]
    with pytest.raises(InvalidInputError, match="no such file or folder"):
        formats.detect_format(tmp_path / "missing.urdf")
    with pytest.raises(InvalidInputError, match=r"a\.txt: neither .*\(<mujoco>\).*\(<robot>\)"):
        formats.detect_format(other)


def test_the_shared_registry_keeps_order_and_says_what_was_wrong():
    """``itd_pin._registry.Registry``: names in registration order (a replaced name keeps
    its place), and each refusal a typed error naming the caller's argument and the
    registered choices."""
    reg = Registry("widget", "widget")
    reg.add("b", 1)
    reg.add("a", 2)
    reg.add("b", 3, replace=True)
    assert reg.names() == ("b", "a") and reg.values() == (3, 2) and reg.get("a") == 2
    assert "a" in reg and 5 not in reg and len(reg) == 2 and list(reg) == ["b", "a"]
    with pytest.raises(
        InvalidInputError, match=r"^invalid argument 'name': widget 'a' is registered already"
    ):
        reg.add("a", 4)
    assert reg.get("a") == 2
    for bad in ("", None, 3):
        with pytest.raises(InvalidInputError, match="expected a non-empty str name"):
            reg.add(bad, 4)
    with pytest.raises(
        InvalidInputError, match=r"^invalid argument 'kind': expected one of 'b', 'a', got 'c'"
    ):
        reg.get("c", argument="kind")
    with pytest.raises(InvalidInputError, match=r"^invalid argument 'widget': expected one of"):
        reg.get(["a"])
    twin = reg.copy()
    twin.add("c", 5)
    assert reg.remove("a") == 2 and reg.names() == ("b",) and twin.names() == ("b", "a", "c")
    with pytest.raises(
        InvalidInputError, match=r"widget 'a' is not registered \(registered: 'b'\)"
    ):
        reg.remove("a")


def test_every_family_keeps_its_members_in_the_one_registry_type():
    """Feed-forward models, base sensings, robots and file formats are each one
    ``Registry``: a taken name is refused the same way in every family."""
    from itd_pin.control.feedforward import registry as feedforward
    from itd_pin.control.sensing import registry as sensing

    tables = {
        feedforward._ENTRIES: lambda: feedforward.register("pinocchio", lambda r, c: None),
        sensing._MEMBERS: lambda: sensing.register_base_sensing("ideal", lambda *a: None),
        registry._ROBOTS: lambda: registry.register_robot(registry.robot_entry("delta")),
        formats._FORMATS: lambda: formats.register_format(formats.chain_formats()[0]),
    }
    for table, register_again in tables.items():
        assert isinstance(table, Registry)
        before = table.items()
        with pytest.raises(InvalidInputError, match=r"is registered already \(replace=True"):
            register_again()
        assert table.items() == before


def test_an_entry_maps_its_variant_to_its_plant_chain_options():
    """``RobotEntry.chain_options(variant)``: the variant checked (default the first) under
    the entry's own ``variant_option`` (the ITD II's ``strut_model``), nothing for a robot
    without variants: what the CLI passes as ``PlantConfig(chain_options=...)``."""
    from itd_pin.registry import RobotEntry, robot_entry

    legs = RobotEntry("legs", "", object, False, variants=("long", "short"), variant_option="legs")
    assert legs.chain_options() == {"legs": "long"} and legs.chain_options("short") == {
        "legs": "short"
    }
    with pytest.raises(InvalidInputError, match="offers the variants long, short") as err:
        legs.chain_options("tall")
    assert err.value.argument == "variant"
    assert RobotEntry("bare", "", object, False).chain_options() == {}
    assert robot_entry("itd2").chain_options("lumped") == {"strut_model": "lumped"}
