"""Rigid-body motion in the world: :class:`BodyState`.

Convention (``docs/CONVENTIONS.md``): ``pose`` maps body coordinates to world
coordinates (``body_in_world``, 4x4 homogeneous); ``twist`` = (linear velocity
of the body frame's *origin* [m/s], angular velocity [rad/s]) with both vectors
in world axes; ``acceleration`` is the plain time derivative of that twist
(``d/dt v_origin`` [m/s^2], ``d/dt omega`` [rad/s^2]), world axes. This is
Pinocchio's ``LOCAL_WORLD_ALIGNED`` velocity together with its *classical*
acceleration (``getFrameClassicalAcceleration``), not its spatial acceleration.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from itd_pin._validation import as_float_array, check_homogeneous
from itd_pin.exceptions import InvalidInputError


@dataclass(frozen=True, eq=False)
class BodyState:
    """Pose, twist and acceleration of a rigid body in the world, optionally batched.

    Attributes:
        pose: (4, 4) or (N, 4, 4) ``body_in_world`` homogeneous transform [m].
        twist: (6,) or (N, 6): linear velocity of the body origin [m/s] then
            angular velocity [rad/s], world axes.
        acceleration: (6,) or (N, 6): time derivative of ``twist``
            ([m/s^2], [rad/s^2]), world axes.
    """

    pose: np.ndarray
    twist: np.ndarray
    acceleration: np.ndarray

    def __post_init__(self) -> None:
        try:
            pose = np.array(self.pose, dtype=float)
            twist = np.array(self.twist, dtype=float)
            acc = np.array(self.acceleration, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError("pose/twist/acceleration", f"not numeric ({exc})") from None
        if pose.shape == (4, 4):
            tail = (6,)
        elif pose.ndim == 3 and pose.shape[1:] == (4, 4) and pose.shape[0] > 0:
            tail = (pose.shape[0], 6)
        else:
            raise InvalidInputError(
                "pose", f"expected shape (4, 4) or (N, 4, 4), got {np.shape(self.pose)}"
            )
        for name, arr in (("twist", twist), ("acceleration", acc)):
            if arr.shape != tail:
                raise InvalidInputError(
                    name,
                    f"expected shape {tail} to match pose {pose.shape}, got {arr.shape}",
                )
        if not (np.isfinite(pose).all() and np.isfinite(twist).all() and np.isfinite(acc).all()):
            for name, arr in (("pose", pose), ("twist", twist), ("acceleration", acc)):
                as_float_array(arr, name)  # raises with the offending index
        pose = check_homogeneous(pose, "pose")
        for name, arr in (("pose", pose), ("twist", twist), ("acceleration", acc)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def _unchecked(cls, pose: np.ndarray, twist: np.ndarray, acceleration: np.ndarray) -> BodyState:
        """Internal: wrap arrays that are valid by construction (skips validation)."""
        out = object.__new__(cls)
        for name, arr in (("pose", pose), ("twist", twist), ("acceleration", acceleration)):
            arr.setflags(write=False)
            object.__setattr__(out, name, arr)
        return out

    @classmethod
    def at_rest(cls, pose: ArrayLike) -> BodyState:
        """A body at ``pose`` (4x4 or (N,4,4)) with zero twist and acceleration."""
        pose = np.asarray(pose, dtype=float)
        tail = (6,) if pose.ndim == 2 else (pose.shape[0], 6)
        return cls(pose, np.zeros(tail), np.zeros(tail))

    @property
    def batched(self) -> bool:
        """Whether the state carries a leading batch axis."""
        return self.pose.ndim == 3

    @property
    def batch_size(self) -> int:
        """Number of samples (1 for an unbatched state)."""
        return self.pose.shape[0] if self.batched else 1

    def as_batch(self) -> BodyState:
        """The same state with a leading batch axis (a no-op when already batched)."""
        if self.batched:
            return self
        out = object.__new__(BodyState)  # already validated: skip __post_init__
        for name in ("pose", "twist", "acceleration"):
            object.__setattr__(out, name, getattr(self, name)[None])
        return out

    def __getitem__(self, index) -> BodyState:
        """Sample(s) of a batched state."""
        if not self.batched:
            raise InvalidInputError("index", "an unbatched BodyState cannot be indexed")
        out = object.__new__(BodyState)  # slices of validated arrays: skip __post_init__
        for name in ("pose", "twist", "acceleration"):
            object.__setattr__(out, name, getattr(self, name)[index])
        return out

    def __len__(self) -> int:
        return self.batch_size

    @classmethod
    def stack(cls, states: Iterable[BodyState]) -> BodyState:
        """One batched state from a sequence of unbatched ones."""
        states = list(states)
        if not states or any(not isinstance(s, BodyState) or s.batched for s in states):
            raise InvalidInputError(
                "states", "expected a non-empty sequence of unbatched BodyStates"
            )
        return cls(
            np.array([s.pose for s in states]),
            np.array([s.twist for s in states]),
            np.array([s.acceleration for s in states]),
        )


def batch_pair(tool: BodyState, base: BodyState) -> tuple[BodyState, BodyState]:
    """Both states with a batch axis; refuses different batch sizes.

    Raises:
        InvalidInputError: not BodyStates, or batch sizes differ (the message gives the shapes).
    """
    if not isinstance(tool, BodyState) or not isinstance(base, BodyState):
        raise InvalidInputError("tool/base", "expected BodyState objects")
    tb, bb = tool.as_batch(), base.as_batch()
    if tb.batch_size != bb.batch_size:
        raise InvalidInputError(
            "tool/base",
            f"batch sizes differ: tool has {tb.batch_size} samples (pose {tool.pose.shape}), "
            f"base has {bb.batch_size} (pose {base.pose.shape})",
        )
    return tb, bb


def local_motion(state: BodyState) -> tuple[pin.Motion, pin.Motion]:
    """Body twist (local frame) and spatial body acceleration of a world-convention state.

    Pinocchio's free-flyer velocity is the body twist in the body's own frame and its
    acceleration the spatial one; :class:`BodyState` carries world-axes twists and
    classical accelerations (docs/CONVENTIONS.md). Unbatched states only: the batch of one
    of :func:`root_coordinates`, the one conversion.
    """
    _, twist, acc = root_coordinates(state.as_batch())
    return pin.Motion(twist[0]), pin.Motion(acc[0])


def root_coordinates_of(state: BodyState) -> tuple[np.ndarray, np.ndarray, pin.Motion]:
    """One state's XYZQUAT (7,), body twist (6,) and spatial acceleration (``pin.Motion``,
    local frame): the batch of one of :func:`root_coordinates`."""
    xyzquat, twist, acc = root_coordinates(state.as_batch())
    return xyzquat[0], twist[0], pin.Motion(acc[0])


def root_coordinates(states: BodyState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hand's motion in the free-flyer root's coordinates (Pinocchio's conventions): a
    batch's XYZQUAT (k, 7), body twists and spatial accelerations (k, 6), local frame.

    The one conversion from the world convention (world-axes twist, classical acceleration;
    docs/CONVENTIONS.md) in Python: a single state is its batch of one (:func:`local_motion`,
    :func:`root_coordinates_of`), so both round alike; ``src/itd2/itd_state.cpp`` has the
    compiled kernels' own. ``tests/test_state.py`` holds it to ``pin.SE3`` state by state.
    """
    rot_t = np.swapaxes(states.pose[:, :3, :3], 1, 2)
    lin = np.einsum("kij,kj->ki", rot_t, states.twist[:, :3])
    ang = np.einsum("kij,kj->ki", rot_t, states.twist[:, 3:])
    acc_lin = np.einsum("kij,kj->ki", rot_t, states.acceleration[:, :3])
    acc_ang = np.einsum("kij,kj->ki", rot_t, states.acceleration[:, 3:])
    # spatial = classical - omega x v (body frame)
    acc_lin = acc_lin - np.cross(ang, lin)
    return xyzquat_batch(states.pose), np.c_[lin, ang], np.c_[acc_lin, acc_ang]


def xyzquat_batch(poses: np.ndarray) -> np.ndarray:
    """(k, 7) ``pin.SE3ToXYZQUAT`` of (k, 4, 4) poses, bit for bit, in one vectorised pass.

    Pinocchio converts one pose per call (about 1.5 µs from Python); this is its
    rotation-to-quaternion conversion (Eigen's: trace ``m00 + (m11 + m22)``, the
    ``trace > 0`` branch) over the batch, with the rare other rotations (angle beyond
    about 2π/3) left to Pinocchio itself. ``tests/test_state.py`` holds it to
    ``pin.SE3ToXYZQUAT``.
    """
    poses = np.asarray(poses, dtype=float)
    rot = poses[:, :3, :3]
    out = np.empty((poses.shape[0], 7))
    out[:, :3] = poses[:, :3, 3]
    trace = rot[:, 0, 0] + (rot[:, 1, 1] + rot[:, 2, 2])
    pos = trace > 0
    r = rot[pos]
    t = np.sqrt(trace[pos] + 1.0)
    quat = np.empty((r.shape[0], 4))
    quat[:, 3] = 0.5 * t
    t = 0.5 / t
    quat[:, 0] = (r[:, 2, 1] - r[:, 1, 2]) * t
    quat[:, 1] = (r[:, 0, 2] - r[:, 2, 0]) * t
    quat[:, 2] = (r[:, 1, 0] - r[:, 0, 1]) * t
    out[pos, 3:] = quat
    for k in np.flatnonzero(~pos):
        out[k] = pin.SE3ToXYZQUAT(pin.SE3(poses[k]))
    return out
