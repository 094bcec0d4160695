r"""Closed-loop kinematics of a :class:`~itd_pin.model.chain.ClosedChain`: assembly and completion.

* ``assemble``: actuator positions → full ``q`` (Gauss–Newton on the closures, actuators
  and root held);
* ``complete``: actuator rates and accelerations → full ``v, a`` satisfying
  :math:`J v = 0` and :math:`J a + \gamma = 0`;
* ``state``: both at once; ``root_motion``: a hand-held root's :class:`~itd_pin.state.BodyState`
  in Pinocchio's convention.

:class:`AssemblyMixin` holds them as methods of the chain (it reads the attributes
:class:`~itd_pin.model.chain.ClosedChain` sets: ``clm``, ``data``, the index arrays).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array
from itd_pin.exceptions import AssemblyError, ConvergenceError, InvalidInputError
from itd_pin.model import closures
from itd_pin.state import BodyState, local_motion


class AssemblyMixin:
    """Assembly and velocity/acceleration completion, a base of
    :class:`~itd_pin.model.chain.ClosedChain`."""

    def _set_actuated(self, q: np.ndarray, q_actuated: np.ndarray) -> None:
        for (iq, nq), x in zip(self._actuated_q, q_actuated, strict=True):
            if nq == 1:
                q[iq] = x
            else:  # unbounded revolute: (cos, sin)
                q[iq], q[iq + 1] = np.cos(x), np.sin(x)

    def assemble(
        self,
        q_actuated: np.ndarray,
        q_guess: np.ndarray | None = None,
        root_in_world: np.ndarray | None = None,
        tol: float = 1e-12,
    ) -> np.ndarray:
        """Closed-loop forward kinematics: the full configuration for actuator positions.

        Args:
            q_actuated: (n_a,) actuated joint positions [m] or [rad].
            q_guess: (nq,) start (selects the assembly mode); default the reference.
            root_in_world: (4, 4) root pose for a hand-held root (identity if omitted).
            tol: Largest closure residual accepted [m].

        Returns:
            (nq,) configuration whose closures hold to ``tol``.

        Raises:
            AssemblyError: The loops cannot be closed (out of reach, singular); carries the
                residual reached. The chain is never returned open.
        """
        q_actuated = as_float_array(q_actuated, "q_actuated", (self.n_actuated,))
        q = (
            self.q_reference.copy()
            if q_guess is None
            else as_float_array(q_guess, "q_guess", (self.nq,)).copy()
        )
        self._set_actuated(q, q_actuated)
        if self.root == "free" and root_in_world is not None:
            q[self.root_q] = self.root_configuration(root_in_world)
        try:
            q, _ = closures._project(self.clm, self.data, q, self.known_v, tol, 100)
        except ConvergenceError as exc:
            raise AssemblyError(
                f"{self.source}: cannot close the loops at actuator positions "
                f"{np.array2string(q_actuated, precision=6)} (out of reach or singular)",
                exc.residual,
                exc.iterations,
                q_actuated,
            ) from None
        return q

    def root_motion(self, base: BodyState | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Root ``(q (7,), v (6,), a (6,))`` in Pinocchio's convention from a :class:`BodyState`."""
        if self.root != "free":
            raise InvalidInputError("base", "a fixed-root chain takes no base motion")
        if not isinstance(base, BodyState) or base.batched:
            raise InvalidInputError("base", "expected one unbatched BodyState")
        nu, acc = local_motion(base)
        return pin.SE3ToXYZQUAT(pin.SE3(base.pose)), nu.vector, acc.vector

    def _known_motion(self, base: BodyState | None, root_v=None, root_a=None):
        if base is not None:
            _, rv, ra = self.root_motion(base)
            return rv, ra
        n = self.root_v.size
        rv = np.zeros(n) if root_v is None else as_float_array(root_v, "root_v", (n,))
        ra = np.zeros(n) if root_a is None else as_float_array(root_a, "root_a", (n,))
        return rv, ra

    def complete(
        self,
        q: np.ndarray,
        qd_actuated: np.ndarray,
        qdd_actuated: np.ndarray,
        base: BodyState | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Full ``v, a`` from the actuator rates: the passive ones from the closures.

        Args:
            q: (nq,) an assembled configuration.
            qd_actuated, qdd_actuated: (n_a,) actuator velocities and accelerations.
            base: The hand-held root's motion (world convention); ``None``: at rest.

        Returns:
            ``v`` (nv,), ``a`` (nv,) with ``J v = 0`` and ``J a + drift = 0``.

        Raises:
            SingularityError: The passive coordinates are not determined (singular configuration).
        """
        q = as_float_array(q, "q", (self.nq,))
        qd = as_float_array(qd_actuated, "qd_actuated", (self.n_actuated,))
        qdd = as_float_array(qdd_actuated, "qdd_actuated", (self.n_actuated,))
        rv, ra = self._known_motion(base)
        v = np.zeros(self.nv)
        a = np.zeros(self.nv)
        v[self.actuated_v], a[self.actuated_v] = qd, qdd
        v[self.root_v], a[self.root_v] = rv, ra
        jac = closures.closure_jacobian(self.clm, self.data, q)
        v = closures.complete_velocity(self.clm, self.data, q, v, self.known_v, jac)
        a = closures.complete_acceleration(self.clm, self.data, q, v, a, self.known_v, jac)
        return v, a

    def state(
        self,
        q_actuated: np.ndarray,
        qd_actuated: np.ndarray,
        qdd_actuated: np.ndarray,
        base: BodyState | None = None,
        q_guess: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, v, a)`` from actuator positions, rates and accelerations (and the base motion)."""
        root_pose = None if base is None else base.pose
        if base is not None and self.root != "free":
            raise InvalidInputError("base", "a fixed-root chain takes no base motion")
        q = self.assemble(q_actuated, q_guess, root_pose)
        v, a = self.complete(q, qd_actuated, qdd_actuated, base)
        return q, v, a
