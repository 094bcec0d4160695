r"""The paper's closed-form inverse dynamics, eqs. (18)–(19), batched with NumPy.

Model (the paper's, after Honegger 1999): each strut's mass is split into two
point masses m/2 at its joint centres; the strut itself is then a massless
two-force member carrying an axial force. The tool-side halves ride with the
tool platform, the slider-side halves with the sliders. Friction is neglected.

Everything is written in ``{B'}`` (see :mod:`itd_pin.robots.itd2.kinematics`),
which is inertial at the instant, so Newton–Euler applies directly.

**Tool platform, eq. (18).** With the tool's spatial inertia
:math:`\mathcal M_T` at its origin (tool plus tool-side strut halves; linear
then angular coordinates, base axes), centre-of-mass offset ``c`` and rotational
inertia about the origin :math:`I_O`, the wrench (force, moment about the tool
origin) that the struts must apply is

.. math::
    \Lambda_T = \mathcal M_T \begin{bmatrix} a_T \\ \alpha_T \end{bmatrix}
      + \begin{bmatrix} m\,\omega_T\times(\omega_T\times c) \\
                        \omega_T \times I_O\,\omega_T \end{bmatrix}
      - \begin{bmatrix} m\,g_B \\ m\,c \times g_B \end{bmatrix}

(inertial, centripetal and gravity parts: the paper's :math:`M\ddot q`,
:math:`C\dot q`, :math:`G`). The struts' axial forces produce it; mapped to the
sliders' z-axis this is :math:`J^{-T}\Lambda_T` with the actuator Jacobian
:math:`J` of :func:`~itd_pin.robots.itd2.kinematics.actuator_jacobian`.

**Sliders, eq. (19).** Each slider (mass ``m_s``, centre of gravity at
``r_scg``) and its strut half (``m/2`` at the joint) need, along base z,

.. math::
    F_{s,i} = m_{s,i}\,(a_{cg,i,z} - g_{B,z}) + \tfrac{m_i}{2}\,(a_{s,i,z} - g_{B,z}).

The actuator force is :math:`F = J^{-T}\Lambda_T + F_s`. Every term is linear
in one kinematic part, so the total splits exactly into :data:`FORCE_COMPONENTS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.robots.itd2.errors import StrutSingularityError
from itd_pin.robots.itd2.kinematics import SliderKinematics, SliderPoses, _cross
from itd_pin.robots.itd2.params import RobotParams

FORCE_COMPONENTS: tuple[str, ...] = (
    "tool_inertial",
    "slider_inertial",
    "centripetal",
    "coriolis",
    "normal",
    "gravity",
)
"""Parts of the closed-form actuator force; they add up to the total exactly."""

VELOCITY_COMPONENTS: tuple[str, ...] = ("centripetal", "coriolis", "normal")
"""The velocity-dependent parts dropped by ``closed_form_no_velocity_terms``."""

STANDARD_GRAVITY_WORLD = np.array([0.0, 0.0, -9.81])
"""Gravity in the world [m/s^2] (the paper's value)."""


def _skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) → (..., 3, 3) with ``skew(a) @ b = a × b``."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


@dataclass(frozen=True)
class ToolInertia:
    """Tool platform plus the tool-side strut halves, in base axes at the tool origin (batched).

    Attributes:
        mass: [kg] total.
        com: (N, 3) [m] centre of mass relative to the tool origin, base axes.
        inertia_origin: (N, 3, 3) [kg m^2] rotational inertia about the tool origin.
        spatial: (N, 6, 6) spatial inertia (linear then angular coordinates).
    """

    mass: float
    com: np.ndarray
    inertia_origin: np.ndarray
    spatial: np.ndarray


def tool_inertia(params: RobotParams, rotation: np.ndarray, rho: np.ndarray) -> ToolInertia:
    """Spatial inertia of the tool with its lumped strut halves (eq. 18's M).

    Args:
        params: The mechanism.
        rotation: (N, 3, 3) ``tool_in_base`` rotation.
        rho: (N, 6, 3) [m] tool joints relative to the tool origin, base axes.
    """
    half = 0.5 * params.strut_masses
    mass = params.tool_mass + float(half.sum())
    c_tool = np.einsum("nab,b->na", rotation, params.tool_com)
    first_moment = params.tool_mass * c_tool + np.einsum("i,nia->na", half, rho)
    com = first_moment / mass
    inertia_c = np.einsum("nab,bc,ndc->nad", rotation, params.tool_inertia, rotation)

    # about the origin: I_c + m (|c|^2 I - c c^T) for the tool, same for each point mass
    def parallel(m, r):
        return m[..., None, None] * (
            np.einsum("...a,...a->...", r, r)[..., None, None] * np.eye(3)
            - r[..., :, None] * r[..., None, :]
        )

    inertia_o = inertia_c + parallel(np.asarray(params.tool_mass), c_tool)
    inertia_o = inertia_o + np.sum(parallel(half[None, :], rho), axis=1)
    skew_mc = _skew(first_moment)
    n = rotation.shape[0]
    spatial = np.zeros((n, 6, 6))
    spatial[:, :3, :3] = mass * np.eye(3)
    spatial[:, :3, 3:] = -skew_mc
    spatial[:, 3:, :3] = skew_mc
    spatial[:, 3:, 3:] = inertia_o
    return ToolInertia(mass=mass, com=com, inertia_origin=inertia_o, spatial=spatial)


def actuator_forces_closed_form(
    params: RobotParams,
    kin: SliderKinematics,
    gravity_world: np.ndarray = STANDARD_GRAVITY_WORLD,
) -> dict[str, np.ndarray]:
    """Closed-form actuator forces [N] and their parts, eqs. (18)–(19).

    Args:
        params: The mechanism.
        kin: Slider kinematics of the same motion (eqs. 1–17).
        gravity_world: (3,) [m/s^2] gravity in the world, rotated into the base here.

    Returns:
        ``{component: (N, 6) [N]}`` for every :data:`FORCE_COMPONENTS`; their sum
        is the actuator force.

    Raises:
        SingularityError: The actuator Jacobian is singular at a sample.
    """
    ik = kin.poses
    rot_b = kin.base_rotation
    g_base = np.einsum("nba,b->na", rot_b, np.asarray(gravity_world, dtype=float))  # eq. (19)
    rot = ik.tool_in_base[:, :3, :3]
    tool = tool_inertia(params, rot, ik.rho)
    w = kin.tool_twist[:, 3:]
    m = tool.mass
    wrench_inertial = np.einsum("nab,nb->na", tool.spatial, kin.tool_acc)
    wrench_centripetal = np.concatenate(
        [
            m * _cross(w, _cross(w, tool.com)),
            _cross(w, np.einsum("nab,nb->na", tool.inertia_origin, w)),
        ],
        axis=1,
    )
    wrench_gravity = -np.concatenate([m * g_base, m * _cross(tool.com, g_base)], axis=1)

    # J^{-T} Lambda: solve J^T x = Lambda for the three tool wrenches at once
    rz = ik.r_st[..., 2:3]
    jac = np.concatenate([ik.r_st / rz, _cross(ik.rho, ik.r_st) / rz], axis=-1)
    rhs = np.stack([wrench_inertial, wrench_centripetal, wrench_gravity], axis=-1)
    try:
        mapped = np.linalg.solve(np.swapaxes(jac, 1, 2), rhs)
    except np.linalg.LinAlgError:
        raise StrutSingularityError(
            "the actuator Jacobian is singular: the struts cannot hold the tool (eq. 18 mapping)"
        ) from None
    _check_conditioning(jac)

    m_s = params.slider_masses[None]
    m_half = 0.5 * params.strut_masses[None]
    com_parts = kin.slider_com_acc_z_parts
    joint_parts = kin.slider_joint_acc_z_parts

    def slider(part: str) -> np.ndarray:  # eq. (19) and the slider-side strut halves
        return m_s * com_parts[part] + m_half * joint_parts[part]

    return {
        "tool_inertial": mapped[..., 0],
        "slider_inertial": slider("inertial"),
        "centripetal": mapped[..., 1] + slider("centripetal"),
        "coriolis": slider("coriolis"),
        "normal": slider("normal"),
        "gravity": mapped[..., 2] - (m_s + m_half) * g_base[:, 2:3],
    }


MAX_JACOBIAN_CONDITION = 1e10
"""Condition number of the actuator Jacobian above which a pose counts as singular."""


def _check_conditioning(jac: np.ndarray, jinv: np.ndarray | None = None) -> None:
    """Raise :class:`SingularityError` where the actuator Jacobian is (numerically) singular.

    With ``jinv`` (its inverse) the 2-norm condition number (an SVD per sample) is computed
    only where the Frobenius one, ``|J|_F |J⁻¹|_F >= cond_2``, exceeds the bound: the same
    samples fail, with the same number.
    """
    if jinv is not None:
        bound = np.linalg.norm(jac, axis=(-2, -1)) * np.linalg.norm(jinv, axis=(-2, -1))
        suspect = ~(bound <= MAX_JACOBIAN_CONDITION)  # NaN included
        if not suspect.any():
            return
        cond = np.full(jac.shape[:-2], 1.0)
        cond[suspect] = np.linalg.cond(jac[suspect])
    else:
        cond = np.linalg.cond(jac)
    bad = ~np.isfinite(cond) | (cond > MAX_JACOBIAN_CONDITION)
    if np.any(bad):
        n = int(np.argmax(bad))
        raise StrutSingularityError(
            f"the actuator Jacobian is singular at sample {n} (condition number {cond[n]:.3e} > "
            f"{MAX_JACOBIAN_CONDITION:g}): the struts cannot hold the tool in every direction",
            value=float(cond[n]),
            threshold=MAX_JACOBIAN_CONDITION,
        )


def actuator_mass_matrix_closed_form(
    params: RobotParams, tool_in_base: np.ndarray, poses: SliderPoses | None = None
) -> np.ndarray:
    r"""Actuator-space mass matrix of the lumped model (the PD servo's ``M_q``).

    :math:`M_q = J^{-T}\mathcal M_T J^{-1} + \mathrm{diag}(m_s + m/2)`.

    The kinetic energy of the lumped model with the base fixed is
    :math:`\tfrac12 \dot q^T M_q \dot q`.

    Args:
        params: The mechanism.
        tool_in_base: (N, 4, 4) validated poses.
        poses: their pose kinematics (eqs. 1–5), when the caller has it already (the
            controller's references); computed here otherwise.

    Returns:
        (N, 6, 6) [kg].
    """
    from itd_pin.robots.itd2.kinematics import _slider_poses

    ik = _slider_poses(params, tool_in_base) if poses is None else poses
    tool = tool_inertia(params, tool_in_base[:, :3, :3], ik.rho)
    rz = ik.r_st[..., 2:3]
    jac = np.concatenate([ik.r_st / rz, _cross(ik.rho, ik.r_st) / rz], axis=-1)
    try:
        jinv = np.linalg.inv(jac)
    except np.linalg.LinAlgError:  # exactly singular somewhere: say where
        _check_conditioning(jac)
        raise
    _check_conditioning(jac, jinv)
    mq = np.swapaxes(jinv, 1, 2) @ tool.spatial @ jinv
    diag = params.slider_masses + 0.5 * params.strut_masses
    return mq + np.eye(6) * diag
