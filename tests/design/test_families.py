"""The design families: registry, box, bad input, and the default = the shipped robot.

The default of each family must be the shipped robot itself: the same URDF text, and the
same dynamics (joint-space inertia and RNEA at seeded states) to 1e-12 relative, against
the robot built by its own shipped path (``Robot.itd2().chain()``, ``ClosedChain.example``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import design
from itd_pin.description.examples.delta import delta_urdf
from itd_pin.description.examples.gough_stewart import GoughStewartParams, gough_stewart_urdf
from itd_pin.design._workspace import moving_mass
from itd_pin.design.families import gough_stewart_params, itd_params
from itd_pin.exceptions import InvalidInputError, InvalidParameterError
from itd_pin.model.chain import ClosedChain
from itd_pin.robots.itd2 import Robot, RobotParams
from itd_pin.robots.itd2.urdf import generate_urdf

NAMES = ("itd-hexapod", "gough-stewart", "delta")


def _dynamics(chain: ClosedChain, q: np.ndarray, v: np.ndarray, a: np.ndarray):
    model, data = chain.model, chain.model.createData()
    mass = pin.crba(model, data, q).copy()
    mass = np.triu(mass) + np.triu(mass, 1).T
    return mass, pin.rnea(model, data, q, v, a).copy()


def _states(chain: ClosedChain, n: int = 3, seed: int = 0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = pin.randomConfiguration(chain.model, -np.ones(chain.nq), np.ones(chain.nq))
        yield q, rng.normal(size=chain.nv), rng.normal(size=chain.nv)


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max()))


def test_registry_lists_the_three_families_and_refuses_an_unknown_one():
    assert tuple(design.FAMILIES) == NAMES
    assert design.family("delta").name == "delta"
    with pytest.raises(InvalidInputError) as err:
        design.family("tripod")
    assert err.value.argument == "family"
    assert all(repr(n) in str(err.value) for n in NAMES) and "'tripod'" in str(err.value)


@pytest.mark.parametrize("name", NAMES)
def test_default_lies_inside_the_box(name):
    fam = design.family(name)
    lo, hi = fam.bounds()
    x0 = fam.default()
    assert lo.shape == hi.shape == x0.shape == (len(fam.parameters),)
    assert np.all(lo < hi) and np.all(lo <= x0) and np.all(x0 <= hi)
    assert np.array_equal(fam.check(x0), x0)


def test_itd_default_is_the_shipped_robot():
    fam = design.family("itd-hexapod")
    x0 = fam.default()
    assert itd_params(fam.values(x0)) == RobotParams.itd2()  # every field, exactly
    assert fam.urdf(x0) == generate_urdf(RobotParams.itd2(), "distributed")
    mine, shipped = fam.robot(x0), Robot.itd2().chain()
    assert fam.actuated(x0) == list(shipped.actuated)
    for q, v, a in _states(shipped):
        m1, t1 = _dynamics(mine, q, v, a)
        m2, t2 = _dynamics(shipped, q, v, a)
        assert _close(m1, m2) and _close(t1, t2)


def test_gough_stewart_default_is_the_shipped_example():
    fam = design.family("gough-stewart")
    x0 = fam.default()
    assert gough_stewart_params(fam.values(x0)) == GoughStewartParams()
    assert fam.urdf(x0) == gough_stewart_urdf()
    mine, shipped = fam.robot(x0), ClosedChain.example("gough-stewart")
    assert mine.root == shipped.root == "free"
    for q, v, a in _states(shipped):
        m1, t1 = _dynamics(mine, q, v, a)
        m2, t2 = _dynamics(shipped, q, v, a)
        assert _close(m1, m2) and _close(t1, t2)


def test_delta_default_is_the_shipped_example_on_a_hand_held_base():
    """The shipped Delta is fixed to the world; the design's holds the same mechanism on a
    free-flyer handle: with the handle at rest at identity, its joint-space block of the
    inertia and its joint torques equal the shipped chain's."""
    fam = design.family("delta")
    x0 = fam.default()
    assert fam.urdf(x0) == delta_urdf()
    mine, shipped = fam.robot(x0), ClosedChain.example("delta")
    assert (mine.root, shipped.root) == ("free", "fixed")
    assert mine.nv == shipped.nv + 6
    for q, v, a in _states(shipped):
        q_free = np.r_[0, 0, 0, 0, 0, 0, 1.0, q]
        m1, t1 = _dynamics(mine, q_free, np.r_[np.zeros(6), v], np.r_[np.zeros(6), a])
        m2, t2 = _dynamics(shipped, q, v, a)
        assert _close(m1[6:, 6:], m2) and _close(t1[6:], t2)


def test_check_names_the_parameter_the_value_and_the_range():
    fam = design.family("itd-hexapod")
    x = fam.default()
    with pytest.raises(InvalidInputError, match=r"expected 8 values .*shape \(7,\)") as err:
        fam.check(x[:-1])
    assert err.value.argument == "x"
    bad = x.copy()
    bad[4] = 0.2
    with pytest.raises(InvalidInputError, match=r"'strut_length' = 0.2 m .*\[0.04, 0.09\] m"):
        fam.check(bad)
    bad[4] = np.nan
    with pytest.raises(InvalidInputError, match="'strut_length' is nan"):
        fam.check(bad)
    with pytest.raises(InvalidInputError, match="'strut_length'"):
        design.evaluate(fam, bad)


def test_with_bounds_narrows_and_refuses_empty_or_inverted_boxes():
    fam = design.family("gough-stewart")
    lo, hi = fam.bounds()
    narrow_hi = hi.copy()
    narrow_hi[4] = 0.07
    narrow = fam.with_bounds(upper=narrow_hi)
    assert narrow.bounds()[1][4] == 0.07 and fam.bounds()[1][4] == hi[4]  # a new family
    x = fam.default()
    x[4] = 0.08
    fam.check(x)
    with pytest.raises(InvalidInputError, match="'height'"):
        narrow.check(x)
    inverted = lo.copy()
    inverted[4] = 0.08
    with pytest.raises(
        InvalidInputError, match=r"'height': empty or inverted .*0.08 m >= upper 0.07 m"
    ):
        narrow.with_bounds(lower=inverted)
    wide = hi.copy()
    wide[0] = 1.0
    with pytest.raises(InvalidInputError, match=r"'base_radius': upper bound 1 m is outside"):
        fam.with_bounds(upper=wide)
    with pytest.raises(InvalidInputError, match="expected 6 finite values") as err:
        fam.with_bounds(lower=lo[:3])
    assert err.value.argument == "lower"


def test_size_costs_mass_at_the_shipped_density():
    """Doubling the strut radius quadruples each strut's mass (a rod at constant density);
    the other moving masses stay: the moving mass grows by 6 * 3 * 8 g exactly."""
    fam = design.family("itd-hexapod")
    x = fam.default()
    x[fam.names.index("strut_radius")] = 0.004
    heavy = itd_params(fam.values(x))
    assert np.allclose(heavy.strut_masses, 4 * 0.008, rtol=1e-15, atol=0)
    base = moving_mass(fam.robot(fam.default()))
    assert abs(moving_mass(fam.robot(x)) - base - 6 * 3 * 0.008) < 1e-12
    # a longer strut costs mass in proportion to its length
    x = fam.default()
    x[fam.names.index("strut_length")] = 0.090
    assert np.allclose(itd_params(fam.values(x)).strut_masses, 0.008 * 1.5, rtol=1e-15)


def test_an_unbuildable_member_raises_from_robot_and_is_a_violation_in_evaluate():
    """Wide circles on housing and platform, the guide pairs closed and the platform pairs
    open (54° between a guide and its joint), the shortest strut: the horizontal distance,
    40.8 mm, exceeds the 40 mm strut (RobotParams' own check)."""
    fam = design.family("itd-hexapod")
    lo, hi = fam.bounds()
    x = fam.default()
    for name, value in (("housing_joint_radius", hi[0]), ("platform_joint_radius", hi[2]),
                        ("housing_pair_spread", lo[1]), ("platform_pair_spread", hi[3]),
                        ("strut_length", lo[4])):  # fmt: skip
        x[fam.names.index(name)] = value
    with pytest.raises(InvalidParameterError):
        fam.robot(x)
    ev = design.evaluate(fam, x)
    assert ev.constraints["buildable"] == design.criteria.UNBUILDABLE_VIOLATION
    assert not ev.constraints_met and ev.error and np.isnan(ev.criteria["moving_mass_kg"])
    assert np.all(np.isfinite(ev.objectives()))


@pytest.mark.parametrize(
    ("name", "unit"), [("itd-hexapod", "N"), ("gough-stewart", "N"), ("delta", "N m")]
)
def test_force_unit_is_the_actuators_one(name, unit):
    """Sliders and legs push (N); the Delta's motors turn (N m): the unit the CLI and the
    report print beside ``peak_force_N``, from the chain's actuated joints."""
    fam = design.family(name)
    chain = fam.robot(fam.default())
    kinds = {chain.joint_kind(a) for a in chain.actuated}
    assert kinds == {"prismatic" if unit == "N" else "revolute"}
    assert fam.force_unit == unit
    assert fam.with_bounds().force_unit == unit
