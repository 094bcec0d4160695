"""The sampled-data loop's pieces (:mod:`itd_pin.analysis.sampled`) on a plant whose
sampled loop is known in closed form: one free mass ``m`` under a zero-order-held force,
closed by the PD ``F = −m (Ω² x + 2Ω ẋ)`` at sample time ``T``.

By hand: ``Φ = [[1, T], [0, 1]]``, ``Γ = [T²/2m, T/m]``, so the closed loop's poles are
the roots of ``z² − (2 − 2u − u²/2) z + (1 − 2u + u²/2)`` with ``u = ΩT``, and Jury's
conditions give stability exactly for ``0 < u < 1``."""

from __future__ import annotations

import numpy as np

from itd_pin.analysis import sampled
from itd_pin.analysis.linearise import PlantLinearisation

MASS = 0.37  # [kg]


def _free_mass(n_base: int = 1) -> PlantLinearisation:
    """One actuator, a free mass: ``q̈ = F / m − b̈`` (the base's acceleration enters)."""
    zero = np.zeros((1, 1))
    return PlantLinearisation(
        stiffness=zero,
        damping=zero,
        force_gain=np.array([[1.0 / MASS]]),
        base_pose=np.zeros((1, n_base)),
        base_twist=np.zeros((1, n_base)),
        base_acceleration=-np.ones((1, n_base)),
        points={"tool": np.zeros((6, 1 + n_base))},
        q=np.zeros(1),
        actuator_q=np.zeros(1),
        holding_force=np.zeros(1),
        tool_in_base=np.eye(4),
    )


def test_the_closed_loops_poles_are_the_hand_discretised_ones():
    """``closed_loop``'s poles are the roots of the characteristic polynomial written out
    above, to 1e-12, over servo frequencies on both sides of the stability edge."""
    lin, t = _free_mass(), 1e-3
    for omega in (30.0, 300.0, 700.0, 999.0, 1500.0):
        u = omega * t
        by_hand = np.roots([1.0, -(2.0 - 2.0 * u - u * u / 2.0), 1.0 - 2.0 * u + u * u / 2.0])
        _, poles = sampled.closed_loop(lin, np.array([[MASS]]), omega, t)
        assert np.abs(np.sort_complex(poles) - np.sort_complex(by_hand)).max() <= 1e-12


def test_the_stable_range_ends_where_jury_says():
    """The widest stable interval of Ω starts at the scan's first point (every small Ω is
    stable) and ends at ``1/T`` (Jury: ``1 − a₁ + a₀ = 4 − 4ΩT > 0``), to the bisection's
    resolution (50 halvings of one log-grid step: below 1e-12 relative)."""
    for t in (1e-3, 2.5e-4):
        lo, hi = sampled.stable_omega_range(_free_mass(), np.array([[MASS]]), t)
        assert lo == 0.1
        assert abs(hi * t - 1.0) <= 1e-12


def test_the_pd_gain_is_critically_damped_at_omega():
    """``pd_gain`` on the continuous mass: a double pole at ``−Ω``."""
    a, b = sampled.continuous(_free_mass())
    omega = 42.0
    poles = np.linalg.eigvals(a - b @ sampled.pd_gain(np.array([[MASS]]), omega))
    assert np.abs(poles + omega).max() <= 1e-6 * omega  # a double root: sqrt(eps) spread


def test_the_taylor_prediction_errs_by_its_remainder_only():
    """``extrapolation``'s first row on a unit phasor (pose 1, twist jω, acceleration −ω²)
    predicts ``e^{jωL}`` within the Taylor remainder ``(ωL)⁴/24`` plus the jerk's
    backward-difference error ``ω⁴ L³ T / 12``; no lead predicts nothing."""
    t = 1e-3
    omega = np.geomspace(1.0, 300.0, 25)
    signal = np.stack([np.ones_like(omega), 1j * omega, -(omega**2)], axis=1)
    assert np.array_equal(
        sampled.extrapolation(0.0, t, omega), np.broadcast_to(np.eye(3), (25, 3, 3))
    )
    for lead in (0.5e-3, 2e-3, 5e-3):
        pose = np.einsum("fb,fb->f", sampled.extrapolation(lead, t, omega)[:, 0], signal)
        bound = (omega * lead) ** 4 / 24.0 + omega**4 * lead**3 * t / 12.0
        assert np.all(np.abs(pose - np.exp(1j * omega * lead)) <= bound * (1 + 1e-9) + 1e-15)
        # and the third-order term matters: a second-order prediction errs by more
        second = 1 + 1j * omega * lead - (omega * lead) ** 2 / 2
        assert np.abs(second - np.exp(1j * omega * lead))[-1] > bound[-1]


def test_the_injection_is_the_free_masss_by_hand():
    """``q̈ = −b̈`` with ``b = e^{jωt}`` from rest: ``q̇(T) = −jω (e^{jωT} − 1)``,
    ``q(T) = 1 + jωT − e^{jωT}``, at low and high ωT (the lowest tones test that nothing
    cancels: ``e^{jωT} − 1`` computed as such loses eight digits there)."""
    t = 1e-3
    omega = 2.0 * np.pi * np.array([0.01, 0.1, 9.0, 400.0])
    got = sampled.injection(_free_mass(), omega, t)[:, :, 0]
    # the exponential's series from its second term (from its first for q̇), summed
    # without cancellation at ωT << 1
    x = 1j * omega * t
    terms = np.cumprod(np.r_[[np.ones_like(x)], [x / k for k in range(1, 40)]], axis=0)
    want = np.stack([-terms[2:].sum(axis=0), -1j * omega * terms[1:].sum(axis=0)], axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


def _coupled(n_base: int = 3) -> PlantLinearisation:
    """Two actuators with stiffness, damping, coupling and every base term: a plant the
    batched and the per-frequency discretisation must agree on; its first mode is
    undamped at 2 rad/s (a resonance: ``jωI − A`` singular there)."""
    rng = np.random.default_rng(7)
    k = np.array([[-4.0, 0.0], [0.0, -900.0]])
    d = np.array([[0.0, 0.0], [0.0, -3.0]])
    return PlantLinearisation(
        stiffness=k,
        damping=d,
        force_gain=np.array([[2.0, 0.3], [0.3, 1.5]]),
        base_pose=rng.normal(size=(2, n_base)),
        base_twist=rng.normal(size=(2, n_base)),
        base_acceleration=rng.normal(size=(2, n_base)),
        points={"tool": np.zeros((6, 2 + n_base))},
        q=np.zeros(2),
        actuator_q=np.zeros(2),
        holding_force=np.zeros(2),
        tool_in_base=np.eye(4),
    )


def test_the_closed_form_injection_equals_the_discretised_one_modes_and_rest_included():
    plant = _coupled()
    t = 1e-3
    # 0 and 2 rad/s (the undamped mode) included
    omega = np.r_[0.0, 2.0, 2.0 * np.pi * np.geomspace(0.1, 450.0, 40)]
    got = sampled.injection(plant, omega, t)
    want = sampled.injection_discretised(plant, omega, t)
    scale = np.abs(want).max(axis=(1, 2), keepdims=True)
    assert np.all(np.abs(got - want) / scale < 1e-13)


def test_discrete_response_is_python_controls_bit_for_bit():
    """:func:`sampled.discrete_response` is ``frequency_response(ω).complex`` (frequencies
    first) byte for byte on sorted frequencies: a random stable discrete system with a direct
    term and the free mass's closed loop; on unsorted ones (python-control sorts them) each
    row is its own frequency's, in the order given."""
    import control as ct

    rng = np.random.default_rng(4)
    a = rng.standard_normal((7, 7))
    a *= 0.9 / np.abs(np.linalg.eigvals(a)).max()
    sys = ct.ss(
        a,
        rng.standard_normal((7, 3)),
        rng.standard_normal((5, 7)),
        rng.standard_normal((5, 3)),
        dt=1e-3,
    )
    loop, _ = sampled.closed_loop(_free_mass(), np.array([[MASS]]), 200.0, 1e-3)
    omega = 2 * np.pi * rng.uniform(0.1, 400.0, 41)
    order = np.argsort(omega)
    for system in (sys, loop):
        want = np.moveaxis(system.frequency_response(omega).complex, -1, 0)  # sorted
        got = sampled.discrete_response(system, omega[order])
        assert got.shape == want.shape and got.dtype == want.dtype
        assert got.tobytes() == want.tobytes()
        unsorted = sampled.discrete_response(system, omega)
        assert unsorted[order].tobytes() == want.tobytes()


def test_discrete_response_keeps_the_given_order_on_a_pole_of_the_unit_circle():
    """Where the batched solve meets a singular system (a pole at z = 1, asked at ω = 0)
    python-control answers, and its sorted rows are put back in the order given: each row
    is its own frequency's."""
    import warnings

    import control as ct

    sys = ct.ss(np.diag([1.0, 0.5]), np.ones((2, 1)), np.array([[1.0, 0.5]]), 0.2, dt=1e-3)
    omega = np.array([300.0, 0.0, 20.0])
    with np.testing.assert_raises(np.linalg.LinAlgError):  # the batch refuses it
        np.linalg.solve(np.eye(2) - sys.A, sys.B)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = sampled.discrete_response(sys, omega)
        ones = [
            np.moveaxis(sys.frequency_response([w], squeeze=False).complex, -1, 0)[0] for w in omega
        ]
    assert got.shape == (3, 1, 1)
    for k, one in enumerate(ones):
        assert np.array_equal(got[k], one, equal_nan=True), k
    assert np.isfinite(got[[0, 2]]).all() and not np.isfinite(got[1]).all()
