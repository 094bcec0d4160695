r"""What the re-simulation's realistic plant adds to the criteria's linear loop, predicted by the
toolkit's own machinery: the actuators' friction and the base sensing's error, through the
linearised sampled-data loop.

The loop is linear about the tool held at home (:mod:`itd_pin.analysis.frequency`: the plant's
and the controller's linearisations, the sampled PD closed at Ω), its state
``x = (δq_a, δq̇_a)`` the actuators' deviation from rest. Three inputs drive it over a record
``[0, duration]`` at the controller's sample instants:

* the hand's motion, the base measured ``delay`` late: its steady state tone by tone (the
  criteria's transfer, :func:`~itd_pin.analysis.sampled.reference_injection` and
  :func:`~itd_pin.analysis.sampled.injection`, at each tone's own frequency);
* the base sensing's error ``e_c(t)`` (measured minus the true motion ``delay`` late, for the
  pose, twist and acceleration the controller reads): not modelled but drawn, the draws
  ``simulate(..., seed)`` makes (:func:`sensing_error`), through the loop's transfer from
  each measured signal (as :mod:`itd_pin.design._sensed_loop`);
* friction ``F_f(q̇_a) = -(c q̇_a + F_c tanh(q̇_a / v_s))``
  (:class:`~itd_pin.simulation.friction.Friction`, the plant's model), a force on the
  actuators that depends on their rates, which the hand's motion sets (the sliders move to
  hold the tool still). The rates solve

  .. math::

      \dot q_a = \dot q_a^{open} + G_{\dot q f} * F_f(\dot q_a)

  (``q̇_a^open`` the rates without friction; ``G_{q̇ f}`` the loop's response to a continuous
  actuator force, which enters over one sample from rest as the state increment
  ``(e^{jωT} − e^{AT})(jω − A)^{-1} B``), by Newton–Krylov
  (:func:`scipy.optimize.newton_krylov`, GMRES preconditioned by the loop with the
  friction's mean slope) to a rate residual of :data:`RATE_TOL`. That covers sticking: the
  smoothed Coulomb friction is solved as the force it is at every sample, not linearised
  (on the Gough–Stewart default its 0.2 N exceed every force the load needs and the legs
  stick; predicted and re-simulated agree to 0.02 dB and 0.7 %).

The sensing's error and the friction start at t = 0 and enter by linear convolution (FFTs
zero-padded by one second, the loop's memory: its slowest pole decays as e^{-Ω t}). The tip's
deviation and the actuator force follow through the same loop: the force applied is the
controller's, ``u = r − K_PD x`` about the holding force at rest.

The re-simulation it is compared with must resolve that friction: near rest it is a stiff
damper (``coulomb / smoothing_velocity``, 200 N s/m by default), and on light actuators the
plant's explicit Runge–Kutta at the default 1 ms step is past its stability limit and
chatters (the Gough–Stewart default read 5.36 dB there, against 0.59 dB at 0.1 ms and in the
prediction). :func:`plant_step` gives the re-simulation the step that resolves it
(:func:`friction_rate`, :data:`STIFF_STEP`).

What it leaves out: the plant's nonlinearity beyond friction (the linearisation about home;
on the ITD II default its force differs from the batched closed-loop inverse dynamics over the
load by 0.19 % at the peak) and the start of the run (the record after ``settle_s`` is read).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RATE_TOL = 1e-9
"""[m/s] the fixed point's largest rate residual accepted."""
NEWTON_ITERATIONS = 200
"""The Newton–Krylov iterations allowed for the friction's steady state."""


@dataclass(frozen=True, eq=False)
class RealisticPrediction:
    """The loop's periodic steady state over one period of the design load.

    Attributes:
        time: (N,) [s] the controller's sample instants over one period.
        tip: (N, 3) [m] the working tip's deviation (world axes).
        force: (N, n_a) [N or N m] the actuator force the controller applies.
        speed: (N, n_a) [m/s or rad/s] the actuator rates.
        friction: (N, n_a) [N or N m] the friction force on the actuators.
        attenuation_db: the criteria's attenuation of ``tip`` (every load tone's amplitude).
        peak_force_N: the largest ``|force|``.
    """

    time: np.ndarray
    tip: np.ndarray
    force: np.ndarray
    speed: np.ndarray
    friction: np.ndarray
    attenuation_db: float
    peak_force_N: float


def _force_injection(a: np.ndarray, b: np.ndarray, omega: np.ndarray, t: float) -> np.ndarray:
    r"""(nf, 2 n_a, n_a): the state increment over one sample from rest of
    :math:`\dot x = A x + B F e^{j\omega t}`, :math:`(e^{j\omega T} I - e^{AT})(j\omega I - A)^{-1}
    B`; at ω = 0 the hold's :math:`\int_0^T e^{As} ds\, B` (``A`` may be singular there)."""
    import scipy.linalg

    n_x, n_u = b.shape
    aug = np.zeros((n_x + n_u, n_x + n_u))
    aug[:n_x, :n_x], aug[:n_x, n_x:] = a, b
    e = scipy.linalg.expm(aug * t)
    phi, gamma = e[:n_x, :n_x], e[:n_x, n_x:]
    out = np.empty((omega.size, n_x, n_u), dtype=complex)
    zero = omega == 0.0
    out[zero] = gamma
    w = omega[~zero]
    jw = 1j * w[:, None, None]
    x = np.linalg.solve(jw * np.eye(n_x) - a, np.broadcast_to(b, (w.size, n_x, n_u)))
    out[~zero] = np.exp(1j * w * t)[:, None, None] * x - np.einsum("ab,fbj->faj", phi, x)
    return out


def attenuation_of_tip(time: np.ndarray, tip: np.ndarray, load, band_hz) -> float:
    """The criteria's attenuation of a tip deviation record: every tone of ``load`` fitted by
    least squares on ``(time, tip)`` (a record of whole periods: the basis is orthogonal), the
    band's tones' power over the hand's there, as the load weights them (its amplitudes).

    Raises:
        InvalidInputError: the record does not resolve the load's tones (the basis's
            condition number above ``report.MAX_CONDITION``), or no tremor tone in the band.
    """
    from itd_pin.design.load import tremor_frequencies
    from itd_pin.exceptions import InvalidInputError

    band = tremor_frequencies(band_hz)
    if band.size == 0:
        raise InvalidInputError("band_hz", f"no tremor tone inside {band_hz} Hz")
    tones = np.unique(load.motion.frequencies[:, :3])
    w = 2.0 * np.pi * tones
    t = np.asarray(time, dtype=float)
    basis = np.column_stack([np.sin(np.outer(t, w)), np.cos(np.outer(t, w)), np.ones_like(t)])
    cond = np.linalg.cond(basis)
    if not cond <= MAX_CONDITION:
        raise InvalidInputError(
            "duration_s",
            f"the settled record ({t[-1] - t[0]:.3g} s) does not resolve the load's tones "
            f"(spacing {np.diff(tones).min():g} Hz; the fit's condition number {cond:.3g}): "
            "run at least the settling time plus one period of the load",
        )
    coef = np.linalg.lstsq(basis, tip, rcond=None)[0]
    k = tones.size
    power_tip = coef[:k] ** 2 + coef[k : 2 * k] ** 2  # (tones, 3)
    in_band = np.isin(np.round(tones, 9), np.round(band, 9))
    amp = load.motion.amplitudes[:, :3]
    in_load = np.isin(np.round(load.motion.frequencies[:, :3], 9), np.round(band, 9))
    power_hand = float(np.sum((amp * in_load) ** 2))
    return -10.0 * math.log10(float(power_tip[in_band].sum()) / power_hand)


def _linear_loop(member, target) -> tuple:
    """``(controller config, plant linearisation, controller linearisation, loop)``: the
    criteria's sampled loop about the tool held at home (:mod:`itd_pin.analysis.frequency`).

    Raises:
        UnstableLoopError: the sampled loop is unstable.
    """
    from itd_pin.analysis.frequency import _setup, stable_loop
    from itd_pin.analysis.linearise import equilibrium, linearise_controller, linearise_plant

    home = member.chain.workspace.home
    ctrls, _, pose, base, pl = _setup(member.loop_robot, home, [target.controller()], 0.0,
                                      None, None)  # fmt: skip
    ctrl = ctrls[0]
    tool_in_world = base @ pose
    lin_c0 = linearise_controller(ctrl, tool_in_world, base)
    lin_p = linearise_plant(pl, equilibrium(pl, ctrl, tool_in_world, base, lin_c0))
    lin_c, loop, _, _ = stable_loop(lin_p, lin_c0, ctrl.config.omega, ctrl.config.sample_time)
    return ctrl.config, lin_p, lin_c, loop


STIFF_STEP = 2.0
"""The largest ``h λ`` a re-simulation's plant step ``h`` is given against the friction's
fastest rate ``λ`` (:func:`friction_rate`): the plant's explicit Runge–Kutta 4 is stable
up to 2.79 on the negative real axis, and the smoothed Coulomb friction is a stiff damper
near rest (its slope ``coulomb / smoothing_velocity``, 200 N s/m by default)."""


def friction_rate(member, target, friction) -> float:
    """[1/s] the fastest rate friction sets on the actuators at rest: the largest eigenvalue
    of ``M_a⁻¹ diag(∂F_f/∂q̇_a)`` at zero rate (``viscous + (coulomb + stribeck) /
    smoothing_velocity``; ``M_a`` the closure-reduced actuator inertia of the linearised
    plant; :func:`itd_pin.simulation.stiffness.friction_rate`). 0 without friction.

    On the defaults: 690 1/s on the ITD II (its 0.38 kg sliders), 16 500 1/s on the
    Gough–Stewart (light legs: a 1 ms step is 16 times past stability, and the run at that
    step chatters), 1 640 1/s on the Delta with :meth:`Friction.revolute
    <itd_pin.simulation.friction.Friction.revolute>`.
    """
    from itd_pin.simulation import stiffness

    if friction is None:
        return 0.0
    _, lin_p, _, _ = _linear_loop(member, target)
    return stiffness.friction_rate(friction, lin_p.force_gain)  # the plant's own rate


def plant_step(member, target, friction) -> float:
    """[s] the re-simulation's plant step: the controller's sample over the fewest whole
    sub-steps that keep ``h λ <= STIFF_STEP`` (:func:`friction_rate`)."""
    t_s = target.sample_time_s
    return t_s / max(1, math.ceil(t_s * friction_rate(member, target, friction) / STIFF_STEP))


MAX_CONDITION = 1e3
"""The largest condition number of the tones' least-squares basis accepted: a record shorter
than the tones' spacing resolves (1/Δf) makes the fit ill-conditioned and its amplitudes
meaningless."""


def sensing_error(sensing, motion, times: np.ndarray, seed: int, delay_s: float) -> dict:
    """``{kind: (N, 6)}``: the measured base's error against the true motion ``delay_s`` late
    (pose: ``log6(true⁻¹ measured)``; twist and acceleration: measured − true, base axes at
    rest) at the controller's ``times``, the draws those of ``simulate(..., seed=seed)`` (the
    first of ``SeedSequence(seed).spawn(2)``, as
    :func:`~itd_pin.design._estimate.estimation_error` draws them)."""
    import pinocchio as pin

    from itd_pin import motion as motions

    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
    measured = sensing.measure(motion, times, rng)
    true = motions.sample(motion, np.asarray(times, dtype=float) - delay_s)
    pose = np.array([pin.log6(np.linalg.inv(t) @ m).vector
                     for t, m in zip(true.pose, measured.pose, strict=True)])  # fmt: skip
    return {
        "pose": pose,
        "twist": measured.twist - true.twist,
        "acceleration": measured.acceleration - true.acceleration,
    }


def _friction_steady_state(rate_open: np.ndarray, rate_by_force: np.ndarray, friction,
                           n_fft: int) -> np.ndarray:  # fmt: skip
    r"""(N, n_a) [N or N m] the friction force of the rates that solve
    ``q̇_a = q̇_a^open + G_{q̇ f} * F_f(q̇_a)`` (module docstring), by Newton–Krylov to
    :data:`RATE_TOL`.

    Preconditioned by the same loop with the friction's slope held at its mean over the
    record per actuator, :math:`(I - G_{\dot q f}(\omega) \bar S)^{-1}` bin by bin (updated
    at every Newton step): the smoothed Coulomb friction is a stiff damper near rest
    (200 N s/m by default), and on light actuators (the Gough–Stewart's legs) the
    unpreconditioned Krylov solves took minutes.

    Args:
        rate_open: (N, n_a) the rates without friction.
        rate_by_force: (nf, n_a, n_a) the loop's rate response to a continuous actuator
            force at the FFT's bins (``n_fft // 2 + 1`` of them).
        friction: the :class:`~itd_pin.simulation.friction.Friction`, sized.
        n_fft: the zero-padded length of the linear convolution.

    Raises:
        ConvergenceError: the steady state is not found to :data:`RATE_TOL`.
    """
    import scipy.optimize
    import scipy.sparse.linalg

    from itd_pin.exceptions import ConvergenceError

    n_rec, n = rate_open.shape
    vs, vst = friction.smoothing_velocity, friction.stribeck_velocity

    def convolve(tf, x):
        spec = np.einsum("fyj,fj->fy", tf, np.fft.rfft(x, n=n_fft, axis=0))
        return np.fft.irfft(spec, n=n_fft, axis=0)[:n_rec]

    def residual(v):
        return v - rate_open - convolve(rate_by_force, friction.force(v))

    def slope(v):  # dF_f/dv, the Stribeck term's own derivative left out
        c = friction.coulomb + friction.stribeck * np.exp(-((v / vst) ** 2))
        return -(friction.viscous + c / (vs * np.cosh(v / vs) ** 2))

    class _MeanSlope(scipy.sparse.linalg.LinearOperator):
        def __init__(self):
            super().__init__(float, (n_rec * n, n_rec * n))
            self.update(rate_open, None)

        def update(self, v, f):
            s_bar = slope(np.asarray(v).reshape(n_rec, n)).mean(axis=0)
            self.inv = np.linalg.inv(np.eye(n) - rate_by_force * s_bar[None, None, :])

        def _matvec(self, r):
            spec = np.einsum("fyj,fj->fy", self.inv, np.fft.rfft(r.reshape(n_rec, n), n=n_fft,
                                                                  axis=0))  # fmt: skip
            return np.fft.irfft(spec, n=n_fft, axis=0)[:n_rec].ravel()

    try:
        rate = scipy.optimize.newton_krylov(
            residual,
            rate_open,
            f_tol=RATE_TOL,
            maxiter=NEWTON_ITERATIONS,
            method="gmres",
            inner_M=_MeanSlope(),
        )
    except scipy.optimize.NoConvergence as exc:
        last = np.asarray(exc.args[0]) if exc.args else rate_open
        raise ConvergenceError(
            f"the friction's steady state is not found to {RATE_TOL:g} m/s",
            float(np.abs(residual(last)).max()),
            NEWTON_ITERATIONS,
        ) from exc
    return friction.force(rate)


def predict(
    member,
    target,
    duration_s: float,
    settle_s: float,
    sensing=None,
    friction=None,
    seed: int = 0,
) -> RealisticPrediction:
    """The loop's response over ``[0, duration_s]`` to ``target``'s design load, with ``friction``
    on the actuators and the base measured by ``sensing`` (module docstring); read on the
    record after ``settle_s``, as :func:`~itd_pin.design.report.resimulate` reads its run.

    Args:
        member: the design (:meth:`~itd_pin.design.space.Family.member`).
        target: its :class:`~itd_pin.design.target.Target` (load, controller).
        duration_s: [s] the record.
        settle_s: [s] the transient dropped.
        sensing: the base sensing (a ``BaseSensing``: its error is run with ``seed``);
            ``None``: the base measured exactly ``target.delay_s`` late.
        friction: the actuators' :class:`~itd_pin.simulation.friction.Friction` (``None``:
            none).
        seed: the sensing's draws (``simulate``'s seed).

    Raises:
        UnstableLoopError: the sampled loop is unstable.
        ConvergenceError: the steady state with friction is not found to :data:`RATE_TOL`.
    """
    import pinocchio as pin

    from itd_pin.analysis.sampled import (
        continuous,
        discrete_response,
        injection,
        pd_gain,
        reference_injection,
    )
    from itd_pin.design._sensed_loop import KINDS

    home = member.chain.workspace.home
    cfg, lin_p, lin_c, loop = _linear_loop(member, target)
    t_s = cfg.sample_time
    n = lin_p.n_actuated
    rows = np.r_[np.arange(2 * n), 2 * n + np.arange(6)]  # the state, then the tool
    k_pd = pd_gain(lin_c.mass_matrix, cfg.omega)

    def transfers(omega):
        return discrete_response(loop, omega)[:, rows]

    def force_of(tf_r, tf):  # the controller's force: r - K_PD x
        return tf_r - np.einsum("ux,fxj->fuj", k_pd, tf[:, : 2 * n])

    # the hand's motion: its steady state, tone by tone (every tone at its own frequency)
    delay = target.delay_s if sensing is None else float(sensing.delay)  # the rest: its error
    load = target.load()
    m = load.motion
    n_rec = round(duration_s / t_s) + 1
    time = np.arange(n_rec) * t_s
    tones = np.unique(m.frequencies[:, :3])
    w_t = 2.0 * np.pi * tones
    g_t = transfers(w_t)
    r_t = reference_injection(lin_c, cfg, w_t, delay)
    hand = np.einsum("fyu,fuj->fyj", g_t[:, :, :n], r_t)
    hand += np.einsum("fyu,fuj->fyj", g_t[:, :, n:], injection(lin_p, w_t, t_s))
    hand[:, 2 * n :] += lin_p.tool[None, :, n:]
    hand = np.concatenate([hand, force_of(r_t, hand)], axis=1)  # rows: x, tool, force
    out = np.zeros((n_rec, hand.shape[1]))
    index = np.searchsorted(tones, m.frequencies[:, :3])
    for k in range(m.amplitudes.shape[0]):
        for j in range(3):  # a sin(w t + phi) = Im(a e^{j(w t + phi)})
            phasor = m.amplitudes[k, j] * np.exp(1j * (2.0 * np.pi * m.frequencies[k, j] * time
                                                       + m.phases[k, j]))  # fmt: skip
            out += np.imag(np.outer(phasor, hand[index[k, j], :, j]))
    # what enters over the record: the sensing's error, the friction (zero-padded by the
    # loop's memory, one second: a linear convolution from rest at t = 0)
    n_fft = n_rec + round(1.0 / t_s)
    w_l = 2.0 * np.pi * np.arange(n_fft // 2 + 1) / (n_fft * t_s)
    g_l = transfers(w_l)

    def convolve(tf, x):
        spec = np.einsum("fyj,fj->fy", tf, np.fft.rfft(x, n=n_fft, axis=0))
        return np.fft.irfft(spec, n=n_fft, axis=0)[:n_rec]

    if sensing is not None:
        error = sensing_error(sensing, m, time, seed, delay)
        for k, kind in enumerate(KINDS):
            unit = np.zeros((w_l.size, 3), dtype=complex)
            unit[:, k] = 1.0
            r = reference_injection(lin_c, cfg, w_l, 0.0, signal=unit)
            tf = np.einsum("fyu,fuj->fyj", g_l[:, :, :n], r)
            out += convolve(np.concatenate([tf, force_of(r, tf)], axis=1), error[kind])
    a, b = continuous(lin_p)
    by_force = np.einsum("fyu,fuj->fyj", g_l[:, :, n:], _force_injection(a, b, w_l, t_s))
    by_force = np.concatenate([by_force, force_of(np.zeros_like(by_force[:, :n]), by_force)],
                              axis=1)  # fmt: skip
    rate_open = out[:, n : 2 * n]
    f_fric = np.zeros((n_rec, n))
    if friction is not None:
        f_fric = _friction_steady_state(rate_open, by_force[:, n : 2 * n], friction.sized(n),
                                        n_fft)  # fmt: skip
        out += convolve(by_force, f_fric)
    tool = out[:, 2 * n : 2 * n + 6]
    tip_world = home[:3, :3] @ member.tip_in_tool
    tip = tool[:, :3] - tool[:, 3:] @ pin.skew(tip_world).T
    force = lin_p.holding_force + out[:, 2 * n + 6 :]
    keep = time >= settle_s
    return RealisticPrediction(
        time[keep], tip[keep], force[keep], out[keep, n : 2 * n], f_fric[keep],
        attenuation_of_tip(time[keep], tip[keep], load, target.band_hz),
        float(np.abs(force[keep]).max()),
    )  # fmt: skip


__all__ = [
    "MAX_CONDITION",
    "NEWTON_ITERATIONS",
    "RATE_TOL",
    "STIFF_STEP",
    "RealisticPrediction",
    "attenuation_of_tip",
    "friction_rate",
    "plant_step",
    "predict",
    "sensing_error",
]
