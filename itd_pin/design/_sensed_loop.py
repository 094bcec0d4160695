r"""The linearised sampled-data loop with a base sensing's error as a second input: its
transfers at a record's DFT bins and the tool's deviation they give (the loop half of
:mod:`itd_pin.design.sensing`, whose module doc derives it)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from itd_pin.exceptions import InvalidInputError

KINDS = ("pose", "twist", "acceleration")
"""The measured base signals the controller reads (the order of the error channels)."""


# ----------------------------------------------------------------- the loop's transfers


@dataclass(frozen=True, eq=False)
class LoopResponse:
    """The linearised loop's transfers to the tool's deviation (world axes: x, y, z [m],
    rotation vector [rad]) at the DFT bins of a record.

    Attributes:
        frequency_hz: (nf,) [Hz] the bins ``k / (n T)``, ``k = 0 .. n // 2``.
        base: (nf, 6, 6) per unit true base motion (base axes), exact undelayed sensing.
        error: ``{kind: (nf, 6, 6)}`` per unit error of the measured ``kind`` (base axes).
        n_samples: the record's length ``n``.
        sample_time_s: [s] the controller's sample time ``T``.
        task_axes: the tool axes the actuators control (indices into x .. rz).
    """

    frequency_hz: np.ndarray
    base: np.ndarray
    error: dict
    n_samples: int
    sample_time_s: float
    task_axes: tuple = field(default=(0, 1, 2, 3, 4, 5))


def loop_response(
    robot,
    n_samples: int,
    controller=None,
    plant=None,
    tool_in_base: np.ndarray | None = None,
) -> LoopResponse:
    """The loop's transfers at the DFT bins of an ``n_samples`` record (the pieces of
    :func:`~itd_pin.analysis.frequency.frequency_response`, with the sensing's error as a
    second input).

    Args:
        robot: the controller's model: a hand-held :class:`~itd_pin.model.chain.ClosedChain`
            or a robot providing one (the ITD II's ``Robot``).
        n_samples: the record's length (>= 8).
        controller: a :class:`~itd_pin.control.controller.Controller` or its config
            (default: Ω = 60 1/s, the robot's default feed-forward).
        plant: the true mechanism's :class:`~itd_pin.simulation.plant.PlantConfig` or
            :class:`~itd_pin.simulation.plant.Plant` (default: the robot's own).
        tool_in_base: (4, 4) the pose held (default: the chain's workspace home).

    Raises:
        InvalidInputError: a fixed root, a pose outside the workspace, a bad length.
        UnstableLoopError: the sampled loop is unstable.
    """
    from itd_pin.analysis.frequency import _setup, check_pose, stable_loop
    from itd_pin.analysis.linearise import equilibrium, linearise_controller, linearise_plant
    from itd_pin.analysis.sampled import (
        discrete_response,
        injection,
        reference_injection,
    )
    from itd_pin.control.feedforward import as_chain

    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 8:
        raise InvalidInputError("n_samples", f"expected an integer >= 8, got {n_samples!r}")
    chain = as_chain(robot)
    if tool_in_base is None:
        if chain.workspace is None:
            raise InvalidInputError("tool_in_base", "the chain has no workspace home: give one")
        tool_in_base = chain.workspace.home
    pose = check_pose(robot, tool_in_base)
    ctrls, _, pose, base, pl = _setup(robot, pose, [controller], 0.0, plant, None)
    ctrl = ctrls[0]
    cfg = ctrl.config
    t = cfg.sample_time
    f = np.arange(n_samples // 2 + 1) / (n_samples * t)
    omega = 2.0 * np.pi * f
    tool_in_world = base @ pose
    lin_c0 = linearise_controller(ctrl, tool_in_world, base)
    q_eq = equilibrium(pl, ctrl, tool_in_world, base, lin_c0)
    lin_p = linearise_plant(pl, q_eq)
    lin_c, loop, _, _ = stable_loop(lin_p, lin_c0, cfg.omega, t)
    n = lin_p.n_actuated
    g = discrete_response(loop, omega)  # (nf, outputs, 3 n)
    tool = lin_p.points["tool"]
    g_r, g_d = g[:, 2 * n : 2 * n + 6, :n], g[:, 2 * n : 2 * n + 6, n:]
    d = _injection(lin_p, omega, t, injection)
    y_base = np.einsum("fyu,fuj->fyj", g_r, reference_injection(lin_c, cfg, omega, 0.0))
    y_base += np.einsum("fyu,fuj->fyj", g_d, d) + tool[None, :, n:]
    error = {}
    for k, kind in enumerate(KINDS):
        unit = np.zeros((f.size, 3), dtype=complex)
        unit[:, k] = 1.0
        r = reference_injection(lin_c, cfg, omega, 0.0, signal=unit)
        error[kind] = np.einsum("fyu,fuj->fyj", g_r, r)
    return LoopResponse(f, y_base, error, int(n_samples), float(t), tuple(chain.task_axes))


def _injection(lin_p, omega: np.ndarray, t: float, reference) -> np.ndarray:
    r"""(nf, 2 n_a, 6) :func:`~itd_pin.analysis.sampled.injection` (``reference``) in closed
    form: over one sample from rest, :math:`\dot x = A x + E(\omega) e^{j\omega t}` ends at
    :math:`x(T) = (e^{j\omega T} I - e^{AT}) (j\omega I - A)^{-1} E(\omega)`,
    :math:`E = E_b + j\omega E_{\dot b} - \omega^2 E_{\ddot b}` in the velocity rows (one
    matrix exponential instead of one per frequency; ``reference`` at ω = 0, where ``A``
    may be singular). Checked against ``reference`` in tests/design/test_sensing.py."""
    import scipy.linalg

    from itd_pin.analysis.sampled import continuous

    a, _ = continuous(lin_p)
    n_x, n_a = a.shape[0], lin_p.n_actuated
    out = np.empty((omega.size, n_x, lin_p.base_pose.shape[1]), dtype=complex)
    zero = omega == 0.0
    if zero.any():
        out[zero] = reference(lin_p, omega[zero][:1], t)[0]
    w = omega[~zero]
    if w.size:
        phi = scipy.linalg.expm(a * t)
        jw = 1j * w[:, None, None]
        e = np.zeros((w.size, n_x, out.shape[2]), dtype=complex)
        e[:, n_a:] = lin_p.base_pose + jw * lin_p.base_twist + jw * jw * lin_p.base_acceleration
        x = np.linalg.solve(jw * np.eye(n_x) - a, e)
        out[~zero] = np.exp(1j * w * t)[:, None, None] * x - np.einsum("ab,fbj->faj", phi, x)
    return out


# ----------------------------------------------------------------- the tool's error


def tool_error(response: LoopResponse, estimate) -> np.ndarray:
    """(n, 6) the predicted tool deviation at the record's instants (world axes) for an
    :class:`~itd_pin.design.sensing.EstimationError` ``estimate``."""
    n = estimate.time.shape[0]
    if n != response.n_samples:
        raise InvalidInputError(
            "estimate", f"{n} samples, the loop response is for {response.n_samples}"
        )
    spec = np.einsum("fyj,fj->fy", response.base, np.fft.rfft(estimate.base, axis=0))
    for kind in KINDS:
        spec += np.einsum(
            "fyj,fj->fy", response.error[kind], np.fft.rfft(estimate.error[kind], axis=0)
        )
    return np.fft.irfft(spec, n=n, axis=0)


__all__ = ["KINDS", "LoopResponse", "loop_response", "tool_error"]
