"""Identification from recordings (itd_pin.identification.identify): exact and noisy
recordings of a perturbed plant give its base parameters back; a poor excitation is named."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest


@pytest.mark.slow
def test_noise_free_identification_recovers_the_base_parameters(itd_setup, heavier_plant):
    """Exact samples of the perturbed plant: every base parameter (none held at the prior)
    comes back to 1e-6 relative — or, for the few whose share of the forces is itself
    below 1e-6 (e.g. a strut's axial inertia, 2e-8 kg m²), to a force share of 1e-9."""
    from itd_pin.experiments import identification as ex
    from itd_pin.identification.identify import identify

    robot, reg, q_home, base = itd_setup
    exc, true, friction, truth = heavier_plant
    rec, _ = ex.record(robot, true, friction, exc.motion, 2.0, noise=None, exact=True)
    res = identify(rec, reg, q_home, base=base, essential=0.0, condition_threshold=1e5,
                   consistent=False)  # fmt: skip
    err = np.abs(res.wls.values - truth)
    share = res.column_norms / res.force_norm
    significant = np.abs(truth) * share >= 1e-6
    assert significant.sum() >= 28
    assert np.all(err[significant] <= 1e-6 * np.abs(truth[significant]))
    assert np.all(err * share <= 1e-9)
    assert base.leads(".m").sum() == 7  # six sliders (with their struts' shares) and the tool
    assert res.wls.residual_rms.max() < 1e-9


@pytest.mark.slow
def test_noisy_identification_masses_within_2_and_friction_within_5_percent(
    itd_setup, heavier_plant, identified_heavier
):
    """Encoder noise 1 µm, force noise 0.02 N, 1 ms sampling, 4 s, filtered and differentiated:
    WLS and the physically consistent fit both recover the masses (the nominal model is 20 %
    off) and the friction coefficients."""
    _, reg, _, base = itd_setup
    truth = heavier_plant[3]
    res = identified_heavier
    masses, fric = base.leads(".m"), base.independent >= reg.n_rigid
    for est in (res.wls, res.consistent):
        err = np.abs(est.values - truth)
        assert (err[masses] / truth[masses]).max() <= 0.02, est.method
        assert (err[fric] / truth[fric]).max() <= 0.05, est.method
    # the standard deviations cover the errors of the estimated parameters (WLS)
    est = res.estimated
    z = np.abs(res.wls.values - truth)[est] / res.wls.std[est]
    assert np.median(z) < 3.0
    # consistent: every body's pseudo-inertia positive (semi-)definite, mass > 0, forces
    # as good as WLS (the root's parameters never reach the actuators: left at the prior)
    pi = res.consistent.standard
    for b in range(1, reg.n_rigid // 10):
        pseudo = pin.PseudoInertia.FromDynamicParameters(pi[10 * b : 10 * b + 10]).toMatrix()
        eig = np.linalg.eigvalsh(pseudo)
        assert eig.min() >= -1e-12 * eig.max() and pi[10 * b] > 0
    assert res.consistent.residual_rms.max() <= 1.01 * res.wls.residual_rms.max()
    assert min(res.friction_coefficients("consistent").values()) >= 0


def test_poorly_exciting_recording_names_its_unidentifiable_parameters(itd_setup):
    """One slider moving alone cannot separate the masses of the others."""
    from itd_pin.exceptions import PoorExcitationError
    from itd_pin.identification.data import Recording
    from itd_pin.identification.identify import identify

    _, reg, q_home, base = itd_setup
    t = np.arange(300) * 2e-3
    q = np.zeros((300, 6))
    q[:, 0] = 2e-3 * np.sin(2 * np.pi * 2.0 * t)
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    rec = Recording(t, q, np.ones((300, 6)), qd, qdd)
    with pytest.raises(PoorExcitationError) as exc:
        identify(rec, reg, q_home, base=base)
    assert exc.value.condition_number > exc.value.threshold and exc.value.unidentifiable
    assert "condition number" in str(exc.value)
