"""The ITD II's strut assembly-mode check: one state and a batch raise the same error."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import BodyState, Robot
from itd_pin.exceptions import SingularityError
from itd_pin.robots.itd2.models import MIN_STRUT_Z_RATIO, _strut_ratio


def test_one_state_and_a_batch_give_the_same_singularity_error():
    robot = Robot()
    chain = robot.chain()
    q, _ = chain.initial_state(
        BodyState.at_rest(robot.params.tool_home_in_base), BodyState.at_rest(np.eye(4))
    )
    data = chain._strut_check_data()
    slider_q, scale = data[1], data[4]
    r = _strut_ratio(q, *data)
    assert r.min() > MIN_STRUT_Z_RATIO
    chain.check_states(q[None], np.array([0.0]))  # a good state passes
    bad = q.copy()
    bad[slider_q[3]] += (0.9 * MIN_STRUT_Z_RATIO - r[3]) / scale[3]  # strut 3 below the bound
    assert _strut_ratio(bad, *data)[3] < MIN_STRUT_Z_RATIO
    with pytest.raises(SingularityError) as one:
        chain.check_states(bad[None], np.array([0.25]))
    batch = np.stack([q, q, bad, bad])
    with pytest.raises(SingularityError) as many:
        chain.check_states(batch, np.array([0.24, 0.245, 0.25, 0.255]))
    assert str(one.value) == str(many.value)
    assert "t = 0.250000 s: strut 3" in str(one.value)
