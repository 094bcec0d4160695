"""Where the ITD II's joints and frames live in its Pinocchio model (:class:`RobotIndices`),
read once from the generated URDF's names (:mod:`itd_pin.robots.itd2.urdf`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin.model.loader import ClosedLoopModel
from itd_pin.robots.itd2 import urdf as urdf_gen
from itd_pin.robots.itd2.params import N_AXES


@dataclass(frozen=True)
class RobotIndices:
    """Where things live in the Pinocchio model (identical for both strut models).

    Attributes:
        base_q, base_v: slices of the base free-flyer (root) in q (7) and v (6).
        tool_q, tool_v: slices of the tool free-flyer (tool pose relative to the base).
        slider_q, slider_v: (6,) indices of the prismatic joints; entry i is actuator i.
        strut_q, strut_v: (6, 2) indices of each strut's universal joint.
        tool_frame, base_frame, drill_tip_frame: frame ids.
        tool_joint_frames, strut_end_frames, slider_frames: six frame ids each.
        universal_rotations: (6, 3, 3) orientation of each universal joint in
            its slider frame (columns: first axis, second axis, home strut direction).
    """

    base_q: slice
    base_v: slice
    tool_q: slice
    tool_v: slice
    slider_q: np.ndarray
    slider_v: np.ndarray
    strut_q: np.ndarray
    strut_v: np.ndarray
    tool_frame: int
    base_frame: int
    drill_tip_frame: int
    tool_joint_frames: tuple[int, ...]
    strut_end_frames: tuple[int, ...]
    slider_frames: tuple[int, ...]
    universal_rotations: np.ndarray

    @property
    def known_v(self) -> np.ndarray:
        """v indices of the base and the tool (the coordinates a motion prescribes)."""
        return np.r_[
            np.arange(self.base_v.start, self.base_v.stop),
            np.arange(self.tool_v.start, self.tool_v.stop),
        ]


def robot_indices(clm: ClosedLoopModel) -> RobotIndices:
    """The index maps of ``clm``, a model of
    :func:`~itd_pin.robots.itd2.urdf.generate_urdf` (the same for either strut model)."""
    model = clm.model
    root = model.joints[clm.joint_id("root_joint")]
    tool = model.joints[clm.joint_id(urdf_gen.TOOL_JOINT)]
    sliders = [model.joints[clm.joint_id(urdf_gen.slider_joint_name(i))] for i in range(N_AXES)]
    struts = [
        [model.joints[clm.joint_id(n)] for n in urdf_gen.universal_joint_names(i)]
        for i in range(N_AXES)
    ]
    rotations = np.array(
        [
            model.jointPlacements[clm.joint_id(urdf_gen.universal_joint_names(i)[0])].rotation
            for i in range(N_AXES)
        ]
    )
    return RobotIndices(
        base_q=slice(root.idx_q, root.idx_q + 7),
        base_v=slice(root.idx_v, root.idx_v + 6),
        tool_q=slice(tool.idx_q, tool.idx_q + 7),
        tool_v=slice(tool.idx_v, tool.idx_v + 6),
        slider_q=np.array([j.idx_q for j in sliders]),
        slider_v=np.array([j.idx_v for j in sliders]),
        strut_q=np.array([[j.idx_q for j in pair] for pair in struts]),
        strut_v=np.array([[j.idx_v for j in pair] for pair in struts]),
        tool_frame=clm.frame_id(urdf_gen.TOOL_LINK),
        base_frame=clm.frame_id(urdf_gen.BASE_LINK),
        drill_tip_frame=clm.frame_id(urdf_gen.DRILL_TIP_LINK),
        tool_joint_frames=tuple(
            clm.frame_id(urdf_gen.tool_joint_link_name(i)) for i in range(N_AXES)
        ),
        strut_end_frames=tuple(
            clm.frame_id(urdf_gen.strut_end_link_name(i)) for i in range(N_AXES)
        ),
        slider_frames=tuple(clm.frame_id(urdf_gen.slider_link_name(i)) for i in range(N_AXES)),
        universal_rotations=rotations,
    )
