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
axes) at each of the robot's output points (the tool centre, and the robot's own: the
ITD II's drill tip).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, check_homogeneous
from itd_pin.analysis.hooks import TOOL, LinearisableRobot, check_robot, owner, point_names
from itd_pin.analysis.hooks import settings as robot_settings
from itd_pin.analysis.linear_controller import ControllerLinearisation, with_static_error
from itd_pin.analysis.linearise import (
    PlantLinearisation,
    equilibrium,
    linearise_controller,
    linearise_plant,
)
from itd_pin.analysis.sampled import (
    closed_loop,
    discrete_response,
    injection,
    reference_injection,
    stable_omega_range,
)
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.feedforward import as_chain
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.motion import AXES
from itd_pin.simulation.plant import Plant, PlantConfig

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

    def __init__(
        self,
        poles: np.ndarray,
        omega: float,
        sample_time: float,
        stable_omega: tuple[float, float] | None,
    ) -> None:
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
        points: ``{name: (nf, 6, 6) complex}``: the transfer at each output point,
            ``"tool"`` (the tool frame's origin, :attr:`tool`) first, then the robot's own
            (the ITD II's ``"drill_tip"``; a :class:`~itd_pin.model.chain.ClosedChain` has
            only its tool).
        poles: closed-loop poles (z-plane, sample time ``settings['sample_time_s']``).
        settings: what was analysed (JSON-serialisable).
    """

    frequency_hz: np.ndarray
    points: dict[str, np.ndarray]
    poles: np.ndarray
    settings: dict = field(default_factory=dict)

    @property
    def tool(self) -> np.ndarray:
        """(nf, 6, 6) complex, at the tool frame's origin (``points["tool"]``)."""
        return self.points[TOOL]

    @property
    def drill_tip(self) -> np.ndarray | None:
        """Deprecated: ``points.get("drill_tip")`` (the ITD II's point; ``None`` without)."""
        warnings.warn(
            "FrequencyResponse.drill_tip is deprecated: use points['drill_tip'] or "
            "matrix('drill_tip')",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.points.get("drill_tip")

    def matrix(self, point: str = TOOL) -> np.ndarray:
        """(nf, 6, 6) complex transfer at ``point`` (a name of :attr:`points`).

        Raises:
            InvalidInputError: A point the robot does not have.
        """
        if point not in self.points:
            raise InvalidInputError(
                "point",
                f"this robot has no point {point!r}: expected one of {tuple(self.points)}",
            )
        return self.points[point]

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


def check_pose(robot: ClosedChain | LinearisableRobot, tool_in_base: np.ndarray) -> np.ndarray:
    """Validate ``tool_in_base`` (4, 4) against the workspace box of the robot's chain
    (:class:`~itd_pin.model.workspace.Workspace`; a chain without one: any rigid pose).

    Raises:
        InvalidInputError: not a rigid transform, or outside ``±half_range`` about the
            workspace's home (the message gives the offset and the box).
    """
    pose = as_float_array(tool_in_base, "tool_in_base", (4, 4))
    check_homogeneous(pose, "tool_in_base")
    workspace = as_chain(robot).workspace
    if workspace is None:
        return pose
    home = workspace.home
    offset = np.r_[pose[:3, 3] - home[:3, 3], pin.rpy.matrixToRpy(home[:3, :3].T @ pose[:3, :3])]
    box = workspace.half_range
    outside = np.abs(offset) > box * (1.0 + 1e-9) + 1e-15
    if np.any(outside):
        k = int(np.argmax(outside))
        unit = "m" if k < 3 else "rad"
        raise InvalidInputError(
            "tool_in_base",
            f"outside the workspace: offset {offset[k]:.6g} {unit} on {AXES[k]} about home "
            f"exceeds ±{box[k]:.6g} {unit} (the chain's Workspace.half_range)",
        )
    return pose


def _jsonable(options) -> dict:
    """``{name: value}`` of chain options, a value that is no JSON scalar by its type's name."""
    scalar = (str, int, float, bool, type(None))
    return {k: v if isinstance(v, scalar) else type(v).__name__ for k, v in options.items()}


def _check_delay(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number of seconds, got {value!r}")
    if not (np.isfinite(value) and value >= 0):
        raise InvalidInputError(name, f"must be a finite number >= 0 s, got {value}")
    return float(value)


def frequency_response(
    robot: ClosedChain | LinearisableRobot,
    tool_in_base: np.ndarray,
    controller: Controller | ControllerConfig | None = None,
    frequencies_hz: Sequence[float] | np.ndarray | None = None,
    *,
    delay: float = 1e-3,
    plant: Plant | PlantConfig | None = None,
    base_in_world: np.ndarray | None = None,
) -> FrequencyResponse:
    """Transfer from base motion to tool deviation of the sampled loop, about a pose at rest.

    Args:
        robot: the controller's model of the robot: a
            :class:`~itd_pin.model.chain.ClosedChain` with a hand-held root, or a robot
            that provides one (:class:`~itd_pin.analysis.hooks.LinearisableRobot`: the
            ITD II's ``Robot``). The plant may differ: ``plant``.
        tool_in_base: (4, 4) pose held (inside the chain's workspace box).
        controller: a :class:`Controller` or its config (default: Ω = 60 1/s, the robot's
            default feed-forward).
        frequencies_hz: (nf,) [Hz], each in (0, Nyquist of the controller); default
            200 log-spaced from 0.1 Hz to 50 Hz.
        delay: [s] base-sensor latency (``BaseSensor.delay``; default one 1 ms sample),
            any value >= 0 (not only whole samples).
        plant: a :class:`Plant` (the true mechanism) or its :class:`PlantConfig` (the
            ITD II: strut model, friction, true parameters); its integration settings do
            not matter to the linear model.
        base_in_world: (4, 4) base pose at rest (default identity).

    Returns:
        :class:`FrequencyResponse`.

    Raises:
        InvalidInputError: frequencies <= 0, NaN or at/above Nyquist; a pose outside the
            workspace; a negative delay; a chain whose root is fixed (no base motion).
        UnstableLoopError: the sampled closed loop is unstable (poles and the stable Ω range).
    """
    return frequency_responses(
        robot, tool_in_base, [controller], frequencies_hz, delay=delay, plant=plant,
        base_in_world=base_in_world,
    )[0]  # fmt: skip


def frequency_responses(
    robot: ClosedChain | LinearisableRobot,
    tool_in_base: np.ndarray,
    controllers: Sequence[Controller | ControllerConfig | None],
    frequencies_hz: Sequence[float] | np.ndarray | None = None,
    *,
    delay: float = 1e-3,
    plant: Plant | PlantConfig | None = None,
    base_in_world: np.ndarray | None = None,
) -> list[FrequencyResponse]:
    """:func:`frequency_response` for several controllers, sharing the plant's linearisation
    and its disturbance path where their operating points coincide.

    Args:
        robot: as in :func:`frequency_response`.
        tool_in_base: as in :func:`frequency_response`.
        controllers: sequence of :class:`Controller`, :class:`ControllerConfig` or ``None``.
        frequencies_hz: as in :func:`frequency_response`.
        delay: as in :func:`frequency_response`.
        plant: as in :func:`frequency_response`.
        base_in_world: as in :func:`frequency_response`.
    """
    ctrls, delay, pose, base, pl = _setup(
        robot, tool_in_base, controllers, delay, plant, base_in_world
    )
    cache: dict = {}
    return [_response(robot, pl, ctrl, pose, base, frequencies_hz, delay, cache) for ctrl in ctrls]


def output_points(
    robot: LinearisableRobot | ClosedChain, plant: Plant | PlantConfig | None = None
) -> tuple[str, ...]:
    """The names of the output points a frequency response of ``robot`` (on ``plant``, as
    in :func:`frequency_response`) has: ``"tool"`` first, then the robot's own (its
    linearisation hooks' ``points``; the ITD II's ``"drill_tip"``). Nothing is linearised.

    Raises:
        InvalidInputError: ``robot`` or ``plant`` of a type the analysis does not take.
    """
    check_robot(robot)
    if plant is not None and not isinstance(plant, (Plant, PlantConfig)):
        raise InvalidInputError(
            "plant", f"expected a Plant or a PlantConfig, got {type(plant).__name__}"
        )
    return point_names(plant if isinstance(plant, Plant) else Plant(robot, plant, stepping=False))


def _setup(robot, tool_in_base, controllers, delay, plant, base_in_world):
    """``(controllers, delay, tool_in_base, base_in_world, plant)`` validated and built."""
    check_robot(robot)
    ctrls = [c if isinstance(c, Controller) else Controller(robot, c) for c in controllers]
    if not ctrls:
        raise InvalidInputError("controllers", "expected at least one controller")
    for c in ctrls:
        if c.config.computation_delay:  # a delay of the whole force: not modelled here
            raise InvalidInputError(
                "computation_delay",
                "the frequency response models no computation delay (simulate() and "
                "itd_pin.experiments.timing do); give a controller without one",
            )
    delay = _check_delay("delay", delay)
    pose = check_pose(robot, tool_in_base)
    if base_in_world is None:
        base = np.eye(4)
    else:
        base = as_float_array(base_in_world, "base_in_world", (4, 4))
        check_homogeneous(base, "base_in_world")
    if plant is not None and not isinstance(plant, (Plant, PlantConfig)):
        raise InvalidInputError(
            "plant", f"expected a Plant or a PlantConfig, got {type(plant).__name__}"
        )
    # linearised, never stepped: the friction's step guard does not apply
    pl = plant if isinstance(plant, Plant) else Plant(robot, plant, stepping=False)
    if not pl.hand_held:
        raise InvalidInputError(
            "robot",
            f"{pl.chain.source}: the root is fixed in the world: no base motion to respond "
            "to (linearise_plant and linearise_controller still apply)",
        )
    return ctrls, delay, pose, base, pl


def stable_loop(
    lin_p: PlantLinearisation,
    lin_c0: ControllerLinearisation,
    omega: float,
    sample_time: float,
) -> tuple:
    """The sampled closed loop at an operating point, stable or refused.

    The controller's linearisation ``lin_c0`` is corrected for the static error its desired
    actuator positions leave against the plant's equilibrium (``lin_p``), and the loop closed
    with the PD bandwidth ``omega`` [1/s] at ``sample_time`` [s].

    Returns:
        ``(lin_c, loop, error0, poles)``: the corrected controller linearisation, the
        discrete closed loop (:func:`~itd_pin.analysis.sampled.closed_loop`), the static
        error (n_a,) [actuator units] and the loop's poles.

    Raises:
        UnstableLoopError: a pole on or outside the unit circle (the message gives the
            stable range of ``omega``).
    """
    error0 = lin_c0.q_d0 - lin_p.actuator_q
    lin_c = with_static_error(lin_c0, omega, error0) if np.abs(error0).max() > 0 else lin_c0
    loop, poles = closed_loop(lin_p, lin_c.mass_matrix, omega, sample_time)
    unstable = poles[np.abs(poles) >= 1.0]
    if unstable.size:
        raise UnstableLoopError(
            unstable, omega, sample_time, stable_omega_range(lin_p, lin_c.mass_matrix, sample_time)
        )
    return lin_c, loop, error0, poles


def _response(robot, pl: Plant, ctrl: Controller, pose, base, frequencies_hz, delay, cache):
    """One controller's :class:`FrequencyResponse`; the plant's linearisation and its
    disturbance path kept in ``cache`` per operating point, sample time and frequencies."""
    cfg = ctrl.config
    t = cfg.sample_time
    default = np.geomspace(0.1, min(50.0, 0.45 / t), 200)
    f = _check_frequencies(default if frequencies_hz is None else frequencies_hz, t)
    omega = 2.0 * np.pi * f
    tool_in_world = base @ pose
    lin_c0 = linearise_controller(ctrl, tool_in_world, base)
    q_eq = equilibrium(pl, ctrl, tool_in_world, base, lin_c0)
    key = (np.round(q_eq, 13).tobytes(), t, f.tobytes())
    if key not in cache:
        lin_p = linearise_plant(pl, q_eq)
        cache[key] = (lin_p, injection(lin_p, omega, t))
    lin_p, d = cache[key]
    lin_c, loop, error0, poles = stable_loop(lin_p, lin_c0, cfg.omega, t)
    n = lin_p.n_actuated
    g = discrete_response(loop, omega)  # (nf, outputs, 3 n)
    r = reference_injection(lin_c, cfg, omega, delay)  # (nf, n_a, 6)
    y = np.einsum("fyu,fuj->fyj", g[:, 2 * n :, :n], r)
    y += np.einsum("fyu,fuj->fyj", g[:, 2 * n :, n:], d)
    out = {  # the loop's outputs after the state: 6 per point, in the points' order
        name: y[:, 6 * k : 6 * k + 6] + m[None, :, n:]
        for k, (name, m) in enumerate(lin_p.points.items())
    }
    settings = _settings(robot, pl, cfg, delay, pose, error0, poles)
    return FrequencyResponse(f, out, poles, settings)


def _settings(robot, pl: Plant, cfg: ControllerConfig, delay, pose, error0, poles) -> dict:
    """What was analysed (JSON-serialisable)."""
    return {
        "feedforward": cfg.feedforward,
        "omega_rad_s": cfg.omega,
        "sample_time_s": cfg.sample_time,
        "delay_s": delay,
        "reference_delay_s": cfg.reference_delay,
        "feedforward_delay_s": cfg.feedforward_delay,
        "gravity_path": cfg.gravity_path,
        "hold": cfg.hold,
        "ff_lead_s": cfg.ff_lead,
        "delay_compensation_s": cfg.delay_compensation,
        "gravity_compensation": cfg.gravity_compensation,
        "plant_chain_options": _jsonable(pl.config.chain_options),
        **robot_settings(pl),  # the robot's own entries (the ITD II's plant_strut_model)
        "plant_friction": pl.config.friction is not None,
        "plant_params_differ": pl.robot is not owner(robot),
        "tool_in_base": pose.tolist(),
        "static_error_m": error0.tolist(),
        "max_pole_abs": float(np.abs(poles).max()),
    }


__all__ = [
    "TREMOR_BAND_HZ",
    "FrequencyResponse",
    "UnstableLoopError",
    "check_pose",
    "frequency_response",
    "frequency_responses",
    "output_points",
    "stable_loop",
    "stable_omega_range",
]


def __getattr__(name: str) -> object:
    if name == "POINTS":  # deprecated (a DeprecationWarning from hooks)
        from itd_pin.analysis import hooks

        return hooks.POINTS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
