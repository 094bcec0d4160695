"""Actuator forces for a tool motion under a base motion: the closed form's and Pinocchio's
force functions (each feed-forward member of :mod:`~itd_pin.robots.itd2.feedforward` calls
its own)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.compiled import check_backend
from itd_pin.exceptions import InvalidInputError
from itd_pin.robots.itd2._fast import closed_form_force_parts
from itd_pin.robots.itd2._pinocchio_fast import FastClosedLoopID
from itd_pin.robots.itd2.dynamics import (
    FORCE_COMPONENTS,
    VELOCITY_COMPONENTS,
    actuator_forces_closed_form,
)
from itd_pin.robots.itd2.errors import SliderStrokeError
from itd_pin.robots.itd2.params import RobotParams
from itd_pin.state import BodyState, batch_pair

if TYPE_CHECKING:
    from itd_pin.robots.itd2.robot import Robot


@dataclass(frozen=True, eq=False)
class ActuatorForces:
    """Actuator forces and what else the model provides; (6,) or (N, 6) arrays.

    Attributes:
        model: Which model computed them (one of
            :data:`~itd_pin.robots.itd2.feedforward.FORCE_MODELS`).
        total: [N] force of each motor on its slider along base +z.
        components: ``{name: array like total}`` for the closed form (keys
            :data:`~itd_pin.robots.itd2.dynamics.FORCE_COMPONENTS`; the
            no-velocity variant keeps only the parts it uses); empty for Pinocchio.
        hand_wrench_base: (6,) or (N, 6): the wrench the hand applies to the
            base (force [N], torque about the base origin [N m]), base axes;
            ``None`` for the closed form.
        closure_forces: (18,) or (N, 18) [N]: force on strut i's end from the
            tool, world axes, strut by strut; ``None`` for the closed form.
    """

    model: str
    total: np.ndarray
    components: dict = field(default_factory=dict)
    hand_wrench_base: np.ndarray | None = None
    closure_forces: np.ndarray | None = None

    @classmethod
    def _pinocchio(cls, model: str, total, hand, closure) -> ActuatorForces:
        """Internal: the Pinocchio models' result, built without the frozen dataclass's
        ``__init__`` (its five ``object.__setattr__`` calls: a tenth of a public single call,
        issue 24); the same fields, ``components`` a new empty dict."""
        out = object.__new__(cls)
        out.__dict__.update(
            model=model, total=total, components={}, hand_wrench_base=hand, closure_forces=closure
        )
        return out

    def components_sum(self) -> np.ndarray:
        """Sum of the components (equals :attr:`total` for the closed form)."""
        if not self.components:
            raise InvalidInputError("components", f"model {self.model!r} has no components")
        return sum(self.components.values())


def check_stroke(params: RobotParams, q: np.ndarray, batched: bool, first: int = 0) -> None:
    """Raise :class:`~itd_pin.robots.itd2.errors.SliderStrokeError` when a slider position of
    ``q`` (N, 6) [m] is outside its stroke: the ITD II's one stroke check in Python (the
    compiled kernels make the same test). ``first``: the batch index of ``q``'s first row."""
    bad = (q < params.stroke_min[None]) | (q > params.stroke_max[None])
    if np.any(bad):
        n, i = np.argwhere(bad)[0]
        raise SliderStrokeError(
            int(i),
            float(q[n, i]),
            (float(params.stroke_min[i]), float(params.stroke_max[i])),
            int(n) + first if batched else None,
        )


_KEEP = {
    model: [
        k
        for k, name in enumerate(FORCE_COMPONENTS)
        if model == "closed_form" or name not in VELOCITY_COMPONENTS
    ]
    for model in ("closed_form", "closed_form_no_velocity_terms")
}
"""The force components each closed-form model keeps (indices into FORCE_COMPONENTS)."""


def closed_form_forces(
    robot: Robot,
    tool: BodyState,
    base: BodyState,
    model: str,
    check_limits: bool,
    backend: str = "compiled",
) -> ActuatorForces:
    """Closed-form forces (eqs. 18–19), optionally without the velocity terms.

    ``backend="compiled"`` runs the C++ kernel behind :mod:`itd_pin.robots.itd2._fast`;
    ``"python"`` the vectorised reference implementation (numpy). Both give the same
    numbers (to rounding; tested).
    """
    # one unbatched sample goes to the kernel as it is (no batch axis to add)
    tb, bb = (tool, base) if not (tool.batched or base.batched) else batch_pair(tool, base)
    keep = _KEEP[model]
    if check_backend(backend) == "compiled":
        stacked, _ = closed_form_force_parts(
            robot._kernel_constants(check_limits),
            tb.pose,
            tb.twist,
            tb.acceleration,
            bb.pose,
            bb.twist,
            bb.acceleration,
        )
    else:
        tb, bb = batch_pair(tool, base)
        kin = robot.slider_kinematics(tb, bb)
        if check_limits:
            check_stroke(robot.params, kin.q, tool.batched)
        parts = actuator_forces_closed_form(robot.params, kin, robot.gravity_world)
        stacked = np.stack([parts[name] for name in FORCE_COMPONENTS], axis=1)
        stacked = np.concatenate([stacked, stacked.sum(axis=1, keepdims=True)], axis=1)
    if not tool.batched:
        stacked = stacked[0]
    total = stacked[..., len(FORCE_COMPONENTS), :]  # the sum of every component
    if len(keep) < len(FORCE_COMPONENTS):
        total = total.copy()
        for k, _ in enumerate(FORCE_COMPONENTS):
            if k not in keep:
                total -= stacked[..., k, :]
    rows = stacked if stacked.ndim == 2 else np.moveaxis(stacked, 1, 0)  # component first
    parts = {FORCE_COMPONENTS[k]: rows[k] for k in keep}
    return ActuatorForces(model=model, total=total, components=parts)


_MODEL_NAMES = {"lumped": "pinocchio_lumped", "distributed": "pinocchio_distributed"}


def pinocchio_forces(
    robot: Robot,
    tool: BodyState,
    base: BodyState,
    strut_model: str,
    check_limits: bool,
    backend: str = "compiled",
) -> ActuatorForces:
    """Pinocchio closed-loop inverse dynamics (the lean path of
    :mod:`itd_pin.robots.itd2._pinocchio_fast`, checked against ``Robot.closed_loop_forces``).

    ``backend="compiled"``: state completion and solve for the whole batch in one
    call into :mod:`itd_pin._core`; ``"python"``: sample by sample in Python.
    """
    cache = robot.__dict__.setdefault("_fast_id", {})
    fast = cache.get(strut_model)
    if fast is None:
        fast = cache[strut_model] = FastClosedLoopID(robot, strut_model)
    if backend == "compiled" and tool.pose.ndim == 2 and base.pose.ndim == 2:
        # one sample: no batch to build (the public single call, issue 24)
        total, closure, hand = fast.forces_one(tool, base, check_limits)
        return ActuatorForces._pinocchio(_MODEL_NAMES[strut_model], total, hand, closure)
    model = f"pinocchio_{strut_model}"
    compiled = check_backend(backend) == "compiled"
    batched = tool.batched
    tb, bb = batch_pair(tool, base)
    n = tb.batch_size
    total, hand, closure = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 18))
    if compiled:
        total, closure, hand, _ = fast.forces_batch(tb, bb, check_limits)
        n = 0  # done
    for k in range(n):
        total[k], closure[k], hand[k], q = fast.forces(tb[k], bb[k])
        if check_limits:
            check_stroke(robot.params, q[robot.indices.slider_q][None], batched, first=k)
    if not batched:
        return ActuatorForces(model, total[0], {}, hand[0], closure[0])
    return ActuatorForces(model, total, {}, hand, closure)
