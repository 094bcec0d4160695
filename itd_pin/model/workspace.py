"""The box of tool poses a chain is checked and demonstrated in (:class:`Workspace`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin._validation import as_float_array, check_homogeneous
from itd_pin.exceptions import InvalidInputError


@dataclass(frozen=True)
class Workspace:
    """A box of tool poses about a home pose, for checks and examples.

    ``tool_in_root = home · (t, Rz(yaw) Ry(pitch) Rx(roll))`` with ``t`` added in
    root axes, each component within ``±half_range`` (see docs/CONVENTIONS.md).

    Attributes:
        home: (4, 4) ``tool_in_root`` at the centre.
        half_range: (6,) [m, m, m, rad, rad, rad] half-widths for x y z roll pitch yaw;
            zero for the components the chain cannot move.
    """

    home: np.ndarray
    half_range: np.ndarray

    def __post_init__(self) -> None:
        home = as_float_array(self.home, "home", (4, 4))
        check_homogeneous(home, "home")
        half = as_float_array(self.half_range, "half_range", (6,))
        if np.any(half < 0):
            raise InvalidInputError("half_range", f"half-widths must be >= 0, got {half}")
        object.__setattr__(self, "home", home)
        object.__setattr__(self, "half_range", half)

    def sample(self, n: int, seed: int = 0) -> np.ndarray:
        """(n, 4, 4) tool poses, uniform in the box, seeded."""
        unit = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(int(n), 6))
        out = np.empty((len(unit), 4, 4))
        for k, u in enumerate(unit * self.half_range):
            out[k] = np.eye(4)
            out[k, :3, :3] = self.home[:3, :3] @ pin.rpy.rpyToMatrix(u[3], u[4], u[5])
            out[k, :3, 3] = self.home[:3, 3] + u[:3]
        return out
