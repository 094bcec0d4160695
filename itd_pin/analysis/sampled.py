r"""The sampled-data loop about a pose at rest, in the z-domain: the pieces of
:func:`~itd_pin.analysis.frequency.frequency_response` (derivation: ``docs/FREQUENCY.md``).

* :func:`continuous`: the plant's state-space pair ``(A, B)``,
  :math:`x = (\delta q_a, \delta\dot q_a)` (``n_a`` actuators);
* :func:`closed_loop`: the plant discretised with a zero-order hold on the force, closed
  by the PD (``control.feedback``), with its poles;
* :func:`injection`: the state increment over a sample that the continuous base motion
  causes, the force held at zero (the plant and the base's phasor in one batched matrix
  exponential; :func:`injection_discretised` the real exosystem through ``control.c2d``);
* :func:`reference_injection`: the controller's force per unit base phasor through each
  timing path (delays exact, Taylor predictions with their backward-difference jerk);
* :func:`stable_omega_range`: the servo frequencies that give a stable loop;
* :func:`discrete_response`: a discrete system's frequency response, python-control's bit for
  bit, its frequencies' solves in one batch.
"""

from __future__ import annotations

import control as ct
import numpy as np
import scipy.linalg

from itd_pin.analysis.linearise import ControllerLinearisation, PlantLinearisation
from itd_pin.control.controller import ControllerConfig


def continuous(plant_lin: PlantLinearisation) -> tuple[np.ndarray, np.ndarray]:
    """``(A (2 n_a, 2 n_a), B (2 n_a, n_a))`` of ``ẋ = A x + B F``, ``x = (δq_a, δq̇_a)``."""
    n = plant_lin.n_actuated
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = plant_lin.stiffness
    a[n:, n:] = plant_lin.damping
    b = np.zeros((2 * n, n))
    b[n:] = plant_lin.force_gain
    return a, b


def pd_gain(mass_matrix: np.ndarray, omega: float) -> np.ndarray:
    """(n_a, 2 n_a) the PD's state feedback ``M_q [Ω², 2Ω]`` (critically damped at Ω)."""
    return np.hstack([omega * omega * mass_matrix, 2.0 * omega * mass_matrix])


def closed_loop(
    plant_lin: PlantLinearisation, mass_matrix: np.ndarray, omega: float, sample_time: float
) -> tuple[ct.StateSpace, np.ndarray]:
    """The discrete closed loop and its poles.

    Inputs ``r`` (n_a, on the force) and ``d`` (2 n_a, on the state); outputs ``x``
    (2 n_a), then 6 per output point (``plant_lin.points`` in order: the tool, then the
    robot's own), each the point's deviation from the actuator shifts.
    """
    a, b = continuous(plant_lin)
    n = plant_lin.n_actuated
    outputs = list(plant_lin.points.values())
    c = np.vstack([np.eye(2 * n)] + [np.hstack([m[:, :n], np.zeros((6, n))]) for m in outputs])
    disc = ct.c2d(ct.ss(a, b, np.eye(2 * n), 0), sample_time, "zoh")
    plant_d = ct.ss(disc.A, np.hstack([disc.B, np.eye(2 * n)]), c, 0, dt=sample_time)
    gain = np.zeros((3 * n, c.shape[0]))
    gain[:n, : 2 * n] = pd_gain(mass_matrix, omega)
    loop = ct.feedback(plant_d, ct.ss([], [], [], gain, dt=sample_time), sign=-1)
    return loop, np.linalg.eigvals(loop.A)


def discrete_response(system: ct.StateSpace, omega: np.ndarray) -> np.ndarray:
    """(nf, outputs, inputs) complex: the response at each of ``omega`` in the order given,
    python-control's ``system.frequency_response(omega).complex`` (frequencies first) bit for
    bit where ``omega`` is sorted, by the operations it runs without Slycot
    (``StateSpace.horner``: at each ``z = exp(jωT)``, ``C (zI − A)⁻¹ B + D`` by one LU solve),
    the frequencies' systems in one batched solve (LAPACK's gesv on each, as the single solve
    runs it) without the response object around them. python-control's response sorts the
    frequencies it is given; this one does not (a caller pairing it with its own unsorted
    frequencies reads each at its own). A singular system (a pole on the unit circle) is
    left to python-control itself (its warning and values), put back in the given order.

    Args:
        system: a discrete-time state-space system with at least two states.
        omega: (nf,) [rad/s] the frequencies.
    """
    omega = np.array(omega, dtype=float, ndmin=1)
    z = np.exp(1j * omega * system.dt)
    a, b, c, d = system.A, system.B, system.C, system.D
    try:
        # b broadcast to the stack (numpy < 2 reads a 2-D b beside a 3-D stack as vectors)
        x = np.linalg.solve(
            z[:, None, None] * np.eye(a.shape[0]) - a, np.broadcast_to(b, (z.size, *b.shape))
        )
    except np.linalg.LinAlgError:
        order = np.argsort(omega, kind="stable")
        out = np.empty((omega.size, *np.shape(d)), dtype=complex)
        resp = system.frequency_response(omega[order], squeeze=False)
        out[order] = np.moveaxis(resp.complex, -1, 0)
        return out
    return c @ x + d


def stable_omega_range(
    plant_lin: PlantLinearisation, mass_matrix: np.ndarray, sample_time: float
) -> tuple[float, float] | None:
    """[rad/s] the widest interval of servo frequencies Ω giving a stable sampled loop.

    Scans Ω on a log grid from 0.1 1/s to 20/T and refines the ends by bisection
    (closed-loop poles of ``Φ − Γ K(Ω)``, the plant discretised once).

    Args:
        plant_lin: the plant's linearisation.
        mass_matrix: (n_a, n_a) the controller's ``M_q``.
        sample_time: [s] the controller's sample time ``T``.
    """
    a, b = continuous(plant_lin)
    disc = ct.c2d(ct.ss(a, b, np.eye(a.shape[0]), 0), sample_time, "zoh")

    def stable(w: float) -> bool:
        poles = np.linalg.eigvals(disc.A - disc.B @ pd_gain(mass_matrix, w))
        return bool(np.abs(poles).max() < 1.0)

    grid = np.geomspace(0.1, 20.0 / sample_time, 240)
    ok = np.array([stable(w) for w in grid])
    if not ok.any():
        return None
    best, start = (0, -1), None  # widest run of stable grid points
    for k, s in enumerate(np.r_[ok, False]):
        if s and start is None:
            start = k
        elif not s and start is not None:
            if k - start > best[1] - best[0] + 1:
                best = (start, k - 1)
            start = None
    lo_i, hi_i = best

    def edge(inside: float, outside: float) -> float:
        for _ in range(50):
            mid = float(np.sqrt(inside * outside))
            if stable(mid):
                inside = mid
            else:
                outside = mid
        return inside

    lo = grid[lo_i] if lo_i == 0 else edge(grid[lo_i], grid[lo_i - 1])
    hi = grid[hi_i] if hi_i == len(grid) - 1 else edge(grid[hi_i], grid[hi_i + 1])
    return float(lo), float(hi)


def injection(plant_lin: PlantLinearisation, omega: np.ndarray, sample_time: float) -> np.ndarray:
    r"""(nf, 2 n_a, n_b) complex: the state increment over one sample caused by the
    continuous base motion (unit phasor per base axis), the plant's force held at zero.

    Over one sample from rest, :math:`\dot x = A x + E(\omega) u`, :math:`\dot u = j\omega u`,
    :math:`u(0) = I` (the base phasor per axis; :math:`E = E_b + j\omega E_{\dot b} -
    \omega^2 E_{\ddot b}` in the velocity rows) ends at :math:`x(T)`, the upper right block
    of :math:`\exp(T [[A, E], [0, j\omega I]])` (Van Loan): every frequency's
    exponential in one batched ``scipy.linalg.expm`` of size ``2 n_a + n_b``, exact at
    ω = 0 and at the plant's modes. Equals :func:`injection_discretised` (the real
    augmented system through ``control.c2d``, one per frequency) to rounding
    (tests/analysis/test_sampled.py).
    """
    a, _ = continuous(plant_lin)
    n_x, n_a = a.shape[0], plant_lin.n_actuated
    n = plant_lin.base_pose.shape[1]  # base axes
    omega = np.asarray(omega, dtype=float)
    jw = 1j * omega[:, None, None]
    e = plant_lin.base_pose + jw * plant_lin.base_twist + jw * jw * plant_lin.base_acceleration
    # x(T) is linear in E: scale E to unit size (fewer squarings in expm)
    scale = np.maximum(np.abs(e).max(axis=(1, 2)), 1e-300)[:, None, None]
    m = np.zeros((omega.size, n_x + n, n_x + n), dtype=complex)
    m[:, :n_x, :n_x] = a
    m[:, n_a:n_x, n_x:] = e / scale
    m[:, n_x:, n_x:] = jw * np.eye(n)
    return scale * scipy.linalg.expm(m * sample_time)[:, :n_x, n_x:]


def injection_discretised(
    plant_lin: PlantLinearisation, omega: np.ndarray, sample_time: float
) -> np.ndarray:
    """:func:`injection` by discretising, per frequency, the plant augmented with the base's
    oscillator (any ω, ω = 0 and plant modes included).

    The oscillator ``ẇ = A_w w`` (per axis: ``c = cos ωt``, ``s = sin ωt``) drives the
    plant through ``E_b b + E_ḃ ḃ + E_b̈ b̈``; the augmented system is discretised
    (``control.c2d``, zero-order hold on the force only) and its coupling block applied
    to the oscillator's eigenvector ``(e_i, −j e_i)`` for ``e^{jωt}``.
    """
    a, b = continuous(plant_lin)
    n_x, n_a = a.shape[0], b.shape[1]
    n = plant_lin.base_pose.shape[1]  # base axes
    out = np.empty((omega.size, n_x, n), dtype=complex)
    eye = np.eye(n)
    vec = np.vstack([eye, -1j * eye])
    for k, w in enumerate(omega):
        a_w = np.block([[np.zeros((n, n)), -w * eye], [w * eye, np.zeros((n, n))]])
        e_c = plant_lin.base_pose - w * w * plant_lin.base_acceleration  # on c
        e_s = -w * plant_lin.base_twist  # on s
        # the coupling block is linear in E: scale E to unit size (fewer squarings in expm)
        scale = max(float(np.abs(e_c).max()), float(np.abs(e_s).max()), 1e-300)
        e_w = np.zeros((n_x, 2 * n))
        e_w[n_a:, :n] = e_c / scale
        e_w[n_a:, n:] = e_s / scale
        a_aug = np.block([[a, e_w], [np.zeros((2 * n, n_x)), a_w]])
        b_aug = np.vstack([b, np.zeros((2 * n, n_a))])
        disc = ct.c2d(ct.ss(a_aug, b_aug, np.eye(n_x + 2 * n), 0), sample_time, "zoh")
        out[k] = scale * (disc.A[:n_x, n_x:] @ vec)
    return out


def extrapolation(lead: float, sample_time: float, omega: np.ndarray) -> np.ndarray:
    """(nf, 3, 3) the Taylor prediction of :func:`~itd_pin.control.controller.extrapolate`.

    Acting on (pose, twist, acceleration) phasors; jerk = (1 − z⁻¹)/T · acceleration.
    """
    z_inv = np.exp(-1j * omega * sample_time)
    jerk = (1.0 - z_inv) / sample_time
    one = np.ones_like(jerk)
    zero = np.zeros_like(jerk)
    l2, l3 = lead * lead / 2.0, lead**3 / 6.0
    rows = [
        [one, lead * one, l2 + l3 * jerk],
        [zero, one, lead + l2 * jerk],
        [zero, zero, one + lead * jerk],
    ]
    return np.moveaxis(np.array(rows), -1, 0)


def reference_injection(
    lin: ControllerLinearisation,
    cfg: ControllerConfig,
    omega: np.ndarray,
    delay: float,
    signal: np.ndarray | None = None,
) -> np.ndarray:
    """(nf, n_a, n_b) complex: the controller's force per unit base phasor, actuator error
    aside: ``M_q (Ω² δq_d + 2Ω δq̇_d) + δM_q Ω² e₀ + δF_FF + δF_gravity``.

    The controller's timing paths (:class:`ControllerConfig`): the reference path sees
    the base ``delay + reference_delay`` late, predicted by ``delay_compensation``; the
    feed-forward ``delay + feedforward_delay`` late, predicted by ``delay_compensation``
    then by ``feedforward_lead`` (``ff_lead`` plus half a sample when the hold is
    compensated); gravity rides with the feed-forward, or with the reference path when
    ``gravity_path == "reference"`` and the two paths differ (as ``Controller.plan``).

    ``signal``: (nf, 3) complex, the measured base pose, twist and acceleration phasors per
    unit input (default ``(1, jω, (jω)²)``: the base's own motion; ``(1, 0, 0)`` gives the
    force per unit error of the measured pose alone, as a base sensing's error enters).
    """
    t = cfg.sample_time
    jw = 1j * omega
    if signal is None:  # (nf, 3): b, ḃ, b̈ per unit b
        signal = np.stack([np.ones_like(jw), jw, jw * jw], axis=1)

    def measured(latency, leads):
        s = signal * np.exp(-jw * latency)[:, None]
        for lead in leads:
            if lead > 0:
                s = np.einsum("fab,fb->fa", extrapolation(lead, t, omega), s)
        return s  # (nf, 3)

    def through(gains, s):
        return (
            s[:, 0, None, None] * gains["pose"]
            + s[:, 1, None, None] * gains["twist"]
            + s[:, 2, None, None] * gains["acceleration"]
        )

    ref_delay = delay + cfg.reference_delay
    ff_delay = delay + cfg.feedforward_delay
    lead = cfg.feedforward_lead
    s_ref = measured(ref_delay, (cfg.delay_compensation,))
    s_ff = measured(ff_delay, (cfg.delay_compensation, lead))
    separate = cfg.gravity_compensation and cfg.gravity_path == "reference"
    separate = separate and (cfg.reference_samples != cfg.feedforward_samples or lead > 0)
    w = cfg.omega
    q_d, qd_d = through(lin.q_d, s_ref), through(lin.qd_d, s_ref)
    force = np.einsum("ab,fbc->fac", lin.mass_matrix, w * w * q_d + 2.0 * w * qd_d)
    force += through(lin.mass_pd, s_ref) + through(lin.feedforward, s_ff)
    return force + through(lin.gravity, s_ref if separate else s_ff)


__all__ = [
    "closed_loop",
    "continuous",
    "discrete_response",
    "extrapolation",
    "injection",
    "injection_discretised",
    "pd_gain",
    "reference_injection",
    "stable_omega_range",
]
