"""itd_pin.design._realistic on the light families: the friction each actuator kind gets, the
re-simulation's plant step against the friction's stiffness, and the prediction against the
re-simulation on the Gough–Stewart and the Delta at the issue's bounds (1 dB, 5 %)."""

from __future__ import annotations

import pytest

from itd_pin.design import Target, family
from itd_pin.design._realistic import STIFF_STEP, friction_rate, plant_step
from itd_pin.design.report import (
    ATTENUATION_TOLERANCE_DB,
    FORCE_TOLERANCE,
    agreement,
    realistic_plant,
    resimulate,
)
from itd_pin.exceptions import InvalidInputError
from itd_pin.simulation.friction import Friction


def test_a_revolute_actuator_gets_the_slider_friction_at_its_lever_arm():
    """Friction.revolute: the slider's 2 N s/m, 0.2 N and 1 mm/s felt at 0.1 m are
    0.02 N m s/rad, 0.02 N m and 0.01 rad/s; the realistic plant gives it to the Delta's
    motors and the defaults to the sliders and legs."""
    f = Friction.revolute()
    assert f.viscous == pytest.approx(0.02, rel=1e-12)
    assert f.coulomb == pytest.approx(0.02, rel=1e-12)
    assert f.smoothing_velocity == pytest.approx(0.01, rel=1e-12)
    assert Friction.revolute(0.05).coulomb == pytest.approx(0.01, rel=1e-12)
    for bad in (0.0, -1.0, float("inf"), True):
        with pytest.raises(InvalidInputError, match="lever_arm_m"):
            Friction.revolute(bad)
    target = Target()
    for name, coulomb in (("delta", 0.02), ("gough-stewart", 0.2), ("itd-hexapod", 0.2)):
        fam = family(name)
        _, friction = realistic_plant(target, fam.member(fam.default()).chain)
        assert friction.coulomb == pytest.approx(coulomb, rel=1e-12), name


def test_the_re_simulation_step_resolves_the_friction_stiffness():
    """The smoothed Coulomb friction near rest is a 200 N s/m damper: on the Gough–Stewart's
    light legs its rate is 16 500 1/s (a 1 ms explicit step is far past stability), on the
    ITD II's sliders 690 1/s (1 ms resolves it), on the Delta with the revolute friction
    2 080 1/s; the step is the 1 ms sample over whole sub-steps with h λ <= STIFF_STEP."""
    target = Target()
    rates = {}
    for name in ("gough-stewart", "itd-hexapod", "delta"):
        fam = family(name)
        member = fam.member(fam.default())
        _, friction = realistic_plant(target, member.chain)
        rate, step = friction_rate(member, target, friction), plant_step(member, target, friction)
        substeps = target.sample_time_s / step
        assert substeps == pytest.approx(round(substeps), abs=1e-9)
        assert step * rate <= STIFF_STEP
        assert 2.0 * step * rate > STIFF_STEP or step == target.sample_time_s
        rates[name] = rate
        assert friction_rate(member, target, None) == 0.0
        assert plant_step(member, target, None) == target.sample_time_s
    assert rates["gough-stewart"] == pytest.approx(16_500, rel=0.01)
    assert rates["itd-hexapod"] == pytest.approx(693, rel=0.01)
    assert rates["delta"] == pytest.approx(2_080, rel=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["gough-stewart", "delta"])
def test_the_light_families_re_simulated_agree_with_their_prediction(name):
    """The issue's bounds on the Gough–Stewart and the Delta defaults, Target(): re-simulated
    on the realistic plant (friction, the paper's noisy base sensor; 5 s at the step
    plant_step gives), the attenuation within 1 dB and the peak force within 5 % of the
    prediction (measured: Gough–Stewart 0.62 / 0.61 dB, 0.503 / 0.506 N, its legs sticking
    under friction larger than any force the load needs; Delta 2.66 / 2.51 dB, 0.248 /
    0.247 N m). Before the step was chosen, the Gough–Stewart's run at 1 ms chattered
    (4.03 dB against 0.62 dB predicted)."""
    fam = family(name)
    sim = resimulate(fam, fam.default(), Target())
    assert sim["status"] == "ok" and sim["predicted"]["status"] == "ok"
    gap = agreement(sim)
    assert abs(gap["attenuation_db"]) <= ATTENUATION_TOLERANCE_DB
    assert abs(gap["peak_force_N"]) <= FORCE_TOLERANCE
    assert gap["within"]
