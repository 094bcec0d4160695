"""Robot parameters: the ITD II mechanism as data, in SI units.

The geometry follows the paper's description (Wagner et al., ICINCO 2007, §2
and §3.1): six sliders move along the base z-axis on guide lines with fixed
base (x, y); constant-length struts connect each slider joint to a tool joint
on the tool platform. No figures were ever published, so the default set
:meth:`RobotParams.itd2` is an assumption, documented in ``docs/PARAMETERS.md``.

Frames (see ``docs/CONVENTIONS.md``): ``{B}`` base frame at the base's centre
of gravity; ``{T}`` tool frame at the tool platform's centre of gravity.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from itd_pin._validation import finite_real
from itd_pin.description.urdf_writer import box_inertia, cylinder_inertia
from itd_pin.exceptions import InvalidParameterError
from itd_pin.robots.itd2._param_checks import check_params, frozen_array, real_number

N_AXES = 6
"""Number of actuators (sliders) and struts of the hexapod."""

SLIDER_BOX = (0.012, 0.012, 0.040)
"""[m] the slider's inertia model (solid box), kept when its mass changes
(:meth:`RobotParams.with_slider_mass`)."""


@dataclass(frozen=True, eq=False)
class RobotParams:
    """Geometry, masses and limits of a hexapod with base-fixed linear actuators.

    All arrays are read-only copies; use :func:`dataclasses.replace` to derive a
    modified (e.g. perturbed) copy, which is validated again.

    Index ``i`` (0..5) is actuator ``i`` = slider ``i`` = strut ``i``.

    Attributes:
        slider_guides_xy: (6, 2) [m] x, y of each slider guide line in ``{B}``;
            sliders move along the base z-axis.
        slider_home_z: (6,) [m] z of each slider joint in ``{B}`` when the
            actuator position is ``q_i = 0`` (the paper's ``r_s0,i,z``).
        tool_joints: (6, 3) [m] tool joint centres in ``{T}`` (``ᵀr_t,i``).
        strut_lengths: (6,) [m] distance between a strut's two joint centres.
        assembly_mode: (6,) sign (+1 or -1) of ``r_st,i,z`` = slider joint z
            minus tool joint z, eq. (3): -1 puts the slider behind the tool
            joint (lower base z).
        tool_home_in_base: (4, 4) pose of ``{T}`` in ``{B}`` at home; the
            workspace is centred on it.
        base_mass: [kg] housing, stators, handles (everything rigid with ``{B}``).
        base_com: (3,) [m] base centre of mass in ``{B}`` (zero: ``{B}`` is at
            the centre of gravity, as in the paper).
        base_inertia: (3, 3) [kg m^2] about the base centre of mass, ``{B}`` axes.
        tool_mass: [kg] tool platform with its drill.
        tool_com: (3,) [m] tool centre of mass in ``{T}`` (zero in the paper).
        tool_inertia: (3, 3) [kg m^2] about the tool centre of mass, ``{T}`` axes.
        slider_masses: (6,) [kg] moving part of each linear motor (eq. 19's m_i).
        slider_com_offsets: (6, 3) [m] slider centre of mass relative to its
            slider joint, base axes (eq. 17's ``r_scg,i``).
        slider_inertias: (6, 3, 3) [kg m^2] about each slider's centre of mass.
        strut_masses: (6,) [kg] each strut, joint halves included.
        strut_radii: (6,) [m] radius of the uniform rod used for the
            distributed strut inertia (and for the visuals).
        stroke_min: (6,) [m] lower limit of ``q_i`` (relative to home).
        stroke_max: (6,) [m] upper limit of ``q_i``.
        workspace_translation: (3,) [m] half-range of the tool position about
            home, per base axis (the paper: ±20 mm).
        workspace_rotation: (3,) [rad] half-range of the fixed zyx Euler
            angles (roll about x, pitch about y, yaw about z) of the tool
            relative to its home orientation (the paper: ±2°).
        drill_length: [m] distance from ``{T}`` to the drill tip along tool +z.
        housing_radius: [m] outer radius of the housing (visual only).
        actuator_force_limit: [N] peak force of each linear motor (URDF ``effort``).
        slider_velocity_limit: [m/s] peak slider speed (URDF ``velocity``).
    """

    slider_guides_xy: np.ndarray
    slider_home_z: np.ndarray
    tool_joints: np.ndarray
    strut_lengths: np.ndarray
    assembly_mode: np.ndarray
    tool_home_in_base: np.ndarray
    base_mass: float
    base_com: np.ndarray
    base_inertia: np.ndarray
    tool_mass: float
    tool_com: np.ndarray
    tool_inertia: np.ndarray
    slider_masses: np.ndarray
    slider_com_offsets: np.ndarray
    slider_inertias: np.ndarray
    strut_masses: np.ndarray
    strut_radii: np.ndarray
    stroke_min: np.ndarray
    stroke_max: np.ndarray
    workspace_translation: np.ndarray = field(default_factory=lambda: np.full(3, 0.020))
    workspace_rotation: np.ndarray = field(default_factory=lambda: np.full(3, np.deg2rad(2.0)))
    drill_length: float = 0.08
    housing_radius: float = 0.045
    actuator_force_limit: float = 40.0
    slider_velocity_limit: float = 1.0

    def __post_init__(self) -> None:
        shapes = {
            "slider_guides_xy": (N_AXES, 2),
            "slider_home_z": (N_AXES,),
            "tool_joints": (N_AXES, 3),
            "strut_lengths": (N_AXES,),
            "assembly_mode": (N_AXES,),
            "tool_home_in_base": (4, 4),
            "base_com": (3,),
            "base_inertia": (3, 3),
            "tool_com": (3,),
            "tool_inertia": (3, 3),
            "slider_masses": (N_AXES,),
            "slider_com_offsets": (N_AXES, 3),
            "slider_inertias": (N_AXES, 3, 3),
            "strut_masses": (N_AXES,),
            "strut_radii": (N_AXES,),
            "stroke_min": (N_AXES,),
            "stroke_max": (N_AXES,),
            "workspace_translation": (3,),
            "workspace_rotation": (3,),
        }
        for name, shape in shapes.items():
            object.__setattr__(self, name, frozen_array(getattr(self, name), shape, name))
        for name in (
            "base_mass",
            "tool_mass",
            "drill_length",
            "housing_radius",
            "actuator_force_limit",
            "slider_velocity_limit",
        ):
            object.__setattr__(self, name, real_number(getattr(self, name), name))
        check_params(self)

    # --------------------------------------------------------------- equality
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RobotParams):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)
        )

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------ properties
    @property
    def slider_home_in_base(self) -> np.ndarray:
        """(6, 3) [m] slider joint centres in ``{B}`` at ``q = 0`` (``r_s0,i``)."""
        return np.column_stack([self.slider_guides_xy, self.slider_home_z])

    @property
    def stroke(self) -> np.ndarray:
        """(6, 2) [m] ``(stroke_min, stroke_max)`` per slider."""
        return np.column_stack([self.stroke_min, self.stroke_max])

    # ------------------------------------------------------------ variations
    def perturbed(
        self,
        *,
        mass_rel: float = 0.0,
        inertia_rel: float = 0.0,
        com_abs: float = 0.0,
        geometry_abs: float = 0.0,
        seed: int = 0,
    ) -> RobotParams:
        """A copy with seeded, uniformly distributed parameter errors (a "real" robot).

        Args:
            mass_rel: every mass scaled by ``1 + mass_rel * U(-1, 1)``.
            inertia_rel: every rotational inertia scaled by ``1 + inertia_rel * U(-1, 1)``
                (a scalar per body, so it stays physical).
            com_abs: [m] every centre-of-mass offset shifted by ``com_abs * U(-1, 1)`` per axis.
            geometry_abs: [m] slider guide x, y, tool joint positions and strut lengths
                shifted by ``geometry_abs * U(-1, 1)``; the slider home z is then
                recomputed so that ``q = 0`` still puts the tool at home (the
                actuators' zero is calibrated on the real robot).
            seed: seed of the generator; the same seed gives the same copy.

        Raises:
            InvalidParameterError: the perturbed robot is invalid (e.g. a mass <= 0).
        """
        for name, value in (
            ("mass_rel", mass_rel),
            ("inertia_rel", inertia_rel),
            ("com_abs", com_abs),
            ("geometry_abs", geometry_abs),
        ):
            if finite_real(value) is None or value < 0:
                raise InvalidParameterError(name, f"must be a finite number >= 0, got {value}")
        rng = np.random.default_rng(seed)

        def scale(rel, shape=()):
            return 1.0 + rel * rng.uniform(-1.0, 1.0, shape)

        guides = self.slider_guides_xy + geometry_abs * rng.uniform(-1, 1, (N_AXES, 2))
        tool_joints = self.tool_joints + geometry_abs * rng.uniform(-1, 1, (N_AXES, 3))
        lengths = self.strut_lengths + geometry_abs * rng.uniform(-1, 1, N_AXES)
        home = self.tool_home_in_base
        joints_home = home[:3, 3] + tool_joints @ home[:3, :3].T
        rz2 = lengths**2 - np.sum((guides - joints_home[:, :2]) ** 2, axis=1)
        if np.any(rz2 <= 0):
            raise InvalidParameterError(
                "geometry_abs", f"{geometry_abs} m breaks the assembly at home; use a smaller value"
            )
        slider_home_z = joints_home[:, 2] + self.assembly_mode * np.sqrt(rz2)  # eqs. (3)-(4)
        return dataclasses.replace(
            self,
            slider_guides_xy=guides,
            tool_joints=tool_joints,
            strut_lengths=lengths,
            slider_home_z=slider_home_z,
            base_mass=self.base_mass * scale(mass_rel),
            tool_mass=self.tool_mass * scale(mass_rel),
            slider_masses=self.slider_masses * scale(mass_rel, N_AXES),
            strut_masses=self.strut_masses * scale(mass_rel, N_AXES),
            base_inertia=self.base_inertia * scale(inertia_rel),
            tool_inertia=self.tool_inertia * scale(inertia_rel),
            slider_inertias=self.slider_inertias * scale(inertia_rel, (N_AXES, 1, 1)),
            base_com=self.base_com + com_abs * rng.uniform(-1, 1, 3),
            tool_com=self.tool_com + com_abs * rng.uniform(-1, 1, 3),
            slider_com_offsets=self.slider_com_offsets + com_abs * rng.uniform(-1, 1, (N_AXES, 3)),
        )

    def with_slider_mass(self, mass: float) -> RobotParams:
        """These parameters with every slider's mass [kg] (and its box inertia,
        :data:`SLIDER_BOX`) replaced: the one calibrated number
        (:mod:`itd_pin.experiments.calibration`)."""
        return dataclasses.replace(
            self,
            slider_masses=np.full(N_AXES, float(mass)),
            slider_inertias=np.tile(box_inertia(float(mass), SLIDER_BOX), (N_AXES, 1, 1)),
        )

    # ----------------------------------------------------------- constructors
    @classmethod
    def from_layout(
        cls,
        *,
        slider_radius: float,
        slider_angles: np.ndarray,
        tool_joint_radius: float,
        tool_joint_angles: np.ndarray,
        strut_length: float,
        tool_home_z: float,
        assembly_mode: float = -1.0,
        **masses_and_limits: float | np.ndarray,
    ) -> RobotParams:
        """Build parameters from a circular layout; slider home z closes the struts.

        Args:
            slider_radius: [m] radius of the circle of slider guide lines in ``{B}``.
            slider_angles: (6,) [rad] polar angle of each guide line.
            tool_joint_radius: [m] radius of the circle of tool joints in ``{T}``.
            tool_joint_angles: (6,) [rad] polar angle of each tool joint.
            strut_length: [m] common strut length.
            tool_home_z: [m] z of ``{T}`` in ``{B}`` at home (identity rotation).
            assembly_mode: sign of ``r_st,z`` for every strut (see class doc).
            **masses_and_limits: the remaining :class:`RobotParams` fields.

        Raises:
            InvalidParameterError: the struts cannot assemble at home.
        """
        sa = np.asarray(slider_angles, dtype=float)
        ta = np.asarray(tool_joint_angles, dtype=float)
        for name, arr in (("slider_angles", sa), ("tool_joint_angles", ta)):
            if arr.shape != (N_AXES,) or not np.all(np.isfinite(arr)):
                raise InvalidParameterError(
                    name, f"expected {N_AXES} finite angles [rad], got shape {arr.shape}"
                )
        guides = slider_radius * np.column_stack([np.cos(sa), np.sin(sa)])
        tool_joints = tool_joint_radius * np.column_stack([np.cos(ta), np.sin(ta), np.zeros(6)])
        lengths = np.full(N_AXES, float(strut_length))
        d2 = np.sum((guides - tool_joints[:, :2]) ** 2, axis=1)
        if np.any(d2 >= lengths**2):
            i = int(np.argmax(d2 >= lengths**2))
            raise InvalidParameterError(
                "strut_length",
                f"strut {i} cannot reach: horizontal distance {np.sqrt(d2[i]):.6g} m "
                f">= length {strut_length:.6g} m",
            )
        home = np.eye(4)
        home[2, 3] = tool_home_z
        mode = np.full(N_AXES, float(assembly_mode))
        slider_home_z = tool_home_z + mode * np.sqrt(lengths**2 - d2)  # eqs. (3)-(4)
        return cls(
            slider_guides_xy=guides,
            slider_home_z=slider_home_z,
            tool_joints=tool_joints,
            strut_lengths=lengths,
            assembly_mode=mode,
            tool_home_in_base=home,
            **masses_and_limits,
        )

    @classmethod
    def itd2(cls) -> RobotParams:
        """The default "ITD II-like" parameter set (every value an assumption).

        A Hexaglide/Linapod-style layout: six guide lines parallel to the base
        z-axis in pairs at 90°, 210°, 330° ± 10° on a 35 mm radius; tool joints
        in pairs at 90°, 210°, 330° ± 50° on a 25 mm radius, so each strut
        crosses to the neighbouring pair and the six strut lines are well
        conditioned; 60 mm struts; the sliders sit behind the tool joints
        (assembly mode -1). Masses: see ``docs/PARAMETERS.md`` for the
        reasoning behind each value.
        """
        beta = np.deg2rad(10.0)
        gamma = np.deg2rad(50.0)
        centres = np.deg2rad([90.0, 90.0, 210.0, 210.0, 330.0, 330.0])
        signs = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0])
        # calibrated once against the paper's Fig. 4 PD-only transfer factor (0.3):
        # `itd-pin calibrate` gives 0.253 kg, rounded here (docs/PARAMETERS.md)
        slider_mass = 0.250
        slider_size = SLIDER_BOX
        strut_mass = 0.008
        tool_mass = 0.200
        base_mass = 1.200
        return cls.from_layout(
            slider_radius=0.035,
            slider_angles=centres + signs * beta,
            tool_joint_radius=0.025,
            tool_joint_angles=centres + signs * gamma,
            strut_length=0.060,
            tool_home_z=0.100,
            assembly_mode=-1.0,
            base_mass=base_mass,
            base_com=np.zeros(3),
            base_inertia=cylinder_inertia(base_mass, 0.040, 0.200),
            tool_mass=tool_mass,
            tool_com=np.zeros(3),
            tool_inertia=cylinder_inertia(tool_mass, 0.022, 0.060),
            slider_masses=np.full(N_AXES, slider_mass),
            slider_com_offsets=np.tile([0.0, 0.0, -0.010], (N_AXES, 1)),
            slider_inertias=np.tile(box_inertia(slider_mass, slider_size), (N_AXES, 1, 1)),
            strut_masses=np.full(N_AXES, strut_mass),
            strut_radii=np.full(N_AXES, 0.002),
            stroke_min=np.full(N_AXES, -0.040),
            stroke_max=np.full(N_AXES, 0.060),
        )
