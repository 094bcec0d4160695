"""The design load against the statistics it was calibrated on (Riviere 1997, Wells 2013):
its RMS (analytic, and of the samples over a whole period), its 6-12 Hz peak, and its samples
against the motion's own evaluation (``MultiSine.states``)."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin.design.load import PERIOD_S, design_load, tremor_psd
from itd_pin.exceptions import InvalidInputError


def _rms3(motion) -> float:
    return float(np.sqrt((motion.amplitudes[:, :3] ** 2).sum() / 2))


@pytest.mark.parametrize(
    ("activity", "tremor_m", "total_m"), [("acting", 133e-6, 285e-6), ("holding", 49e-6, 144e-6)]
)
def test_rms_is_the_published_statistics(activity, tremor_m, total_m):
    load = design_load(PERIOD_S, seed=4, activity=activity)
    assert abs(_rms3(load.tremor) - tremor_m) < 1e-12 * tremor_m
    assert abs(_rms3(load.motion) - total_m) < 1e-12 * total_m
    # the samples over one whole period: the same RMS (tones orthogonal on the period)
    sampled = np.sqrt((load.positions**2).sum(axis=1).mean())
    assert abs(sampled - total_m) < 1e-9 * total_m
    assert load.rms_m == total_m and load.tremor_rms_m == tremor_m


def test_the_spectrum_peaks_in_the_tremor_band_and_holds_the_tremor_rms_there():
    load = design_load(PERIOD_S, seed=1)
    n = load.times.size
    spectrum = np.fft.rfft(load.positions, axis=0) / n
    f = np.fft.rfftfreq(n, d=load.times[1] - load.times[0])
    power = 2 * (np.abs(spectrum) ** 2).sum(axis=1)  # (nf,) 3-D mean-square per bin
    above_drift = f > 2.0
    peak = f[above_drift][np.argmax(power[above_drift])]
    assert 6.0 < peak < 12.0 and peak == 9.0  # the raised cosine's centre
    band = (f > 6.0) & (f < 12.0)
    assert abs(np.sqrt(power[band].sum()) - 133e-6) < 1e-9 * 133e-6
    assert tremor_psd(9.0) == 1.0 and tremor_psd(6.0) == tremor_psd(12.0) == 0.0
    assert abs(tremor_psd(7.5) - 0.5) < 1e-15  # the raised cosine: sin^2(pi / 4)


def test_samples_are_the_motion_evaluated_by_multisine():
    load = design_load(0.05, seed=2)
    states = load.motion.states(load.times)
    assert np.abs(states.pose[:, :3, 3] - load.positions).max() < 1e-15
    assert np.abs(states.pose[:, :3, :3] - np.eye(3)).max() == 0.0  # no rotation
    assert np.abs(states.twist[:, :3] - load.velocities).max() < 1e-12
    assert np.abs(states.acceleration[:, :3] - load.accelerations).max() < 1e-9


def test_same_seed_same_load_other_seed_other_phases():
    a, b, c = design_load(0.1, 3), design_load(0.1, 3), design_load(0.1, 4)
    assert np.array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, c.positions)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": float("inf")}, "duration_s"),
        ({"activity": "sleeping"}, "activity"),
        ({"sample_rate_hz": 20.0}, "sample_rate_hz"),
    ],
)
def test_bad_input_names_the_argument(kwargs, argument):
    with pytest.raises(InvalidInputError) as err:
        design_load(**kwargs)
    assert err.value.argument == argument
