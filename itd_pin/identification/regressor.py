r"""The closed-chain regressor: actuator forces linear in the dynamic parameters.

On the spanning tree Pinocchio gives the joint-torque regressor
(``computeJointTorqueRegressor``): :math:`\tau = Y_{tree}(q, v, a)\,\pi_{tree}`,
with :math:`\pi_{tree}` the ten standard parameters of every joint's body
(Pinocchio's ``Inertia.toDynamicParameters``: :math:`m, mc_x, mc_y, mc_z,
I_{xx}, I_{xy}, I_{yy}, I_{xz}, I_{yz}, I_{zz}`, first moment and rotational
inertia about the joint frame's origin, joint axes). The closed chain supplies
:math:`\tau` through actuator, closure and root forces, one linear system
(:func:`itd_pin.numerics.force_system.force_system`):

.. math::
    [S_a^T\; J_c^T\; S_r^T]\,(F, \lambda, w) = \tau = Y_{tree}\,\pi_{tree}

so the same elimination applied column by column to :math:`Y_{tree}` gives
:math:`F = Y_a(q, v, a)\,\pi_{tree}` (and the root wrench
:math:`w = Y_r\,\pi_{tree}`). With a free (hand-held) root the root's motion is
prescribed (its entries of ``v, a``); its wrench absorbs the root rows, so the
root body's parameters drop out of :math:`Y_a`. Actuator friction adds the
columns of :class:`~itd_pin.identification.friction.FrictionModel`:

.. math::
    F = Y_a(q, v, a)\,\pi_{tree} + Y_f(\dot q_a)\,\pi_f = Y\,\pi

The standard parameter vector is :math:`\pi = (\pi_{tree}, \pi_f)`, names in
:attr:`ClosedChainRegressor.names` (``"<joint>.m"``, ``"<joint>.mc_x"``,
``"<joint>.I_xx"``, …, ``"viscous[i]"``, ``"coulomb[i]"``). Only combinations
of it are identifiable: :mod:`itd_pin.identification.base`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pinocchio as pin

from itd_pin.dynamics.closed_loop import force_system, solve_force_system
from itd_pin.exceptions import InvalidInputError
from itd_pin.identification.friction import FrictionModel
from itd_pin.model import closures
from itd_pin.model.chain import ClosedChain
from itd_pin.model.loader import ClosedLoopModel

if TYPE_CHECKING:
    from itd_pin.simulation.friction import Friction
    from itd_pin.state import BodyState

BODY_PARAMETERS = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")
"""Pinocchio's order of a body's ten standard parameters (``Inertia.toDynamicParameters``)."""


def _indices(idx, name: str, nv: int) -> np.ndarray:
    arr = np.zeros(0, dtype=int) if idx is None else np.asarray(idx, dtype=int).ravel()
    if arr.size and (arr.min() < 0 or arr.max() >= nv):
        raise InvalidInputError(name, f"indices must lie in [0, {nv}), got {arr.tolist()}")
    if np.unique(arr).size != arr.size:
        raise InvalidInputError(name, f"indices repeat: {arr.tolist()}")
    return arr


class ClosedChainRegressor:
    """``F = Y(q, v, a) π`` for a closed chain with actuated coordinates and an optional root.

    Args:
        chain: a :class:`~itd_pin.model.loader.ClosedLoopModel`, or an object with a
            ``closed_loop_model`` / ``clm`` attribute holding one (e.g. a
            :class:`~itd_pin.model.chain.ClosedChain`).
        actuated_v: v indices of the actuated coordinates (regressor rows, in this order);
            ``None`` takes the chain's ``actuated_v`` (a ``ClosedChain``'s actuators).
        root_v: v indices of a free-flying root whose motion is prescribed, or ``None``
            (with ``actuated_v=None``: the chain's ``root_v``).
        friction: the friction columns' shape, or ``None`` for a rigid-body regressor only.

    Raises:
        InvalidInputError: indices out of range, repeated or overlapping.
    """

    def __init__(
        self,
        chain: ClosedLoopModel | ClosedChain,
        actuated_v: Sequence[int] | np.ndarray | None = None,
        root_v: Sequence[int] | np.ndarray | None = None,
        friction: FrictionModel | None = None,
    ) -> None:
        if actuated_v is None:
            if not hasattr(chain, "actuated_v"):
                raise InvalidInputError(
                    "actuated_v", "give the actuated v indices (the chain does not name them)"
                )
            actuated_v, root_v = chain.actuated_v, getattr(chain, "root_v", root_v)
        clm = chain
        if not isinstance(clm, ClosedLoopModel):
            for attr in ("closed_loop_model", "clm"):
                candidate = getattr(chain, attr, None)
                candidate = candidate() if callable(candidate) else candidate
                if isinstance(candidate, ClosedLoopModel):
                    clm = candidate
                    break
            else:
                raise InvalidInputError(
                    "chain", f"expected a ClosedLoopModel, got {type(chain).__name__}"
                )
        if friction is not None and not isinstance(friction, FrictionModel):
            raise InvalidInputError("friction", "expected a FrictionModel or None")
        self.clm = clm
        self.model = clm.model
        self.data = self.model.createData()
        nv = self.model.nv
        self.actuated_v = _indices(actuated_v, "actuated_v", nv)
        if self.actuated_v.size == 0:
            raise InvalidInputError("actuated_v", "at least one actuated coordinate is needed")
        self.root_v = _indices(root_v, "root_v", nv)
        if np.intersect1d(self.actuated_v, self.root_v).size:
            raise InvalidInputError("root_v", "a coordinate cannot be both actuated and the root")
        self.friction = friction
        self.n_actuated = int(self.actuated_v.size)
        self.n_rigid = 10 * (self.model.njoints - 1)
        names = [
            f"{self.model.names[j]}.{p}"
            for j in range(1, self.model.njoints)
            for p in BODY_PARAMETERS
        ]
        if friction is not None:
            names += friction.names(self.n_actuated)
        #: The standard parameters' names, in the order of the regressor's columns.
        self.names: tuple[str, ...] = tuple(names)
        self.n_parameters = len(names)

    @classmethod
    def for_robot(
        cls,
        robot: IdentifiableRobot,
        strut_model: str | None = None,
        friction: FrictionModel | str | None = "default",
        *,
        chain_options: Mapping[str, object] | None = None,
    ) -> ClosedChainRegressor:
        """The regressor of ``robot``: a :class:`~itd_pin.model.chain.ClosedChain` (its
        actuated joints, its root), or a robot that hands over its
        :class:`IdentificationHooks` (the ITD II: its sliders, its base).
        ``friction="default"`` is the plant's model (``FrictionModel()``).

        Args:
            robot: the chain or robot.
            strut_model: deprecated: ``chain_options={"strut_model": ...}``.
            friction: the friction columns' model, ``"default"`` or ``None`` (none).
            chain_options: the robot's own options, passed to its hooks as keywords (the
                ITD II's ``{"strut_model": "lumped"}``; a chain takes none).

        Raises:
            InvalidInputError: No hooks for ``robot``'s type, or options its hooks refuse.
        """
        if isinstance(friction, str) and friction == "default":
            friction = FrictionModel()
        options = _merged_options(chain_options, strut_model)
        return identification_hooks(robot).regressor(robot, friction, **options)

    # ---------------------------------------------------------------- parameters
    def standard_parameters(
        self, model: pin.Model | None = None, friction: Friction | None = None
    ) -> np.ndarray:
        """The standard parameter vector π of a model with this tree (default: the regressor's).

        Args:
            model: a ``pin.Model`` with the same joints (e.g. of a perturbed robot).
            friction: a plant :class:`~itd_pin.simulation.plant.Friction` (its
                coefficients fill the friction entries), or ``None`` (zeros).
        """
        model = self.model if model is None else model
        if model.njoints != self.model.njoints:
            raise InvalidInputError(
                "model", f"expected {self.model.njoints} joints, got {model.njoints}"
            )
        rigid = np.concatenate(
            [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
        )
        if self.friction is None:
            return rigid
        if friction is not None:  # one coefficient per actuator (a scalar is every actuator's)
            friction = friction.sized(self.n_actuated)
        coeffs = self.friction.coefficients(friction)
        if coeffs is None:
            coeffs = np.zeros(self.n_parameters - self.n_rigid)
        return np.concatenate([rigid, coeffs])

    def body_masses(self) -> dict[str, float]:
        """``{joint name: mass [kg]}`` of the regressor's model (the base parameters' leads)."""
        return {
            self.model.names[j]: float(self.model.inertias[j].mass)
            for j in range(1, self.model.njoints)
        }

    # ----------------------------------------------------------------- regressor
    def _check(self, q, v, a):
        m = self.model
        out = []
        for name, x, n in (("q", q, m.nq), ("v", v, m.nv), ("a", a, m.nv)):
            arr = np.asarray(x, dtype=float)
            if arr.shape != (n,):
                raise InvalidInputError(name, f"expected shape ({n},), got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise InvalidInputError(name, "contains NaN or inf")
            out.append(arr)
        return out

    def rigid(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, jac: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rigid-body regressors of the actuator forces and of the root wrench.

        ``(q, v, a)`` must satisfy the closures (e.g. from
        :func:`~itd_pin.model.closures.complete_acceleration`); ``jac`` may pass the
        closure Jacobian at ``q`` (any row basis of the closure constraints).

        Returns:
            ``(Y_a (n_a, n_rigid), Y_r (n_r, n_rigid))``: actuator forces [N] or [N m]
            and root wrench (root frame) per unit standard parameter.

        Raises:
            SingularityError: the actuators and closures cannot produce the motion.
        """
        q, v, a = self._check(q, v, a)
        ytree = pin.computeJointTorqueRegressor(self.model, self.data, q, v, a)
        if jac is None:
            jac = closures.closure_jacobian(self.clm, self.data, q)
        system = force_system(self.model.nv, jac, self.actuated_v, self.root_v)
        x, _ = solve_force_system(system, ytree)
        n_a = self.n_actuated
        return x[:n_a], x[n_a + jac.shape[0] :]

    def __call__(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, jac: np.ndarray | None = None
    ) -> np.ndarray:
        """The full regressor ``Y`` (n_a, n_parameters): rigid body, then friction columns."""
        ya, _ = self.rigid(q, v, a, jac)
        if self.friction is None:
            return ya
        return np.hstack([ya, self.friction.columns(np.asarray(v)[self.actuated_v])])

    def stack(
        self,
        qs: np.ndarray,
        vs: np.ndarray,
        accs: np.ndarray,
        jacs: np.ndarray | Sequence[np.ndarray] | None = None,
    ) -> np.ndarray:
        """Stacked regressor (N n_a, n_parameters), sample-major (rows ``k n_a + i``)."""
        qs, vs, accs = (np.asarray(x, dtype=float) for x in (qs, vs, accs))
        if not (qs.ndim == vs.ndim == accs.ndim == 2 and len(qs) == len(vs) == len(accs)):
            raise InvalidInputError("qs/vs/accs", "expected 2-D arrays with the same sample count")
        n = len(qs)
        out = np.empty((n * self.n_actuated, self.n_parameters))
        for k in range(n):
            jac = None if jacs is None else jacs[k]
            out[k * self.n_actuated : (k + 1) * self.n_actuated] = self(qs[k], vs[k], accs[k], jac)
        return out


def robot_states(
    robot: IdentifiableRobot,
    tool: BodyState,
    base: BodyState | None,
    strut_model: str | None = None,
    *,
    chain_options: Mapping[str, object] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closure-consistent tree states of ``robot`` along batched tool and base motions
    (world axes): its :class:`IdentificationHooks` (the ITD II: its closed-form
    poses and Pinocchio's constraint Jacobian), a chain's inverse kinematics
    (:meth:`~itd_pin.model.chain.ClosedChain.tool_state`) otherwise.

    Args:
        robot: the chain or robot.
        tool: batched tool motion (world).
        base: batched base motion (world), or ``None`` (a fixed root).
        strut_model: deprecated: ``chain_options={"strut_model": ...}``.
        chain_options: the robot's own options, passed to its hooks as keywords.

    Returns:
        ``(q (N, nq), v (N, nv), a (N, nv), jac (N, n_c, nv))``.

    Raises:
        InvalidInputError: No hooks for ``robot``'s type, or options its hooks refuse.
    """
    options = _merged_options(chain_options, strut_model)
    return identification_hooks(robot).states(robot, tool, base, **options)


def _merged_options(
    chain_options: Mapping[str, object] | None, strut_model: str | None = None
) -> dict[str, object]:
    """``chain_options`` as a dict, with the deprecated ``strut_model=`` keyword folded in
    (a :class:`DeprecationWarning` naming ``chain_options``).

    Raises:
        InvalidInputError: ``chain_options`` is no mapping, or both name ``strut_model``.
    """
    if chain_options is not None and not isinstance(chain_options, Mapping):
        raise InvalidInputError(
            "chain_options", f"expected a mapping, got {type(chain_options).__name__}"
        )
    options = dict(chain_options or {})
    if strut_model is not None:
        if "strut_model" in options:
            raise InvalidInputError(
                "strut_model", "given twice (also in chain_options); pass chain_options only"
            )
        warnings.warn(
            "strut_model= is deprecated; pass chain_options={'strut_model': ...}",
            DeprecationWarning,
            stacklevel=3,
        )
        options["strut_model"] = strut_model
    return options


@dataclass(frozen=True)
class IdentificationHooks:
    """What the identification needs of a kind of robot (one protocol): a chain's are
    generic; another robot hands its own over (``robot.identification_hooks()``).

    Attributes:
        regressor: ``regressor(robot, friction, **options) -> ClosedChainRegressor``.
        states: ``states(robot, tool, base, **options) -> (q, v, a, jac)`` batches of
            closure-consistent tree states along the (batched) tool and base motions.

        ``options`` are the robot's own (the callers' ``chain_options``: the ITD II's
        ``strut_model``); each hook takes the same ones.
    """

    regressor: Callable[..., ClosedChainRegressor]
    states: Callable[..., tuple]


class HasIdentificationHooks(Protocol):
    """A robot that hands over its own :class:`IdentificationHooks` (the ITD II's
    ``Robot``: its closed forms)."""

    def identification_hooks(self) -> IdentificationHooks:
        """The robot's identification hooks."""


IdentifiableRobot = ClosedChain | HasIdentificationHooks
"""What the identification takes as its robot: a :class:`~itd_pin.model.chain.ClosedChain`
(its own hooks) or a robot with its own (:class:`HasIdentificationHooks`)."""


def _samples(tool, base):
    n = tool.pose.shape[0] if tool.batched else 1
    tools = [tool[k] for k in range(n)] if tool.batched else [tool]
    if base is None:
        return tools, [None] * n
    return tools, [base[k] for k in range(n)] if base.batched else [base]


def _no_options(options: dict) -> None:
    if options:
        raise InvalidInputError(
            "chain_options", f"a ClosedChain takes no options, got {sorted(options)}"
        )


def _chain_regressor(chain, friction, **options) -> ClosedChainRegressor:
    _no_options(options)
    return ClosedChainRegressor(chain.clm, chain.actuated_v, chain.root_v, friction)


def _chain_states(chain, tool, base, **options):
    _no_options(options)
    out = []
    for t, b in zip(*_samples(tool, base), strict=True):
        q, v, a = chain.tool_state(t, b if chain.root == "free" else None)
        out.append((q, v, a, closures.closure_jacobian(chain.clm, chain.data, q)))
    return tuple(np.array([o[i] for o in out]) for i in range(4))


_CHAIN_HOOKS = IdentificationHooks(_chain_regressor, _chain_states)


def identification_hooks(robot: IdentifiableRobot) -> IdentificationHooks:
    """The hooks of ``robot``: a :class:`~itd_pin.model.chain.ClosedChain`'s own (its
    actuated joints and root, its inverse kinematics), else what its
    ``identification_hooks()`` returns (the ITD II's ``Robot``: its closed forms).

    Raises:
        InvalidInputError: Neither a chain nor a robot with ``identification_hooks()``.
    """
    if isinstance(robot, ClosedChain):
        return _CHAIN_HOOKS
    provider = getattr(robot, "identification_hooks", None)
    hooks = provider() if callable(provider) else None
    if not isinstance(hooks, IdentificationHooks):
        raise InvalidInputError(
            "robot",
            f"no identification hooks for a {type(robot).__name__}: expected a ClosedChain or "
            "a robot whose identification_hooks() returns IdentificationHooks",
        )
    return hooks
