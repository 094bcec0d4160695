"""What a plant's states read as: tool and root poses, actuator positions and velocities,
the stroke, the energy (:class:`PlantReadout`, a base of
:class:`~itd_pin.simulation.plant.Plant`; the stepping lives there and in
:mod:`~itd_pin.simulation.python_steps`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.exceptions import StrokeLimitError
from itd_pin.simulation.plant_config import PlantResult, actuator_kinds


class PlantReadout:
    """The plant's states read in the chain's terms: :meth:`poses`, :meth:`actuators`,
    :meth:`check_stroke` and their batched forms."""

    def actuators(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Actuator positions [m or rad] and velocities of a state, in actuator order (the
        positions may be a view of ``q``)."""
        act = self._act_q_view
        qa = q[act] if act is not None else self.chain.actuator_positions(q)
        return qa, v[self._act_v]

    def check_stroke(self, q: np.ndarray, t: float, hint: str) -> None:
        """Raise :class:`StrokeLimitError` when an actuator left its position limits."""
        if not self._check_stroke:
            return
        stroke = self._stroke
        sq = q[self._act_q] if self._act_q is not None else self.chain.actuator_positions(q)
        if not (sq.min() >= self._stroke_lo_max and sq.max() <= self._stroke_hi_min):
            outside = (sq < stroke[:, 0]) | (sq > stroke[:, 1])
            if not outside.any():  # inside every actuator's own range after all
                return
            i = int(np.argmax(outside))
            raise StrokeLimitError(
                i, float(sq[i]), tuple(stroke[i]), hint=hint, actuator=self.chain.actuated[i],
                unit="m" if actuator_kinds(self.chain)[i] == "prismatic" else "rad",
            )  # fmt: skip

    def stroke_violation(self, qs: np.ndarray) -> int:
        """Row of the first configuration of ``qs`` (k, nq) with an actuator outside its
        position limits (:meth:`check_stroke` raises there), or -1: one vectorised pass."""
        if not self._check_stroke or not qs.shape[0]:
            return -1
        stroke = self._stroke
        if self._act_q is not None:
            sq = qs[:, self._act_q]
        else:
            sq = np.array([self.chain.actuator_positions(q) for q in qs])
        bad = np.flatnonzero(((sq < stroke[:, 0]) | (sq > stroke[:, 1])).any(axis=1))
        return int(bad[0]) if bad.size else -1

    def _result(self, rec_t, rec_q, rec_v, rec_r, rec_f, status, message) -> PlantResult:
        qs = np.array(rec_q)
        tool = np.empty((len(qs), 4, 4))
        fid = self.chain.tool_frame
        for k, qk in enumerate(qs):
            if fid is None:
                tool[k] = np.eye(4)
                continue
            pin.framesForwardKinematics(self.model, self.data, qk)
            tool[k] = self.data.oMf[fid].homogeneous
        vs = np.array(rec_v)
        act = np.array([self.actuators(qk, vk)[0] for qk, vk in zip(qs, vs, strict=True)])
        return PlantResult(
            time=np.array(rec_t),
            q=qs,
            v=vs,
            actuator_q=act.reshape(len(qs), self.n_actuated),
            actuator_v=vs[:, self._act_v],
            tool_in_world=tool,
            closure_residual=np.array(rec_r),
            forces=np.array(rec_f),
            status=status,
            message=message,
        )

    def pose_series(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, 4, 4) tool and root poses in the world of configurations ``qs`` (k, nq)
        (:meth:`poses` of each; on the compiled plant in one call, bit for bit)."""
        chain = self.chain
        if self._core is not None and qs.shape[0]:
            frames = [f for f in (chain.tool_frame, chain.root_frame) if f is not None]
            poses = self._core.chain.frame_poses(qs, frames)
            eye = np.broadcast_to(np.eye(4), (qs.shape[0], 4, 4))
            tool = poses[:, 0] if chain.tool_frame is not None else eye
            base = poses[:, -1] if chain.root_frame is not None else eye
            return np.ascontiguousarray(tool), np.ascontiguousarray(base)
        tool, base = np.empty((qs.shape[0], 4, 4)), np.empty((qs.shape[0], 4, 4))
        for k, q in enumerate(qs):
            tool[k], base[k] = self.poses(q)
        return tool, base

    def actuator_series(self, qs: np.ndarray, vs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, n_a) actuator positions and velocities of states ``qs``, ``vs`` (rows:
        :meth:`actuators`)."""
        if self._act_q is not None:
            qa = qs[:, self._act_q]
        else:
            qa = np.array([self.chain.actuator_positions(q) for q in qs]).reshape(
                qs.shape[0], self.n_actuated
            )
        return qa, vs[:, self._act_v]

    def poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(4, 4) tool and root poses in the world for configuration ``q`` (a fixed root:
        the identity; a chain without a tool frame: the identity for the tool)."""
        pin.forwardKinematics(self.model, self.data, q)
        chain = self.chain
        tool = (
            np.eye(4)
            if chain.tool_frame is None
            else pin.updateFramePlacement(self.model, self.data, chain.tool_frame).homogeneous
        )
        if chain.root_frame is None:
            return tool, np.eye(4)
        base = pin.updateFramePlacement(self.model, self.data, chain.root_frame).homogeneous
        return tool, base

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """[J] kinetic plus potential energy of the whole model (root included)."""
        return float(
            pin.computeKineticEnergy(self.model, self.data, q, v)
            + pin.computePotentialEnergy(self.model, self.data, q)
        )
