"""What an example robot hands the model layer (:class:`ExampleSpec`): plain data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class ExampleSpec:
    """What :meth:`ClosedChain.example <itd_pin.model.chain.ClosedChain.example>` builds an
    example robot from: its URDF and the chain's facts (plain data: the description layer
    knows nothing of the model built from it).

    Attributes:
        urdf: The generated URDF text (with ``<loop>`` elements).
        actuated: Actuated joint names.
        root: ``"fixed"`` or ``"free"`` (hand-held).
        tool: The tool frame (link) targeted by inverse kinematics.
        home: (4, 4) the tool's home pose in the root (the workspace's centre).
        half_range: (6,) [m, m, m, rad, rad, rad] the workspace's half-widths.
        task_axes: The controlled tool components, or ``None`` (the chain's default).
    """

    urdf: str
    actuated: tuple[str, ...]
    root: str
    tool: str
    home: np.ndarray
    half_range: np.ndarray
    task_axes: tuple[str, ...] | None = None
