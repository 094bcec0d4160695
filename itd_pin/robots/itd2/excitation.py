r"""The ITD II's excitation design: a finite Fourier series per tool DOF, optimised for the
condition number (its workspace, slider kinematics and closed-form forces bound it).

The tool's offset from its home pose on each of its six axes (x, y, z [m] in
the base; roll, pitch, yaw [rad], zyx Euler angles) is a finite Fourier series
of base frequency :math:`f_0` with :math:`H` harmonics (Swevers et al. 1997):

.. math::
    x_j(t) = \sum_{l=1}^{H} a_{jl} \sin(2\pi l f_0 t) + b_{jl} \cos(2\pi l f_0 t)

periodic (a recording of whole periods can be averaged), with exact
derivatives (it is a :class:`~itd_pin.motion.MultiSine`). The limits are met by
construction: each axis is scaled to its share of the workspace, then the
whole motion so that the peak slider speed (closed form, eqs. 6–7) and the
peak actuator force (nominal closed form, eqs. 18–19, plus friction) stay
below their fractions of the actuator limits and the sliders inside their
strokes. The coefficients are optimised (``scipy.optimize.minimize``,
L-BFGS-B) for the logarithm of the condition number of the stacked,
column-normalised base regressor on a grid over one period.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.optimize

from itd_pin import motion as motions
from itd_pin.exceptions import ConvergenceError, InvalidInputError, ItdError, PoorExcitationError
from itd_pin.identification.base import BaseParameters, condition_number
from itd_pin.identification.regressor import ClosedChainRegressor, robot_states
from itd_pin.state import BodyState

if TYPE_CHECKING:
    from itd_pin.robots.itd2.robot import Robot


@dataclass(frozen=True, eq=False)
class Excitation:
    """An optimised excitation trajectory of the tool (base at rest in the world).

    Attributes:
        motion: the tool's motion in the world (:class:`~itd_pin.motion.MultiSine`).
        coefficients: (6, H, 2) ``a, b`` per axis and harmonic [m] / [rad] (after scaling).
        base_frequency: [Hz] ``f_0``; the period is ``1 / f_0``.
        condition_number: of the column-normalised base regressor on the design grid.
        initial_condition_number: of the seeded starting point (the optimiser's gain;
            ``inf`` where that start does not excite every base parameter).
        peak_slider_speed: [m/s]; peak_force: [N] (nominal model); stroke_margin: [m].
        evaluations: objective evaluations spent.
    """

    motion: motions.MultiSine
    coefficients: np.ndarray
    base_frequency: float
    condition_number: float
    initial_condition_number: float
    peak_slider_speed: float
    peak_force: float
    stroke_margin: float
    evaluations: int

    @property
    def period(self) -> float:
        """[s] one period of the excitation."""
        return 1.0 / self.base_frequency


def fourier_motion(
    coefficients: np.ndarray, base_frequency: float, center: np.ndarray
) -> motions.MultiSine:
    """The :class:`~itd_pin.motion.MultiSine` of Fourier coefficients (6, H, 2) about ``center``.

    ``a sin + b cos = A sin(· + φ)`` with ``A = hypot(a, b)``, ``φ = atan2(b, a)``.
    """
    c = np.asarray(coefficients, dtype=float)
    h = c.shape[1]
    amp = np.hypot(c[..., 0], c[..., 1]).T  # (H, 6)
    phase = np.arctan2(c[..., 1], c[..., 0]).T
    freq = np.repeat((base_frequency * np.arange(1, h + 1))[:, None], 6, axis=1)
    return motions.MultiSine(amp, freq, phase, center=center)


_MAX_RESCALES = 20
"""Passes of the amplitude rescaling in :meth:`_Designer.scaled` before it gives up."""


def _condition(designer, x: np.ndarray) -> float:
    """The base regressor's condition number at coefficients ``x`` (inf: not identifiable)."""
    try:
        cond = condition_number(designer.regressor(designer.scaled(x)))
    except ItdError:
        return float("inf")
    return float(cond) if np.isfinite(cond) else float("inf")


class _Designer:
    def __init__(self, robot, regressor, base, f0, harmonics, n_grid, limits):
        self.robot, self.reg, self.base = robot, regressor, base
        self.f0, self.h = f0, harmonics
        p = robot.params
        self.center = p.tool_home_in_base  # base at the world origin
        self.times = np.arange(n_grid) / (n_grid * f0)
        self.dense = np.arange(8 * n_grid) / (8 * n_grid * f0)
        self.axis_limit = np.r_[p.workspace_translation, p.workspace_rotation] * limits["workspace"]
        self.speed_limit = p.slider_velocity_limit * limits["speed"]
        self.force_limit = p.actuator_force_limit * limits["force"]
        self.stroke = p.stroke
        self.evaluations = 0

    def scaled(self, x: np.ndarray) -> np.ndarray:
        c = x.reshape(6, self.h, 2).copy()
        w = 2 * np.pi * self.f0 * np.arange(1, self.h + 1)
        arg = w[None, :] * self.dense[:, None]  # (T, H)
        offsets = np.einsum("jh,th->tj", c[..., 0], np.sin(arg)) + np.einsum(
            "jh,th->tj", c[..., 1], np.cos(arg)
        )
        peak = np.abs(offsets).max(axis=0)
        c *= np.minimum(1.0, self.axis_limit / np.maximum(peak, 1e-300))[:, None, None]
        # speed, force and stroke are nearly linear in the amplitude: shrink until all hold
        for _ in range(_MAX_RESCALES):
            kin, forces = self._kinematics(c, self.dense)
            # the sliders start at q = 0 (home), so each excursion scales with the amplitude
            stroke = max(
                (kin.q.max(axis=0) / self.stroke[:, 1]).max(),
                (kin.q.min(axis=0) / self.stroke[:, 0]).max(),
            )
            ratio = max(
                np.abs(kin.qd).max() / self.speed_limit,
                np.abs(forces).max() / self.force_limit,
                stroke,
            )
            if ratio <= 1.0:
                return c
            c *= 0.95 / ratio
        raise ConvergenceError(
            "the excitation could not be scaled into the speed, force and stroke limits "
            "(residual: the largest ratio to a limit, minus 1)",
            ratio - 1.0,
            _MAX_RESCALES,
        )

    def _kinematics(self, c, times):
        tool = self._states(c, times)
        base = BodyState.stack([BodyState.at_rest(np.eye(4))] * len(times))
        kin = self.robot.slider_kinematics(tool, base)
        forces = self.robot.actuator_forces(tool, base, "closed_form", check_limits=False).total
        return kin, forces

    def _states(self, c, times):
        m = fourier_motion(c, self.f0, self.center)
        return BodyState.stack([m.state(float(t)) for t in times])

    def regressor(self, c) -> np.ndarray:
        tool = self._states(c, self.times)
        base = BodyState.stack([BodyState.at_rest(np.eye(4))] * len(self.times))
        qs, vs, accs, jacs = robot_states(self.robot, tool, base)
        rows = [self.reg(q, v, a, j) for q, v, a, j in zip(qs, vs, accs, jacs, strict=True)]
        return self.base.reduce(np.vstack(rows))

    def objective(self, x: np.ndarray) -> float:
        """log(condition number), with a finite barrier (50) where the regressor is singular
        or the coefficients cannot be scaled into the limits (the optimiser needs a number)."""
        self.evaluations += 1
        cond = _condition(self, x)
        return float(np.log(cond)) if np.isfinite(cond) else 50.0


def design_excitation(
    robot: Robot,
    regressor: ClosedChainRegressor,
    base: BaseParameters,
    base_frequency: float = 0.5,
    harmonics: int = 4,
    n_grid: int = 40,
    seed: int = 0,
    maxiter: int = 15,
    workspace: float = 0.8,
    speed: float = 0.5,
    force: float = 0.5,
) -> Excitation:
    """Optimise an excitation of an ITD-type robot for its base regressor's condition number.

    Args:
        robot: the :class:`~itd_pin.Robot` (nominal model: limits and forces).
        regressor: its :class:`~itd_pin.identification.regressor.ClosedChainRegressor`.
        base: the :class:`~itd_pin.identification.base.BaseParameters` to excite.
        base_frequency: [Hz] ``f_0`` (> 0).
        harmonics: ``H`` (>= 1); the highest frequency is ``H f_0``.
        n_grid: design grid points per period.
        seed: the starting coefficients' seed.
        maxiter: optimiser iterations (0: the scaled seeded start).
        workspace, speed, force: fractions (0, 1] of the workspace half-ranges, the
            slider speed limit and the actuator force limit.

    Raises:
        InvalidInputError: a setting out of range.
        PoorExcitationError: the optimised excitation leaves the base regressor singular.
        ConvergenceError: the amplitudes cannot be scaled into the limits.
    """
    for name, value, lo in (("base_frequency", base_frequency, 0.0),
                            ("workspace", workspace, 0.0), ("speed", speed, 0.0),
                            ("force", force, 0.0)):  # fmt: skip
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > lo):
            raise InvalidInputError(name, f"must be a number > {lo}, got {value!r}")
    for name, value in (("workspace", workspace), ("speed", speed), ("force", force)):
        if value > 1.0:
            raise InvalidInputError(name, f"is a fraction of the limit, must be <= 1, got {value}")
    for name, value, lo in (
        ("harmonics", harmonics, 1),
        ("n_grid", n_grid, 8),
        ("maxiter", maxiter, 0),
    ):
        if not (isinstance(value, int) and value >= lo):
            raise InvalidInputError(name, f"must be an integer >= {lo}, got {value!r}")
    d = _Designer(robot, regressor, base, float(base_frequency), harmonics, n_grid,
                  {"workspace": workspace, "speed": speed, "force": force})  # fmt: skip
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1.0, 1.0, 6 * harmonics * 2) * np.repeat(d.axis_limit, 2 * harmonics)
    x0 /= np.sqrt(harmonics)
    initial = _condition(d, x0)
    f0 = d.objective(x0)
    x = x0
    if maxiter > 0:
        res = scipy.optimize.minimize(
            d.objective, x0, method="L-BFGS-B",
            options={"maxiter": maxiter, "eps": 1e-3 * float(np.abs(x0).max())},
        )  # fmt: skip
        x = res.x if res.fun <= f0 else x0
    c = d.scaled(x)
    final = _condition(d, x)
    if not np.isfinite(final):
        raise PoorExcitationError(
            final, float("inf"), ["every base parameter (singular regressor)"]
        )
    kin, forces = d._kinematics(c, d.dense)
    return Excitation(
        motion=fourier_motion(c, base_frequency, d.center),
        coefficients=c,
        base_frequency=float(base_frequency),
        condition_number=final,
        initial_condition_number=initial,
        peak_slider_speed=float(np.abs(kin.qd).max()),
        peak_force=float(np.abs(forces).max()),
        stroke_margin=float(np.minimum(kin.q - d.stroke[:, 0], d.stroke[:, 1] - kin.q).min()),
        evaluations=d.evaluations,
    )
