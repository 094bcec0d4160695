"""The ITD II plugged into the generic stack: its chain's plant hooks and its control model.

The plant, the controller and :func:`~itd_pin.simulation.loop.simulate` run on any
:class:`~itd_pin.model.chain.ClosedChain`; what is the ITD II's own comes from here
(the robot-specific layer, above the generic core; ``tests/test_layering.py``):

* :class:`ItdChain` — the robot as a :class:`ClosedChain` (``Robot.chain()``) whose
  plant hooks use the paper's closed form: the start state from the closed-form
  inverse kinematics (eqs. 1–5) polished onto the closures, the check that no strut
  left its assembly mode, and the actuator limits of its ``RobotParams``.
* :class:`ClosedFormControlModel` — the controller's model (``Robot.control_model()``):
  references from the closed-form kinematics (eqs. 1–17) and ``M_q`` in closed form
  (the feed-forward members are :mod:`itd_pin.robots.itd2.feedforward`'s).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from itd_pin.model.chain import ClosedChain
from itd_pin.robots.itd2._fast import closed_form_references
from itd_pin.robots.itd2.errors import StrutSingularityError
from itd_pin.state import BodyState

if TYPE_CHECKING:
    from itd_pin.robots.itd2.robot import Robot

MIN_STRUT_Z_RATIO = 0.05
"""Smallest ``σ r_st,z / l`` a plant state may have (0: a strut lies across its guide)."""


class ItdChain(ClosedChain):
    """The ITD II as a :class:`ClosedChain`, with the plant hooks of its closed form.

    Built by ``Robot.chain(strut_model)``; everything generic (assembly, completion,
    dynamics, tool IK) is the :class:`ClosedChain`'s, unchanged.

    Args:
        robot: the ``Robot`` (its ``params`` and ``indices``).
        strut_model: ``"distributed"`` or ``"lumped"``.
        **kwargs: for :class:`ClosedChain`.
    """

    def __init__(self, robot: Robot, strut_model: str, *args: object, **kwargs: object) -> None:
        self.strut_model = strut_model
        super().__init__(*args, owner=robot, **kwargs)

    @property
    def robot(self) -> Robot:
        """The ``Robot`` this chain belongs to."""
        return self.owner

    def initial_state(
        self, tool: BodyState, base: BodyState | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` from the closed-form inverse kinematics, polished onto the closures
        (``Robot.state``)."""
        q, v, _ = self.owner.state(tool, base, self.strut_model)
        return q, v

    def _strut_check_data(self):
        """What :meth:`check_states` needs, read from the robot once (it runs every step)."""
        cached = self.__dict__.get("_strut_check")
        if cached is None:
            p, idx = self.owner.params, self.owner.indices
            cached = (
                idx.tool_q,
                idx.slider_q,
                np.ascontiguousarray(p.tool_joints, dtype=float),
                np.asarray(p.slider_home_z, dtype=float),
                p.assembly_mode / np.asarray(p.strut_lengths, dtype=float),
            )
            self.__dict__["_strut_check"] = cached
        return cached

    def check_states(self, qs: np.ndarray, times: np.ndarray) -> None:
        """Refuse states whose struts left their assembly mode or lie nearly across their guides.

        The forward kinematics of the hexapod has other solutions (a strut on the
        other side of its tool joint); a soft servo can drive the mechanism
        through the singularity between them, which the real machine cannot.

        ``qs`` (k, nq) is checked in one vectorised pass (the closed loop checks its
        states in blocks); the first state below the bound is re-evaluated alone, so
        the error (strut, value, time) is the one a state-by-state check raises.

        Raises:
            SingularityError: at the first such state (names the strut and the time).
        """
        tool_q, slider_q, joints, home_z, scale = self._strut_check_data()
        qs = np.asarray(qs, dtype=float).reshape(-1, qs.shape[-1])
        if qs.shape[0] == 1:  # one state (a step from Python): no batch bookkeeping
            r = _strut_ratio(qs[0], tool_q, slider_q, joints, home_z, scale)
            if r.min() >= MIN_STRUT_Z_RATIO:
                return
            _raise_strut(r, float(np.reshape(times, -1)[0]))
        # σ r_st,z / l of each strut: the tool joints' height in the base (row 2 of the
        # tool's rotation from its XYZQUAT, Eigen's formula) against the sliders'
        tool = qs[:, tool_q]
        x, y, z, w = tool[:, 3], tool[:, 4], tool[:, 5], tool[:, 6]
        tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
        row2 = np.stack((tz * x - ty * w, tz * y + tx * w, 1.0 - (tx * x + ty * y)), axis=1)
        r_t_z = tool[:, 2:3] + row2 @ joints.T
        ratio = scale * (home_z + qs[:, slider_q] - r_t_z)
        # a margin far above rounding: candidates are confirmed one by one below
        low = np.flatnonzero(ratio.min(axis=1) < MIN_STRUT_Z_RATIO + 1e-9)
        for k in low:
            r = _strut_ratio(qs[k], tool_q, slider_q, joints, home_z, scale)
            if r.min() < MIN_STRUT_Z_RATIO:
                _raise_strut(r, float(times[k]))


def _raise_strut(r: np.ndarray, t: float) -> None:
    """The :class:`SingularityError` of a state whose struts' ratios ``r`` fell below the bound."""
    i = int(np.argmin(r))
    raise StrutSingularityError(
        f"t = {t:.6f} s: strut {i} reached its singularity "
        f"(r_st,z / l = {r[i]:.3f}, below {MIN_STRUT_Z_RATIO}): the tool left "
        "the workspace",
        strut=i,
        value=float(r[i]),
        threshold=MIN_STRUT_Z_RATIO,
    )


def _strut_ratio(q, tool_q, slider_q, joints, home_z, scale) -> np.ndarray:
    """σ r_st,z / l of each strut in one state (Pinocchio's SE(3) of the tool's XYZQUAT)."""
    tool_in_base = pin.XYZQUATToSE3(q[tool_q])
    r_t_z = tool_in_base.translation[2] + joints @ tool_in_base.rotation[2]
    return scale * (home_z + q[slider_q] - r_t_z)


class ClosedFormControlModel:
    """The ITD II's control model for :class:`~itd_pin.control.controller.Controller`:
    the closed-form references (its feed-forward members are
    :mod:`itd_pin.robots.itd2.feedforward`'s).

    Args:
        robot: the controller's ``Robot``.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def references(
        self, tool: BodyState, base: BodyState
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed-form ``q_d, q̇_d`` (eqs. 1–7) and ``M_q`` at the reference pose, in one
        compiled pass (the robot's ``slider_kinematics`` and ``actuator_mass_matrix`` to
        rounding; their errors where a reference leaves the workspace)."""
        robot = self.robot
        return closed_form_references(robot.params, robot._kernel_constants(False), tool, base)
