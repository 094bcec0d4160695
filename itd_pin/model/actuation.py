"""What the actuators of a :class:`~itd_pin.model.chain.ClosedChain` leave free (issue 27).

An under-actuated chain (mobility above the number of actuators) is a chain: held at its
actuators, its closures leave *passive directions*, the null space of the closure
Jacobian's passive columns. Some of them are *idle*: they move no body's centre of mass,
no tool frame and no actuator (a rod between two spherical joints spinning about its own
axis) and change nothing that matters; the others move the mechanism (a pendulum hanging
from a five-bar). :class:`ActuationMixin` holds them as methods of the chain (it reads
the attributes the chain sets: ``clm``, ``data``, the index arrays, ``_n_passive_free``).
A plant simulates the idle directions, or holds them on :meth:`~ActuationMixin.with_idle_held`'s
copy (one passive joint locked per idle direction): the user's choice.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError
from itd_pin.model import closures
from itd_pin.model.loader import ClosedLoopModel

RANK_RTOL = 1e-9
"""Singular values below ``RANK_RTOL`` times the largest count as zero (rank, mobility)."""


def rank(matrix: np.ndarray) -> int:
    """Numerical rank of ``matrix`` (relative to :data:`RANK_RTOL`)."""
    if matrix.size == 0:
        return 0
    s = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(s > RANK_RTOL * max(s[0], 1e-300)))


class ActuationMixin:
    """Full or under-actuation and the passive directions, a base of
    :class:`~itd_pin.model.chain.ClosedChain`."""

    @property
    def fully_actuated(self) -> bool:
        """The actuators fix every degree of freedom (mobility = number of actuators)."""
        return self._n_passive_free == 0

    @property
    def n_passive(self) -> int:
        """Degrees of freedom the actuators leave free (mobility - number of actuators, more
        where the loops lock some actuators to others)."""
        return self._n_passive_free

    def passive_directions(self, q: np.ndarray | None = None) -> np.ndarray:
        """An orthonormal basis (nv, :attr:`n_passive`) of the motions the closures allow with
        the actuators (and the root) held: the null space of the closure Jacobian's passive
        columns at ``q`` (default the reference assembly), zero on the actuated and root
        coordinates. Empty (nv, 0) for a fully actuated chain. Ordered as
        :meth:`split_passive_directions` returns them: the moving ones first, then the idle.
        """
        moving, idle = self.split_passive_directions(q)
        return np.hstack([moving, idle])

    def idle_directions(self, q: np.ndarray | None = None) -> np.ndarray:
        """The idle part (nv, k) of :meth:`passive_directions`: the passive motions that move
        no actuator, no tool frame and no body's centre of mass (a rod between two
        spherical joints spinning about its own axis)."""
        return self.split_passive_directions(q)[1]

    def split_passive_directions(
        self, q: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(moving, idle)``: orthonormal bases (nv, k_m) and (nv, k_i) of the passive
        directions at ``q`` (default the reference assembly), ``k_m + k_i =``
        :attr:`n_passive`.

        A direction is idle when it moves no body's centre of mass (bodies with mass), no
        tool frame (its twist) and, by construction, no actuator; singular values of that
        velocity map below :data:`RANK_RTOL` times the map's largest (over all coordinates)
        count as zero.
        """
        q = self.q_reference if q is None else as_float_array(q, "q", (self.nq,))
        nv = self.nv
        if self._n_passive_free == 0:
            return np.zeros((nv, 0)), np.zeros((nv, 0))
        jac = closures.closure_jacobian(self.clm, self.data, q)[:, self.passive_v]
        if jac.size:
            null = np.linalg.svd(jac)[2][rank(jac) :].T
        else:  # no closure rows: every passive coordinate is free
            null = np.eye(self.passive_v.size)
        basis = np.zeros((nv, null.shape[1]))
        basis[self.passive_v] = null
        motion = self._body_motion_map(q)
        scale = np.linalg.norm(motion, 2) if motion.size else 0.0
        moved = motion @ basis
        if not moved.size or scale == 0.0:
            return basis, np.zeros((nv, 0))
        _, s, wt = np.linalg.svd(moved)
        k = int(np.sum(s > RANK_RTOL * scale))
        return basis @ wt[:k].T, basis @ wt[k:].T

    def _body_motion_map(self, q: np.ndarray) -> np.ndarray:
        """(m, nv) the velocities a motion ``v`` gives the bodies' centres of mass (3 rows
        per body with mass, joint-local axes) and the tool frame (6 rows, its twist)."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows = []
        for j in range(1, model.njoints):
            body = model.inertias[j]
            if body.mass <= 0.0:
                continue
            jj = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL)
            rows.append(jj[:3] - pin.skew(body.lever) @ jj[3:])  # v + w x c
        if self.tool_frame is not None:
            rows.append(
                pin.getFrameJacobian(model, data, self.tool_frame, pin.ReferenceFrame.LOCAL)
            )
        return np.vstack(rows) if rows else np.zeros((0, model.nv))

    def with_idle_held(self) -> ActuationMixin:  # a ClosedChain: its own type
        """A copy whose idle directions are held: for each, the one-degree-of-freedom
        passive joint that carries most of it is locked at the reference assembly
        (Pinocchio's ``buildReducedModel``); the mechanism, its closures, actuators, tool
        and limits are kept. The plant then simulates the chain without its idle spins
        (``Plant(chain.with_idle_held())``; ``Plant(chain)`` simulates them). ``self``
        where there is no idle direction.

        Raises:
            InvalidInputError: An idle direction that no one-degree-of-freedom passive
                joint carries (only multi-DOF joints move it).
        """
        idle = self.idle_directions()
        if not idle.shape[1]:
            return self
        model = self.model
        one_dof = {
            model.joints[j].idx_v: j
            for j in range(1, model.njoints)
            if model.joints[j].nv == 1 and model.joints[j].idx_v in set(self.passive_v)
        }
        locked, remaining = [], idle
        for _ in range(idle.shape[1]):
            weight = {iv: float(np.abs(remaining[iv]).max()) for iv in one_dof}
            iv = max(weight, key=weight.get) if weight else None
            if iv is None or weight[iv] <= RANK_RTOL:
                raise InvalidInputError(
                    "chain", f"{self.source}: an idle direction moves no one-DOF passive joint"
                )
            locked.append(one_dof.pop(iv))
            row = remaining[iv][None, :]  # keep the part of the idle space with v_iv = 0
            remaining = remaining @ np.linalg.svd(row)[2][1:].T
        reduced = pin.buildReducedModel(model, sorted(locked), self.q_reference)

        def frame(fid: int) -> int:
            f = model.frames[fid]  # a locked joint's frame became a fixed joint's
            if reduced.existFrame(f.name, f.type):
                return reduced.getFrameId(f.name, f.type)
            return reduced.getFrameId(f.name, pin.FrameType.FIXED_JOINT)

        loops = [
            dataclasses.replace(loop, frame1=frame(loop.frame1), frame2=frame(loop.frame2))
            for loop in self.clm.loops
        ]
        clm = ClosedLoopModel(reduced, loops, self.clm.xml, self.clm.unlimited_joints)
        q = np.zeros(reduced.nq)
        for j in range(1, reduced.njoints):
            old = model.joints[model.getJointId(reduced.names[j])]
            new = reduced.joints[j]
            q[new.idx_q : new.idx_q + new.nq] = self.q_reference[old.idx_q : old.idx_q + old.nq]
        names = ", ".join(model.names[j] for j in sorted(locked))
        return type(self)(
            clm, self.actuated, self.root, self.tool, q_guess=q,
            source=f"{self.source} (idle held: {names})", workspace=self.workspace,
            limits=self.limits,
        )  # fmt: skip
