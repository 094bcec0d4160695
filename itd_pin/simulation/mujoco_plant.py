"""MuJoCo as an independent plant (cross-check), on the MJCF export of the same robot.

Requires the optional ``mujoco`` package (``pip install itd-pin[mujoco]``).
MuJoCo's loop closures are soft ``connect`` constraints (see
:mod:`itd_pin.description.mjcf` for the settings); results agree with the
Pinocchio plant to the tolerance those settings allow, not to machine precision.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.description.mjcf import DEFAULT_SOLIMP, generate_mjcf
from itd_pin.description.params import N_AXES
from itd_pin.exceptions import InvalidInputError
from itd_pin.robot import Robot


def _import_mujoco():
    try:
        import mujoco
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise InvalidInputError(
            "mujoco",
            "MuJoCo is not installed: pip install 'itd-pin[mujoco]' (or pip install mujoco)",
        ) from None
    return mujoco


class MujocoPlant:
    """The robot in MuJoCo with a world-fixed base at ``base_pose``.

    Args:
        robot: The robot (its parameters and gravity are exported).
        strut_model: ``"distributed"`` or ``"lumped"`` strut inertia.
        base_pose: (4, 4) base pose in the world (fixed).
        timestep: [s] MuJoCo step (RK4 integrator).
        solref: loop-closure ``solref`` (time constant [s], damping ratio); default
            ``(2 timestep, 1)``: the stiffest MuJoCo recommends for the step.
        solimp: loop-closure ``solimp`` (default impedance 0.9999: nearly hard).
    """

    def __init__(
        self,
        robot: Robot,
        strut_model: str = "distributed",
        base_pose: np.ndarray | None = None,
        timestep: float = 1e-4,
        solref=None,
        solimp=DEFAULT_SOLIMP,
    ) -> None:
        mujoco = _import_mujoco()
        if not timestep > 0:
            raise InvalidInputError("timestep", f"must be > 0 s, got {timestep}")
        solref = (2.0 * timestep, 1.0) if solref is None else solref
        self.solref, self.solimp = tuple(solref), tuple(solimp)
        self._mj = mujoco
        self.robot = robot
        self.base_pose = np.eye(4) if base_pose is None else np.asarray(base_pose, dtype=float)
        self.xml = generate_mjcf(
            robot.params,
            strut_model=strut_model,
            base_pose=self.base_pose,
            timestep=timestep,
            gravity_world=robot.gravity_world,
            solref=solref,
            solimp=solimp,
        )
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.slider_qpos = np.array([m.joint(f"actuator_{i}").qposadr[0] for i in range(N_AXES)])
        self.slider_dof = np.array([m.joint(f"actuator_{i}").dofadr[0] for i in range(N_AXES)])
        self.hinge_qpos = np.array(
            [[m.joint(f"strut_{i}_u{k}").qposadr[0] for k in (1, 2)] for i in range(N_AXES)]
        )
        self.hinge_dof = np.array(
            [[m.joint(f"strut_{i}_u{k}").dofadr[0] for k in (1, 2)] for i in range(N_AXES)]
        )
        self.tool_qpos = m.joint("tool_free").qposadr[0]
        self.tool_dof = m.joint("tool_free").dofadr[0]
        self.tool_body = m.body("tool").id

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set MuJoCo's state from a Pinocchio ``(q, v)`` of the same robot (fixed base)."""
        idx = self.robot.indices
        d = self.data
        d.qpos[self.slider_qpos] = q[idx.slider_q]
        d.qvel[self.slider_dof] = v[idx.slider_v]
        d.qpos[self.hinge_qpos.ravel()] = q[idx.strut_q].ravel()
        d.qvel[self.hinge_dof.ravel()] = v[idx.strut_v].ravel()
        tool_in_base = pin.XYZQUATToSE3(q[idx.tool_q])
        tool_world = pin.SE3(self.base_pose) * tool_in_base
        quat = pin.Quaternion(tool_world.rotation)
        a = self.tool_qpos
        d.qpos[a : a + 3] = tool_world.translation
        d.qpos[a + 3 : a + 7] = [quat.w, quat.x, quat.y, quat.z]  # MuJoCo order: w x y z
        nu = v[idx.tool_v]  # relative twist in the tool frame = body twist (base fixed)
        b = self.tool_dof
        d.qvel[b : b + 3] = tool_world.rotation @ nu[:3]  # MuJoCo: linear velocity, world axes
        d.qvel[b + 3 : b + 6] = nu[3:]  # MuJoCo: angular velocity, body axes
        d.time = 0.0
        self._mj.mj_forward(self.model, self.data)

    def tool_in_world(self) -> np.ndarray:
        """(4, 4) current tool pose."""
        pose = np.eye(4)
        pose[:3, :3] = self.data.xmat[self.tool_body].reshape(3, 3)
        pose[:3, 3] = self.data.xpos[self.tool_body]
        return pose

    def slider_positions(self) -> np.ndarray:
        """(6,) [m] current actuator positions."""
        return self.data.qpos[self.slider_qpos].copy()

    def closure_residual(self) -> float:
        """[m] largest gap of the connect constraints (MuJoCo's constraint violation)."""
        m, d = self.model, self.data
        worst = 0.0
        for i in range(N_AXES):
            eq = m.equality(f"closure_{i}")
            b1, b2 = eq.obj1id[0], eq.obj2id[0]
            p1 = d.xpos[b1] + d.xmat[b1].reshape(3, 3) @ eq.data[0:3]
            p2 = d.xpos[b2] + d.xmat[b2].reshape(3, 3) @ eq.data[3:6]
            worst = max(worst, float(np.abs(p1 - p2).max()))
        return worst

    def simulate(self, forces, duration: float, record_every: int = 1) -> dict:
        """Run with actuator ``forces`` [N] (``f(t) -> (6,)`` held over each step, or a constant).

        Returns:
            dict of arrays: ``time``, ``tool_in_world`` (n, 4, 4), ``slider_q`` (n, 6),
            ``closure_residual`` (n,).
        """
        mj = self._mj
        h = self.model.opt.timestep
        n = round(duration / h)
        if callable(forces):
            force_fn = forces
        else:
            constant = np.asarray(forces, dtype=float)

            def force_fn(t):
                return constant

        out = {"time": [], "tool_in_world": [], "slider_q": [], "closure_residual": []}
        for k in range(n + 1):
            if k % record_every == 0 or k == n:
                out["time"].append(k * h)
                out["tool_in_world"].append(self.tool_in_world())
                out["slider_q"].append(self.slider_positions())
                out["closure_residual"].append(self.closure_residual())
            if k == n:
                break
            self.data.qfrc_applied[:] = 0.0
            self.data.qfrc_applied[self.slider_dof] = force_fn(k * h)
            mj.mj_step(self.model, self.data)
        return {key: np.array(val) for key, val in out.items()}
