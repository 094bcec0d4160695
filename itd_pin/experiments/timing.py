r"""Analytic estimates of the closed loop's response to a base translation, per timing path.

Linearised about the home pose, the loop of the paper's Fig. 3 with a base
translation :math:`x_B = A\,e^{j\omega t}` along one axis gives the tool's error
in the world (derivation: ``docs/REPRODUCTION.md``, section "Timing model")

.. math::

   \frac{\varepsilon}{x_B} = T\,(1 - e^{-j\omega\tau_r})
   + \mu\,S\,(1 - e^{-j\omega\tau_f})
   + \frac{\gamma}{(j\omega + \Omega)^2}\,(1 - e^{-j\omega\tau_g})

(reference delay, feed-forward lag, gravity residual)

with :math:`S = s^2/(s+\Omega)^2` the servo's sensitivity, :math:`T = 1 - S`,
:math:`\mu` the sliders' share of the moving mass seen along the axis
(:func:`slider_share`), :math:`\gamma` the gravity stiffness along the axis
(:func:`gravity_stiffness`), and the lags :math:`\tau_r, \tau_f, \tau_g` of the
reference, feed-forward and gravity paths. PD only is the limit
:math:`\tau_f \to \infty` of the feed-forward term (no feed-forward: the factor
:math:`1 - e^{-j\omega\tau_f}` becomes 1). The zero-order hold adds half a
sample to every force it holds (:func:`path_lags`) and, inside the servo loop,
the lag :math:`e^{-sT_s/2}` on the PD force (:func:`sensitivity`). A computation
delay :math:`\tau_c` (the force applied one sample after the measurements it comes
from) adds :math:`\tau_c` to the PD's lag in the loop and to every feed-forward force;
rates obtained by backward differences of the measured pose (:data:`RATES`) lag
:math:`T_s/2` (the velocity: the first difference) and :math:`T_s` (the acceleration:
the second), which delays the reference's velocity and the feed-forward's inertial
term (:func:`path_lags`).

Each estimate is tested against :func:`itd_pin.simulation.loop.simulate`
(``tests/experiments/test_timing.py``) where its assumptions hold: small amplitude, the
controller's own model as the plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.control.feedforward import feeds_forward
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion import AXES
from itd_pin.robots.itd2.robot import Robot
from itd_pin.state import BodyState

if TYPE_CHECKING:
    from itd_pin.control.controller import ControllerConfig

RATES = ("sensed", "differenced")
"""Where the controller's base rates come from: ``"sensed"``, the sensor's twist and
acceleration at its latency (no lag of their own); ``"differenced"``, the first and second
backward differences of the measured pose
(:class:`~itd_pin.experiments.timing_sensing.DifferencedBase`), which lag half a sample
and one sample (:func:`rate_lags`)."""


def _positive(value, name: str, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number, got {value!r}")
    ok = np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise InvalidInputError(name, f"must be {'>=' if allow_zero else '>'} 0, got {value}")
    return float(value)


def _axis(axis: str) -> int:
    if axis not in AXES[:3]:
        raise InvalidInputError("axis", f"expected one of {AXES[:3]}, got {axis!r}")
    return AXES.index(axis)


def sensitivity(frequency: float, omega: float, hold: float = 0.0) -> complex:
    r"""The servo loop's sensitivity :math:`S(j\omega)` (tool error per unit disturbance).

    :math:`S = s^2 / (s^2 + (2\Omega s + \Omega^2) e^{-s h})` with :math:`h` the
    hold's lag on the PD force (``sample_time / 2`` for a zero-order hold; 0 gives
    :math:`s^2/(s+\Omega)^2`, magnitude :math:`\omega^2/(\omega^2+\Omega^2)`).

    Args:
        frequency: [Hz] of the disturbance (> 0).
        omega: [rad/s] servo frequency Ω (> 0).
        hold: [s] lag of the PD force in the loop (>= 0).
    """
    w = 2 * np.pi * _positive(frequency, "frequency")
    om = _positive(omega, "omega")
    s = 1j * w
    return complex(
        s * s / (s * s + (2 * om * s + om * om) * np.exp(-s * _positive(hold, "hold", True)))
    )


def _mass_terms(robot: Robot):
    p = robot.params
    home = p.tool_home_in_base
    jac = robot.actuator_jacobian(home)  # qd = J [v_T; w_T], base axes
    mq = robot.actuator_mass_matrix(home)
    ms = np.diag(p.slider_masses + 0.5 * p.strut_masses)  # eq. (19)'s sliders + strut halves
    return jac, mq, ms


def slider_share(robot: Robot, axis: str = "x") -> float:
    r"""The sliders' share :math:`\mu` of the moving mass seen by a base translation.

    A base acceleration drags the tool with it but not the sliders (they move
    along the base z only), so only the sliders' inertia has to be driven by
    the servo: the PD error is :math:`\mu S` of the disturbance, with
    :math:`\mu = [J^{-1} M_q^{-1} M_s J]_{aa}`, :math:`M_s = \mathrm{diag}(m_s + m_{strut}/2)`
    and :math:`M_q = J^{-T} \mathcal M_T J^{-1} + M_s` at the home pose.

    Args:
        robot: the model (plant = controller).
        axis: ``"x"``, ``"y"`` or ``"z"``.

    Returns:
        :math:`\mu` (dimensionless, in [0, 1] for a physical mass split).
    """
    k = _axis(axis)
    jac, mq, ms = _mass_terms(robot)
    share = np.linalg.solve(jac, np.linalg.solve(mq, ms @ jac))
    return float(share[k, k])


def gravity_stiffness(robot: Robot, axis: str = "x", step: float = 1e-4) -> float:
    r"""[1/s²] :math:`\gamma = [J^{-1} M_q^{-1} \partial G/\partial u]_{aa}`: how the gravity
    forces change when the tool moves along ``axis`` in the base.

    A gravity compensation fed with a base pose :math:`\tau_g` old is wrong by
    :math:`\partial G/\partial u \cdot \Delta u`; the servo turns that force into
    a tool error :math:`\gamma / (s+\Omega)^2` per unit displacement. The
    derivative is a central difference of the closed-form gravity forces
    (eq. 19 and the tool's weight) over ``step`` [m].
    """
    k = _axis(axis)
    jac, mq, _ = _mass_terms(robot)
    home = robot.params.tool_home_in_base
    base = BodyState.at_rest(np.eye(4))

    def gravity(du: float) -> np.ndarray:
        pose = home.copy()
        pose[k, 3] += du
        forces = robot.actuator_forces(BodyState.at_rest(pose), base, "closed_form")
        return np.asarray(forces.components["gravity"], dtype=float)

    dg = (gravity(step) - gravity(-step)) / (2 * step)  # [N/m] per actuator
    # a tool displacement u (tool space) is q = J u; the gravity forces change by dG/du_k
    return float(np.linalg.solve(jac, np.linalg.solve(mq, dg))[k])


@dataclass(frozen=True)
class PathLags:
    """Effective lags [s] of the three paths, the hold included (see :func:`path_lags`).

    Attributes:
        reference: τ_r of the kinematic reference.
        feedforward: τ_f of the feed-forward (``None``: no feed-forward, PD only).
        gravity: τ_g of the gravity compensation (``None``: no compensation).
        pd_hold: lag of the PD force inside the loop (half a sample, plus the computation
            delay).
        velocity: the reference's velocity lag beyond its pose's (0 for sensed rates,
            half a sample for differenced ones).
    """

    reference: float
    feedforward: float | None
    gravity: float | None
    pd_hold: float
    velocity: float = 0.0


def rate_lags(rates: str, sample_time: float) -> tuple[float, float]:
    r"""[s] ``(velocity, acceleration)`` lags of the controller's base rates beyond its pose's.

    The first backward difference of a signal sampled every ``T`` is its derivative half a
    sample back, :math:`(x(t) - x(t-T))/T = \dot x(t - T/2) + O(T^2)`; the second,
    :math:`(x(t) - 2x(t-T) + x(t-2T))/T^2 = \ddot x(t - T) + O(T^2)`: half a sample more.

    Args:
        rates: one of :data:`RATES`.
        sample_time: [s] ``T``.
    """
    if rates not in RATES:
        raise InvalidInputError("rates", f"expected one of {RATES}, got {rates!r}")
    ts = _positive(sample_time, "sample_time")
    return (0.0, 0.0) if rates == "sensed" else (0.5 * ts, ts)


def path_lags(config: ControllerConfig, sensor_delay: float, rates: str = "sensed") -> PathLags:
    """The lags each path of a :class:`~itd_pin.control.controller.ControllerConfig` sees.

    Every path sees the sensor's delay plus its own; the zero-order hold delays
    each held force by half a sample, which ``hold="compensated"`` cancels on
    the feed-forward and on the gravity forces (``ff_lead`` leads the
    feed-forward only). The computation delay ``τ_c`` delays the whole force: the PD's
    lag in the loop and every feed-forward force grow by ``τ_c``; the reference does not
    (it is as old as the encoder readings the PD compares it with). Differenced
    ``rates`` (:func:`rate_lags`) delay the reference's velocity by half a sample and the
    feed-forward's inertial term (the base acceleration) by one.

    Args:
        config: the controller's configuration.
        sensor_delay: [s] the base sensor's latency.
        rates: one of :data:`RATES`.
    """
    half = 0.5 * config.sample_time
    d = _positive(sensor_delay, "sensor_delay", True)
    comp = config.computation_delay
    v_lag, a_lag = rate_lags(rates, config.sample_time)
    ref = d + config.reference_delay
    ff = d + config.feedforward_delay + half - config.feedforward_lead + comp
    if not feeds_forward(config.feedforward):
        ff_lag = None
    else:
        ff_lag = ff + a_lag
    if not config.gravity_compensation:
        g_lag = None
    elif config.gravity_path == "reference":
        g_lag = ref + comp + (0.0 if config.hold == "compensated" else half)
    else:
        g_lag = ff
    return PathLags(
        reference=ref, feedforward=ff_lag, gravity=g_lag, pd_hold=half + comp, velocity=v_lag
    )


def _lag(w: float, tau: float | None) -> complex:
    """:math:`1 - e^{-j\\omega\\tau}`; no compensation at all (``None``) is 1."""
    return 1.0 + 0j if tau is None else complex(1.0 - np.exp(-1j * w * tau))


def transfer_estimate(
    frequency: float, omega: float, share: float, gamma: float, lags: PathLags
) -> complex:
    r"""Complex tool-error / base-displacement ratio of the linear timing model (module doc).

    Args:
        frequency: [Hz].
        omega: [rad/s] Ω.
        share: μ, :func:`slider_share`.
        gamma: [1/s²] γ, :func:`gravity_stiffness`.
        lags: :func:`path_lags`.

    Returns:
        The ratio; its magnitude is the transfer factor.
    """
    w = 2 * np.pi * _positive(frequency, "frequency")
    om = _positive(omega, "omega")
    sens = sensitivity(frequency, omega, lags.pd_hold)
    s = 1j * w
    if lags.velocity:  # the PD on a reference whose velocity lags its pose
        held = np.exp(-s * lags.pd_hold)
        loop = held * (2 * om * s + om * om)
        tracked = held * (om * om + 2 * om * s * np.exp(-s * lags.velocity))
        ref = (loop - tracked * np.exp(-s * lags.reference)) / (s * s + loop)
    else:
        ref = (1.0 - sens) * _lag(w, lags.reference)
    ff = share * sens * _lag(w, lags.feedforward)
    grav = gamma / ((s + om) ** 2) * _lag(w, lags.gravity) if gamma else 0.0
    return complex(ref + ff + grav)


def pd_transfer(frequency: float, omega: float, share: float, hold: float = 0.0) -> float:
    r"""PD-only transfer factor, undelayed reference, exact gravity: :math:`\mu |S(j\omega)|`.

    Without the hold: :math:`\mu\,\omega^2/(\omega^2+\Omega^2)`.
    """
    return float(abs(share * sensitivity(frequency, omega, hold)))


def reference_delay_floor(amplitude: float, frequency: float, delay: float) -> float:
    r"""[m] the error a reference computed from a base pose ``delay`` old leaves whatever the
    feed-forward: :math:`A\,\omega\,\tau_r` (first order; exact :math:`2A\sin(\omega\tau_r/2)`
    below the servo's bandwidth, where :math:`T \approx 1`)."""
    w = 2 * np.pi * _positive(frequency, "frequency")
    return (
        2.0
        * _positive(amplitude, "amplitude")
        * abs(np.sin(w * _positive(delay, "delay", True) / 2))
    )


def feedforward_lag(pd: float, frequency: float, lag: float) -> float:
    r"""Transfer factor of a feed-forward lagging by ``lag`` [s]: :math:`PD\cdot\omega\tau_f`
    (first order; exact :math:`2\,PD\,\sin(\omega\tau_f/2)`), reference undelayed."""
    w = 2 * np.pi * _positive(frequency, "frequency")
    return 2.0 * _positive(pd, "pd", True) * abs(np.sin(w * _positive(lag, "lag", True) / 2))


def gravity_residual(
    amplitude: float, frequency: float, omega: float, gamma: float, lag: float
) -> float:
    r"""[m] the error of a gravity compensation fed with a pose ``lag`` old:
    :math:`A\,|\gamma|\,\omega\tau_g / (\omega^2 + \Omega^2)` (first order in ωτ_g)."""
    w = 2 * np.pi * _positive(frequency, "frequency")
    om = _positive(omega, "omega")
    tau = _positive(lag, "lag", True)
    return float(
        _positive(amplitude, "amplitude")
        * abs(gamma)
        * 2
        * abs(np.sin(w * tau / 2))
        / (w * w + om * om)
    )


__all__ = [
    "RATES",
    "PathLags",
    "feedforward_lag",
    "gravity_residual",
    "gravity_stiffness",
    "path_lags",
    "pd_transfer",
    "rate_lags",
    "reference_delay_floor",
    "sensitivity",
    "slider_share",
    "transfer_estimate",
]
