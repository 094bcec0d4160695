r"""Linearised frequency response of the sampled-data loop: base motion → tool deviation.

The loop as :func:`~itd_pin.simulation.loop.simulate` runs it: every sample
``T`` the controller reads the sliders (exactly) and the base (``delay`` [s]
late), computes PD + feed-forward and holds the force (zero-order hold) while
the continuous plant moves under the continuous base motion. About a tool pose
held at rest (derivation: ``docs/FREQUENCY.md``):

* the plant, linearised by Pinocchio (:func:`~itd_pin.analysis.linearise.linearise_plant`):
  :math:`\dot x = A x + B F + E(w)`, :math:`x = (\delta q_s, \delta\dot q_s)`;
* the base motion of one axis, :math:`b(t) = \mathrm{Re}\,e^{j\omega t}`, generated
  by a continuous exosystem :math:`\dot w = A_w w` (an oscillator per axis) that
  drives the plant through ``E``. The augmented pair ``(A, E; A_w)`` is discretised
  with a zero-order hold on ``F`` only (``control.c2d``): the exosystem's state
  is not held, so the base motion *between* samples enters exactly;
* the controller's signals, linear in the sampled base measurement
  :math:`b(kT - d) = e^{-j\omega d} b(kT)` (each delay exact, any fraction of a
  sample), the references, mass-matrix and feed-forward gains of
  :func:`~itd_pin.analysis.linearise.linearise_controller`, and the Taylor
  prediction of ``delay_compensation`` / ``ff_lead`` with its backward-difference
  jerk :math:`(1 - z^{-1})/T` in the z-domain;
* the discrete closed loop :math:`x_{k+1} = (\Phi - \Gamma K) x_k + \Gamma r + d`
  (``control.feedback``) evaluated at :math:`z = e^{j\omega T}` (``frequency_response``).

The result is the complex transfer at the controller's sample instants — the
samples :meth:`SimulationResult.transfer` fits a sine to — from each base axis
(translation [m] or rotation [rad], base axes) to the tool's deviation (world
axes) at the tool centre and at the drill tip.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np
import pinocchio as pin

from itd_pin.analysis.linearise import (
    ControllerLinearisation,
    LinearisableRobot,
    PlantLinearisation,
    check_robot,
    equilibrium,
    linearise_controller,
    linearise_plant,
)
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion import AXES
from itd_pin.simulation.plant import Plant, PlantConfig

POINTS = ("tool", "drill_tip")
"""Where the tool deviation is taken: the tool frame's origin or the drill tip."""
TREMOR_BAND_HZ = (8.0, 12.0)
"""[Hz] physiological tremor."""


class UnstableLoopError(InvalidInputError):
    """The sampled closed loop is unstable: no steady-state response exists.

    Attributes:
        argument: the setting responsible (``"omega"``).
        poles: closed-loop poles outside the unit circle (z-plane).
        omega: [rad/s] the servo gain that causes them.
        stable_omega: ``(lo, hi)`` [rad/s] the range of Ω with a stable loop at this
            sample time and pose (``None`` if none was found).
    """

    def __init__(self, poles: np.ndarray, omega: float, sample_time: float, stable_omega):
        self.poles = np.asarray(poles)
        self.omega = omega
        self.stable_omega = stable_omega
        shown = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j (|z| = {abs(p):.4g})" for p in poles[:4])
        more = f" and {len(poles) - 4} more" if len(poles) > 4 else ""
        if stable_omega is None:
            fix = "no servo frequency gives a stable loop at this sample time"
        else:
            fix = (
                f"stable for omega in [{stable_omega[0]:.4g}, {stable_omega[1]:.4g}] 1/s at "
                f"sample_time {sample_time:g} s"
            )
        super().__init__(
            "omega",
            f"the closed loop is unstable with omega = {omega:g} 1/s "
            f"and sample_time = {sample_time:g} s: poles {shown}{more} lie outside the unit "
            f"circle; {fix}",
        )


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """Complex transfer from base motion to tool deviation at each frequency.

    Entry ``[k, i, j]``: deviation on axis ``i`` (world axes: x, y, z [m]; rx, ry,
    rz rotation vector [rad]) per unit amplitude of base motion on axis ``j``
    (base axes; [m] or [rad]) at ``frequency_hz[k]``, sampled at the controller's
    instants.

    Attributes:
        frequency_hz: (nf,) [Hz].
        tool: (nf, 6, 6) complex, at the tool frame's origin.
        drill_tip: (nf, 6, 6) complex, at the drill tip.
        poles: closed-loop poles (z-plane, sample time ``settings['sample_time_s']``).
        settings: what was analysed (JSON-serialisable).
    """

    frequency_hz: np.ndarray
    tool: np.ndarray
    drill_tip: np.ndarray
    poles: np.ndarray
    settings: dict = field(default_factory=dict)

    def matrix(self, point: str = "tool") -> np.ndarray:
        """(nf, 6, 6) complex transfer at ``point`` (``"tool"`` or ``"drill_tip"``)."""
        if point not in POINTS:
            raise InvalidInputError("point", f"expected one of {POINTS}, got {point!r}")
        return self.tool if point == "tool" else self.drill_tip

    def on_axis(self, axis: str, point: str = "tool") -> np.ndarray:
        """(nf,) complex transfer from ``axis`` to the deviation on the same axis.

        Its magnitude is what :meth:`SimulationResult.transfer_factor` measures.
        """
        if axis not in AXES:
            raise InvalidInputError("axis", f"expected one of {AXES}, got {axis!r}")
        k = AXES.index(axis)
        return self.matrix(point)[:, k, k]

    def transfer(self, axis: str, point: str = "tool") -> np.ndarray:
        """(nf,) on-axis amplitude ratio (``|deviation| / |base amplitude|``)."""
        return np.abs(self.on_axis(axis, point))

    def phase_deg(self, axis: str, point: str = "tool") -> np.ndarray:
        """(nf,) [deg] on-axis phase of the deviation against the base motion."""
        return np.rad2deg(np.angle(self.on_axis(axis, point)))


def _check_frequencies(frequencies_hz, sample_time: float) -> np.ndarray:
    try:
        f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    except (TypeError, ValueError):
        raise InvalidInputError(
            "frequencies_hz", f"expected numbers [Hz], got {frequencies_hz!r}"
        ) from None
    nyquist = 0.5 / sample_time
    if f.ndim != 1 or f.size == 0:
        raise InvalidInputError("frequencies_hz", "expected a non-empty 1-D sequence [Hz]")
    if not np.all(np.isfinite(f)):
        raise InvalidInputError("frequencies_hz", f"contains NaN or inf: {f[~np.isfinite(f)]}")
    if np.any(f <= 0):
        raise InvalidInputError("frequencies_hz", f"must be > 0 Hz, got {float(f[f <= 0][0]):g} Hz")
    if np.any(f >= nyquist):
        raise InvalidInputError(
            "frequencies_hz",
            f"{float(f[f >= nyquist][0]):g} Hz is not below the controller's Nyquist frequency "
            f"{nyquist:g} Hz (sample_time {sample_time:g} s)",
        )
    return f


def check_pose(robot: LinearisableRobot, tool_in_base) -> np.ndarray:
    """Validate ``tool_in_base`` (4, 4) against the robot's workspace box.

    Raises:
        InvalidInputError: not a rigid transform, or outside ``±workspace_translation``
            / ``±workspace_rotation`` about home (the message gives the offset and the box).
    """
    from itd_pin._validation import as_float_array, check_homogeneous

    pose = as_float_array(tool_in_base, "tool_in_base", (4, 4))
    check_homogeneous(pose, "tool_in_base")
    p = robot.params
    home = p.tool_home_in_base
    offset = np.r_[pose[:3, 3] - home[:3, 3], pin.rpy.matrixToRpy(home[:3, :3].T @ pose[:3, :3])]
    box = np.r_[p.workspace_translation, p.workspace_rotation]
    outside = np.abs(offset) > box * (1.0 + 1e-9) + 1e-15
    if np.any(outside):
        k = int(np.argmax(outside))
        unit = "m" if k < 3 else "rad"
        raise InvalidInputError(
            "tool_in_base",
            f"outside the workspace: offset {offset[k]:.6g} {unit} on {AXES[k]} about home "
            f"exceeds ±{box[k]:.6g} {unit} (RobotParams.workspace_translation / "
            "workspace_rotation)",
        )
    return pose


def _extrapolation(lead: float, sample_time: float, omega: np.ndarray) -> np.ndarray:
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


def stable_omega_range(
    plant_lin: PlantLinearisation, mass_matrix: np.ndarray, sample_time: float
) -> tuple[float, float] | None:
    """[rad/s] the widest interval of servo frequencies Ω giving a stable sampled loop.

    Scans Ω on a log grid from 0.1 1/s to 20/T and refines the ends by bisection
    (closed-loop poles of ``Φ − Γ K(Ω)``, the plant discretised once).
    """
    a, b = _continuous(plant_lin)
    disc = ct.c2d(ct.ss(a, b, np.eye(12), 0), sample_time, "zoh")

    def stable(w: float) -> bool:
        poles = np.linalg.eigvals(disc.A - disc.B @ _pd_gain(mass_matrix, w))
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


def _continuous(plant_lin: PlantLinearisation) -> tuple[np.ndarray, np.ndarray]:
    n = 6
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = plant_lin.stiffness
    a[n:, n:] = plant_lin.damping
    b = np.zeros((2 * n, n))
    b[n:] = plant_lin.force_gain
    return a, b


def _pd_gain(mass_matrix: np.ndarray, omega: float) -> np.ndarray:
    return np.hstack([omega * omega * mass_matrix, 2.0 * omega * mass_matrix])


def _closed_loop(plant_lin: PlantLinearisation, mass_matrix: np.ndarray, omega, sample_time):
    """The discrete closed loop: inputs (r (6) on the force, d (12) on the state), outputs
    (x (12), tool (6), drill tip (6)); and its poles."""
    a, b = _continuous(plant_lin)
    c = np.vstack(
        [np.eye(12), np.hstack([plant_lin.tool[:, :6], np.zeros((6, 6))]),
         np.hstack([plant_lin.drill_tip[:, :6], np.zeros((6, 6))])]
    )  # fmt: skip
    disc = ct.c2d(ct.ss(a, b, np.eye(12), 0), sample_time, "zoh")
    plant_d = ct.ss(disc.A, np.hstack([disc.B, np.eye(12)]), c, 0, dt=sample_time)
    gain = np.zeros((18, 24))
    gain[:6, :12] = _pd_gain(mass_matrix, omega)
    loop = ct.feedback(plant_d, ct.ss([], [], [], gain, dt=sample_time), sign=-1)
    return loop, np.linalg.eigvals(loop.A)


def _injection(plant_lin: PlantLinearisation, omega: np.ndarray, sample_time: float):
    """(nf, 12, 6) complex: the state increment over one sample caused by the continuous
    base motion (unit phasor per base axis), the plant's force held at zero.

    The oscillator ``ẇ = A_w w`` (per axis: ``c = cos ωt``, ``s = sin ωt``) drives the
    plant through ``E_b b + E_ḃ ḃ + E_b̈ b̈``; the augmented system is discretised
    (``control.c2d``, zero-order hold on the force only) and its coupling block applied
    to the oscillator's eigenvector ``(e_i, −j e_i)`` for ``e^{jωt}``.
    """
    a, b = _continuous(plant_lin)
    n = 6
    out = np.empty((omega.size, 12, n), dtype=complex)
    eye = np.eye(n)
    vec = np.vstack([eye, -1j * eye])
    for k, w in enumerate(omega):
        a_w = np.block([[np.zeros((n, n)), -w * eye], [w * eye, np.zeros((n, n))]])
        e_c = plant_lin.base_pose - w * w * plant_lin.base_acceleration  # on c
        e_s = -w * plant_lin.base_twist  # on s
        # the coupling block is linear in E: scale E to unit size (fewer squarings in expm)
        scale = max(float(np.abs(e_c).max()), float(np.abs(e_s).max()), 1e-300)
        e_w = np.zeros((12, 2 * n))
        e_w[n:, :n] = e_c / scale
        e_w[n:, n:] = e_s / scale
        a_aug = np.block([[a, e_w], [np.zeros((2 * n, 12)), a_w]])
        b_aug = np.vstack([b, np.zeros((2 * n, n))])
        disc = ct.c2d(ct.ss(a_aug, b_aug, np.eye(24), 0), sample_time, "zoh")
        out[k] = scale * (disc.A[:12, 12:] @ vec)
    return out


def _reference_injection(
    lin: ControllerLinearisation, cfg: ControllerConfig, omega: np.ndarray, delay: float
) -> np.ndarray:
    """(nf, 6, 6) complex: the controller's force per unit base phasor, slider error aside:
    ``M_q (Ω² δq_d + 2Ω δq̇_d) + δM_q Ω² e₀ + δF_FF + δF_gravity``.

    The controller's timing paths (:class:`ControllerConfig`): the reference path sees
    the base ``delay + reference_delay`` late, predicted by ``delay_compensation``; the
    feed-forward ``delay + feedforward_delay`` late, predicted by ``delay_compensation``
    then by ``feedforward_lead`` (``ff_lead`` plus half a sample when the hold is
    compensated); gravity rides with the feed-forward, or with the reference path when
    ``gravity_path == "reference"`` and the two paths differ (as ``Controller.plan``).
    """
    t = cfg.sample_time
    jw = 1j * omega
    signal = np.stack([np.ones_like(jw), jw, jw * jw], axis=1)  # (nf, 3): b, ḃ, b̈ per unit b

    def measured(latency, leads):
        s = signal * np.exp(-jw * latency)[:, None]
        for lead in leads:
            if lead > 0:
                s = np.einsum("fab,fb->fa", _extrapolation(lead, t, omega), s)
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


def _check_delay(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number of seconds, got {value!r}")
    if not (np.isfinite(value) and value >= 0):
        raise InvalidInputError(name, f"must be a finite number >= 0 s, got {value}")
    return float(value)


def frequency_response(
    robot: LinearisableRobot,
    tool_in_base,
    controller: Controller | ControllerConfig | None = None,
    frequencies_hz=None,
    *,
    delay: float = 1e-3,
    plant: PlantConfig | None = None,
    base_in_world=None,
) -> FrequencyResponse:
    """Transfer from base motion to tool deviation of the sampled loop, about a pose at rest.

    Args:
        robot: the controller's model of the robot (the plant may differ: ``plant``).
        tool_in_base: (4, 4) pose held (inside the workspace box).
        controller: a :class:`Controller` or its config (default: Ω = 60 1/s, closed form).
        frequencies_hz: (nf,) [Hz], each in (0, Nyquist of the controller); default
            200 log-spaced from 0.1 Hz to 50 Hz.
        delay: [s] base-sensor latency (``BaseSensor.delay``; default one 1 ms sample),
            any value >= 0 (not only whole samples).
        plant: :class:`PlantConfig` (strut model, friction, true parameters); its
            integration settings do not matter to the linear model.
        base_in_world: (4, 4) base pose at rest (default identity).

    Returns:
        :class:`FrequencyResponse`.

    Raises:
        InvalidInputError: frequencies <= 0, NaN or at/above Nyquist; a pose outside the
            workspace; a negative delay.
        UnstableLoopError: the sampled closed loop is unstable (poles and the stable Ω range).
    """
    return frequency_responses(
        robot, tool_in_base, [controller], frequencies_hz, delay=delay, plant=plant,
        base_in_world=base_in_world,
    )[0]  # fmt: skip


def frequency_responses(
    robot: LinearisableRobot,
    tool_in_base,
    controllers,
    frequencies_hz=None,
    *,
    delay: float = 1e-3,
    plant: PlantConfig | None = None,
    base_in_world=None,
) -> list[FrequencyResponse]:
    """:func:`frequency_response` for several controllers, sharing the plant's linearisation
    and its disturbance path where their operating points coincide.

    Args:
        controllers: sequence of :class:`Controller`, :class:`ControllerConfig` or ``None``
            (the others as in :func:`frequency_response`).
    """
    check_robot(robot)
    ctrls = [c if isinstance(c, Controller) else Controller(robot, c) for c in controllers]
    if not ctrls:
        raise InvalidInputError("controllers", "expected at least one controller")
    delay = _check_delay("delay", delay)
    pose = check_pose(robot, tool_in_base)
    if base_in_world is None:
        base = np.eye(4)
    else:
        from itd_pin._validation import as_float_array, check_homogeneous

        base = as_float_array(base_in_world, "base_in_world", (4, 4))
        check_homogeneous(base, "base_in_world")
    if plant is not None and not isinstance(plant, PlantConfig):
        raise InvalidInputError("plant", f"expected a PlantConfig, got {type(plant).__name__}")
    pl = Plant(robot, plant)
    tool_in_world = base @ pose
    cache: dict = {}
    out = []
    for ctrl in ctrls:
        cfg = ctrl.config
        t = cfg.sample_time
        default = np.geomspace(0.1, min(50.0, 0.45 / t), 200)
        f = _check_frequencies(default if frequencies_hz is None else frequencies_hz, t)
        omega = 2.0 * np.pi * f
        lin_c0 = linearise_controller(ctrl, tool_in_world, base)
        q_eq = equilibrium(pl, ctrl, tool_in_world, base, lin_c0)
        key = (np.round(q_eq, 13).tobytes(), t, f.tobytes())
        if key not in cache:
            lin_p = linearise_plant(pl, q_eq)
            cache[key] = (lin_p, _injection(lin_p, omega, t))
        lin_p, d = cache[key]
        error0 = lin_c0.q_d0 - lin_p.slider_q
        lin_c = (
            linearise_controller(ctrl, tool_in_world, base, error0)
            if np.abs(error0).max() > 0
            else lin_c0
        )
        loop, poles = _closed_loop(lin_p, lin_c.mass_matrix, cfg.omega, t)
        unstable = poles[np.abs(poles) >= 1.0]
        if unstable.size:
            raise UnstableLoopError(
                unstable, cfg.omega, t, stable_omega_range(lin_p, lin_c.mass_matrix, t)
            )
        g = np.moveaxis(loop.frequency_response(omega).complex, -1, 0)  # (nf, 24, 18)
        r = _reference_injection(lin_c, cfg, omega, delay)  # (nf, 6, 6)
        y = np.einsum("fyu,fuj->fyj", g[:, 12:, :6], r)
        y += np.einsum("fyu,fuj->fyj", g[:, 12:, 6:], d)
        tool = y[:, :6] + lin_p.tool[None, :, 6:]
        tip = y[:, 6:] + lin_p.drill_tip[None, :, 6:]
        settings = {
            "feedforward": cfg.feedforward,
            "omega_rad_s": cfg.omega,
            "sample_time_s": t,
            "delay_s": delay,
            "reference_delay_s": cfg.reference_delay,
            "feedforward_delay_s": cfg.feedforward_delay,
            "gravity_path": cfg.gravity_path,
            "hold": cfg.hold,
            "ff_lead_s": cfg.ff_lead,
            "delay_compensation_s": cfg.delay_compensation,
            "gravity_compensation": cfg.gravity_compensation,
            "plant_strut_model": pl.config.strut_model,
            "plant_friction": pl.config.friction is not None,
            "plant_params_differ": pl.robot.params != robot.params,
            "tool_in_base": pose.tolist(),
            "static_error_m": error0.tolist(),
            "max_pole_abs": float(np.abs(poles).max()),
        }
        out.append(FrequencyResponse(f, tool, tip, poles, settings))
    return out


__all__ = [
    "POINTS",
    "TREMOR_BAND_HZ",
    "FrequencyResponse",
    "UnstableLoopError",
    "check_pose",
    "frequency_response",
    "frequency_responses",
    "stable_omega_range",
]
