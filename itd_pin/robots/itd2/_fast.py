"""Compiled closed-form actuator forces, eqs. (1)–(19), for speed.

The readable, vectorised NumPy implementation in
:mod:`itd_pin.robots.itd2.kinematics` and :mod:`itd_pin.robots.itd2.dynamics`
is the reference; the kernel (``src/itd2/closed_form.cpp`` in the ITD's own
extension module :mod:`itd_pin.robots.itd2._kernels`; plain C++ loops, no
fast-math) computes the same forces and components sample by sample in one
fused pass, with the same arithmetic in the same order, and is checked against
it to 1e-14 in ``tests/robots/itd2/test_fast.py``. Large batches are split over the
machine's cores with threads created and joined within the call (no thread
pool outlives it, so a process may fork at any time). Equation numbers refer
to the paper; see ``docs/MODEL.md``.
"""

from __future__ import annotations

import os

import numpy as np

from itd_pin.robots.itd2.errors import (
    SliderStrokeError,
    StrutSingularityError,
    StrutUnreachableError,
)
from itd_pin.robots.itd2.kinematics import SINGULAR_STRUT_Z_RATIO
from itd_pin.robots.itd2.params import RobotParams

SINGULAR_PIVOT = 1e-10
"""A pivot below this fraction of the matrix's largest entry means a singular Jacobian."""

# status codes written by the kernel (src/itd2/closed_form.hpp); _RATES: the known-state
# kernel left a strut's rates to the generic completion (its universal joint near gimbal lock)
_OK, _UNREACHABLE, _SINGULAR, _JACOBIAN, _STROKE, _RATES = 0, 1, 2, 3, 4, 5


_KERNELS = None


def _require():
    """The ITD's extension module :mod:`itd_pin.robots.itd2._kernels`, imported (and its
    build checked) once.

    Raises:
        CompiledCoreError: It is missing, or built against another Pinocchio.
    """
    global _KERNELS
    if _KERNELS is None:
        from itd_pin.compiled import check_extension

        try:
            from itd_pin.robots.itd2 import _kernels
        except ImportError as exc:
            module, error = None, str(exc)
        else:
            module, error = _kernels, ""
        _KERNELS = check_extension(module, "itd_pin.robots.itd2._kernels", error)
    return _KERNELS


def pack_parameters(
    params: RobotParams, gravity_world: np.ndarray, check_limits: bool
) -> np.ndarray:
    """The constants the kernel needs, in one float array (one argument to dispatch)."""
    return np.concatenate(
        [
            params.slider_guides_xy.ravel(),
            params.slider_home_z,
            params.tool_joints.ravel(),
            params.strut_lengths,
            params.assembly_mode,
            [params.tool_mass],
            params.tool_com,
            params.tool_inertia.ravel(),
            params.slider_masses,
            params.slider_com_offsets.ravel(),
            params.strut_masses,
            np.asarray(gravity_world, dtype=float),
            params.stroke_min,
            params.stroke_max,
            [1.0 if check_limits else 0.0],
        ]
    )


PARALLEL_THRESHOLD = 2048
"""Batches at least this large are split over :func:`threads` threads."""

_THREADS: int | None = None


def threads() -> int:
    """Threads a large batch uses: :func:`set_threads`, else the CPUs this process may run on."""
    if _THREADS is not None:
        return _THREADS
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def set_threads(n: int | None) -> None:
    """Set how many threads a large batch uses (``None``: all available CPUs).

    Raises:
        InvalidInputError: ``n`` is not a positive integer or ``None``.
    """
    global _THREADS
    if n is not None and not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        from itd_pin.exceptions import InvalidInputError

        raise InvalidInputError("n", f"expected a positive integer or None, got {n!r}")
    _THREADS = n


def closed_form_force_parts(
    pack: np.ndarray,
    tool_pose: np.ndarray,
    tool_twist: np.ndarray,
    tool_acc: np.ndarray,
    base_pose: np.ndarray,
    base_twist: np.ndarray,
    base_acc: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Force components (N, 7, 6 actuators) [N]: the six ``FORCE_COMPONENTS`` in order, then
    their sum (row 6).

    Also returns the actuator positions q (N, 6) [m] (eq. 5). ``pack`` comes from
    :func:`pack_parameters`; the states are validated world states (see
    :class:`~itd_pin.BodyState`), batched or one unbatched sample.

    Raises:
        UnreachablePoseError, SingularityError: as the NumPy reference does.
        StrokeLimitError: a slider leaves its stroke (when packed with ``check_limits``).
    """
    n = tool_pose.size // 16  # an unbatched (4, 4) pose is one sample
    out = np.empty((n, 7, 6))
    qout = np.empty((n, 6))
    info = np.empty((n, 3))
    # arrays that are not C-contiguous float64 are converted (copied) at the boundary
    failed = _require().closed_form_batch(
        pack,
        tool_pose,
        tool_twist,
        tool_acc,
        base_pose,
        base_twist,
        base_acc,
        SINGULAR_STRUT_Z_RATIO,
        SINGULAR_PIVOT,
        out,
        qout,
        info,
        threads() if n >= PARALLEL_THRESHOLD else 1,
    )
    if failed >= 0:
        _raise(pack, info, n)
    return out, qout


def _raise(pack: np.ndarray, info: np.ndarray, n: int) -> None:
    k = int(np.argmax(info[:, 0] != _OK))
    code, strut, value = int(info[k, 0]), int(info[k, 1]), float(info[k, 2])
    sample = k if n > 1 else None
    if code == _UNREACHABLE:
        raise StrutUnreachableError(strut, value, sample)
    if code == _SINGULAR:
        raise StrutSingularityError(
            f"strut {strut} lies across its guide (|r_st,z| = {value:.3e} m)",
            strut=strut,
            value=value,
        )
    if code == _STROKE:
        raise SliderStrokeError(
            strut, value, (float(pack[94 + strut]), float(pack[100 + strut])), sample
        )
    raise StrutSingularityError(
        "the actuator Jacobian is singular: the struts cannot hold the tool (eq. 18 mapping)"
    )


def closed_form_references(params, pack: np.ndarray, tool, base):
    """A controller's references in one compiled pass: ``(q (N, 6) [m], qd (N, 6) [m/s],
    M_q (N, 6, 6) [kg])``, eqs. (1)–(7) and the lumped model's ``J⁻ᵀ M_T J⁻¹ + diag(m_s +
    m/2)`` (the NumPy reference: ``kinematics.slider_rates`` and
    ``dynamics.actuator_mass_matrix_closed_form``; within 1e-13,
    ``tests/robots/itd2/test_fast.py``).

    ``tool`` and ``base`` are batched world states. Where a strut cannot reach or lies
    across its guide, or the kernel's Frobenius bound ``|J|_F |J⁻¹|_F`` (at least the
    condition number) does not clear ``MAX_JACOBIAN_CONDITION``, the NumPy reference
    decides for the whole batch: the same samples are refused with the same errors, and a
    batch it accepts gets its values.
    """
    from itd_pin.robots.itd2.dynamics import (
        MAX_JACOBIAN_CONDITION,
        actuator_mass_matrix_closed_form,
    )
    from itd_pin.robots.itd2.kinematics import slider_rates
    from itd_pin.state import batch_pair

    tb, bb = batch_pair(tool, base)
    n = tb.batch_size
    q, qd, mass, bound = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6, 6)), np.empty(n)
    failed = _require().closed_form_references_batch(
        pack, tb.pose, tb.twist, bb.pose, bb.twist, SINGULAR_STRUT_Z_RATIO, q, qd, mass, bound
    )
    if failed >= 0 or not np.all(bound <= MAX_JACOBIAN_CONDITION):  # NaN included
        poses, qd = slider_rates(params, tb, bb)
        return poses.q, qd, actuator_mass_matrix_closed_form(params, poses.tool_in_base, poses)
    return q, qd, mass
