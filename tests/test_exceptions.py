"""The core's errors speak of the chain's own parts, and the loop reports them in the
chain's words (:func:`itd_pin.simulation._checks.outside_workspace`)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from itd_pin import ClosedChain, InvalidInputError, motion, simulate
from itd_pin.description.examples.five_bar import FiveBarParams
from itd_pin.exceptions import SingularityError, StrokeLimitError, UnreachablePoseError
from itd_pin.simulation._checks import outside_workspace


def _five_bar_singular_pose(chain: ClosedChain) -> np.ndarray:
    """The five-bar's tool where its two distal links lie on one line (elbows 2 l2 apart,
    the tool between them): a type-2 singularity inside the proximal links' reach."""
    p = FiveBarParams()  # the example's own geometry
    spacing, l1, l2 = p.motor_spacing, p.proximal_length, p.distal_length
    cos = (l2 - spacing / 2) / l1  # elbow x = spacing/2 + l1 cos = l2
    pose = chain.workspace.home.copy()
    pose[0, 3], pose[2, 3] = 0.0, l1 * np.sqrt(1 - cos**2)
    return pose


def test_a_generic_chains_singularity_is_reported_in_its_own_words():
    """The five-bar driven onto its singularity: the loop's refusal says what the chain's
    error said (its closure Jacobian), not the ITD II's struts and guides."""
    five = ClosedChain.example("five-bar")
    with pytest.raises(InvalidInputError, match="tool path leaves") as err:
        simulate(five, None, motion.StaticPose(_five_bar_singular_pose(five)), duration=0.002)
    cause = err.value.__cause__
    assert type(cause) is SingularityError
    message = str(err.value)
    assert cause.reason == str(cause) and cause.reason in message
    assert "closure Jacobian" in message
    assert "strut" not in message and "guide" not in message and "slider" not in message


@pytest.mark.parametrize("hand_held", [False, True])
def test_outside_workspace_uses_the_errors_own_reason(hand_held):
    times = np.array([0.0, 0.5, 1.0])
    sing = SingularityError("the elbow is stretched", reason="elbow 1 would be stretched")
    out = outside_workspace(sing, times, hand_held)
    assert "(elbow 1 would be stretched)" in str(out)
    assert out.argument == ("base" if hand_held else "tool")
    far = UnreachablePoseError("pose unreachable: link 3 is short", 0.004, 1)
    out = outside_workspace(far, times, hand_held)
    assert "at t = 0.5 s (pose unreachable: link 3 is short)" in str(out)
    limit = StrokeLimitError(1, 4.0, (-np.pi, np.pi), 2, actuator="motor_1", unit="rad")
    out = outside_workspace(limit, times, hand_held)
    assert "at t = 1 s (actuator motor_1 would need q = 4 rad, its position limits are" in str(out)


def test_stroke_limit_error_names_the_actuator_and_keeps_slider_deprecated():
    err = StrokeLimitError(2, 0.07, (-0.04, 0.06))
    assert err.actuator_index == 2 and err.part == "actuator 2"
    assert "actuator 2 at q = 0.07 m" in str(err) and "slider" not in str(err)
    with pytest.warns(DeprecationWarning, match="actuator_index"):
        assert err.slider == 2
    named = StrokeLimitError(0, 1.0, (-0.5, 0.5), actuator="motor_0", unit="rad")
    assert "actuator motor_0 at q = 1 rad" in str(named)


def test_the_old_itd_fields_of_the_core_errors_are_deprecated():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plain = SingularityError("singular", value=1e-13, threshold=1e-10)
        assert plain.reason == "singular"
    with pytest.warns(DeprecationWarning, match="StrutSingularityError"):
        assert plain.strut is None
    with pytest.warns(DeprecationWarning, match="StrutSingularityError"):
        old = SingularityError("strut 3 across", strut=3)
    with pytest.warns(DeprecationWarning):
        assert old.strut == 3
    with pytest.warns(DeprecationWarning, match="StrutUnreachableError"):
        far = UnreachablePoseError(4, 0.002, 7)
    assert (far.excess, far.sample) == (0.002, 7) and "part 4" in str(far)
    with pytest.warns(DeprecationWarning):
        assert far.strut == 4
