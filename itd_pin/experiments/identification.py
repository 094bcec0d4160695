"""The identification experiment on a simulated robot (``itd-pin identify --simulate``).

A "real" robot — the nominal parameters perturbed (masses and inertias,
seeded), actuator friction on, distributed struts — is clamped on a stand
(base at rest) and driven through an optimised excitation by the PD servo with
the *nominal* model's feed-forward, at the 1 kHz control rate (plant step =
sample). The recording holds what a real one would: encoder positions with
noise (:data:`NOISE`) and the motor forces (current × motor constant) with
noise. The identified model is validated on a different, held-out trajectory
(another seed of the designer), against the nominal model.

Its summary, figure and document block: :mod:`itd_pin.experiments.identification_doc`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.exceptions import InvalidInputError
from itd_pin.experiments.identification_doc import (
    DOC_MARKERS,
    RESULTS_COMMAND,
    plot,
    results_section,
    summary,
    updated_doc,
)
from itd_pin.numerics.formulations import DOCUMENTS_FORMULATION

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from itd_pin.identification.data import Recording
    from itd_pin.identification.identify import IdentifiedModel
    from itd_pin.model.chain import ClosedChain
    from itd_pin.motion import Motion
    from itd_pin.robots.itd2.params import RobotParams
    from itd_pin.robots.itd2.robot import Robot
    from itd_pin.simulation.friction import Friction
    from itd_pin.simulation.plant_config import PlantResult

__all__ = [
    "DESIGN",
    "DOC_MARKERS",
    "DURATION",
    "FRICTION",
    "NOISE",
    "RESULTS_COMMAND",
    "SAMPLE_TIME",
    "VALIDATION_DURATION",
    "fig4_feedforward",
    "heavier",
    "identify_csv",
    "plant_friction",
    "plot",
    "record",
    "results_section",
    "simulate_identification",
    "summary",
    "updated_doc",
]

NOISE = {"position_m": 1e-6, "force_N": 0.02}
"""Recording noise (white, σ): encoder 1 µm, motor force 0.02 N (current sensing). The paper
publishes noise only for the base's inertial sensor, which a base on a stand does not need."""

SAMPLE_TIME = 1e-3
FRICTION = {"viscous": 2.0, "coulomb": 0.2, "smoothing_velocity": 1e-3}
"""The plant's friction (the fidelity benchmark's realistic plant)."""


def heavier(params: RobotParams, factor: float) -> RobotParams:
    """A copy with every mass and rotational inertia scaled by ``factor``."""
    return replace(
        params,
        base_mass=params.base_mass * factor,
        tool_mass=params.tool_mass * factor,
        slider_masses=params.slider_masses * factor,
        strut_masses=params.strut_masses * factor,
        base_inertia=params.base_inertia * factor,
        tool_inertia=params.tool_inertia * factor,
        slider_inertias=params.slider_inertias * factor,
    )


def plant_friction(friction: dict | None = None) -> Friction:
    """The plant's ``Friction`` on all six sliders from ``friction`` (default :data:`FRICTION`)."""
    from itd_pin.simulation.friction import Friction

    f = FRICTION if friction is None else friction
    return Friction(
        viscous=np.full(6, f["viscous"]),
        coulomb=np.full(6, f["coulomb"]),
        smoothing_velocity=f["smoothing_velocity"],
    )


def record(
    robot: Robot,
    true_params: RobotParams,
    friction: Friction | None,
    tool_motion: Motion,
    duration: float,
    seed: int = 0,
    noise: dict | None = NOISE,
    exact: bool = False,
    strut_model: str = "distributed",
) -> tuple[Recording, PlantResult]:
    """Run the excitation on the true plant; return ``(Recording, PlantResult)``.

    Args:
        robot: the controller's (nominal) :class:`~itd_pin.Robot`.
        true_params: the plant's :class:`~itd_pin.robots.itd2.RobotParams`.
        friction: the plant's ``Friction`` or ``None``.
        tool_motion: desired tool motion (world; base at rest at the origin).
        duration: [s].
        noise: recording noise (``None``: noise-free).
        exact: also store the exact velocities and accelerations (noise-free checks).
        strut_model: the plant's strut model.
    """
    from itd_pin import motion
    from itd_pin.control.controller import Controller, ControllerConfig
    from itd_pin.identification.data import Recording
    from itd_pin.simulation.plant import Plant, PlantConfig
    from itd_pin.state import BodyState

    ctrl = Controller(robot, ControllerConfig(feedforward="closed_form"))
    n = round(duration / SAMPLE_TIME)
    times = np.arange(n + 1) * SAMPLE_TIME
    tool = BodyState.stack([tool_motion.state(float(t)) for t in times])
    rest = BodyState.stack([BodyState.at_rest(np.eye(4))] * times.size)
    plan = ctrl.plan(tool, rest)
    plant = Plant(
        robot,
        PlantConfig(
            chain_options={"strut_model": strut_model, "params": true_params},
            friction=friction,
            step=SAMPLE_TIME,
            formulation=DOCUMENTS_FORMULATION,
        ),
    )
    idx = plant.idx

    def forces(t, q, v):
        k = min(round(t / SAMPLE_TIME), n)
        return ctrl.pd(plan, k, q[idx.slider_q], v[idx.slider_v]) + plan.feedforward[k]

    q0, v0 = plant.initial_state(tool[0], rest[0])
    res = plant.simulate(motion.StaticPose(), forces, duration, q0, v0)
    pos, force = res.actuator_q.copy(), res.forces.copy()
    if noise:
        rng = np.random.default_rng(seed)
        pos += noise["position_m"] * rng.standard_normal(pos.shape)
        force += noise["force_N"] * rng.standard_normal(force.shape)
    vel = acc = None
    if exact:
        zero = __import__("pinocchio").Motion.Zero()
        vel = res.actuator_v
        acc = np.array([plant.acceleration(q, v, f, zero)[idx.slider_v]
                        for q, v, f in zip(res.q, res.v, res.forces, strict=True)])  # fmt: skip
    return Recording(res.time, pos, force, vel, acc, force_hold=not exact), res


DURATION = 20.0
"""[s] the excitation recording of ``itd-pin identify --simulate``."""
VALIDATION_DURATION = 5.0
"""[s] the held-out validation recording."""
DESIGN = {"base_frequency": 1.0, "harmonics": 5, "n_grid": 30}
"""Excitation: 1 Hz base frequency, 5 harmonics (up to 5 Hz, a quarter of the 20 Hz filter)."""


def _relative(estimate, truth, mask):
    if not mask.any():
        return None
    return float(np.max(np.abs(estimate[mask] - truth[mask]) / np.abs(truth[mask])))


def _identified(result, names) -> dict:
    """``{name: {"wls", "std", "consistent"}}`` of the estimated base parameters."""
    out = {}
    for k, name in enumerate(names):
        if result.estimated[k]:
            out[name] = {
                "wls": float(result.wls.values[k]),
                "std": float(result.wls.std[k]),
                "consistent": float(result.consistent.values[k]),
            }
    return out


def simulate_identification(
    perturb: float = 0.2,
    friction: bool = True,
    seed: int = 0,
    duration: float = DURATION,
    validation_duration: float = VALIDATION_DURATION,
    design_iterations: int = 5,
    perturb_mode: str = "uniform",
    fig4: bool = False,
    log: Callable[[str], object] = print,
) -> dict:
    """Record an excitation run on a perturbed plant, identify, validate on a held-out run.

    Args:
        perturb: masses and inertias of the plant scaled by ``1 + perturb U(-1, 1)``
            (:meth:`RobotParams.perturbed`, seeded by ``seed``).
        friction: the plant has actuator friction (:data:`FRICTION`).
        seed: seed of the perturbation, the excitation's start and the noise.
        duration, validation_duration: [s] of the two recordings.
        design_iterations: optimiser iterations of the excitation designer.
        perturb_mode: ``"uniform"`` (seeded ``1 + perturb U(-1, 1)`` per body) or ``"scale"``
            (every mass and inertia times ``1 + perturb``).
        fig4: also run the Fig. 4 case on that plant with the identified, the true-plant
            and the nominal feed-forward (:func:`fig4_feedforward`, key ``"fig4"``).

    Returns:
        The JSON-ready report (``identified``, ``truth``, ``mass_relative_error_max``,
        ``friction_relative_error_max``, ``validation_force_rms_N``,
        ``validation_force_rms_nominal_N``, ``condition_number``, ``seed``, ...) and, under
        ``"_series"``, the validation forces for :func:`plot`.
    """
    import time

    from itd_pin.identification.identify import base_regressor, identify

    t0 = time.perf_counter()
    robot, reg, q_home, base = _on_a_stand()
    true_params = _true_params(robot.params, perturb, perturb_mode, seed)
    plant_fr = plant_friction() if friction else None
    exc, held_out = _excitations(robot, reg, base, seed, design_iterations, duration, log)
    rec, _ = record(robot, true_params, plant_fr, exc.motion, duration, seed=seed)
    t1 = time.perf_counter()
    result = identify(rec, reg, q_home, base=base)
    t_identify = time.perf_counter() - t1
    truth = _true_base_parameters(base, true_params, plant_fr)
    nominal = base.project(reg.standard_parameters())
    log(
        f"identified in {t_identify:.2f} s; validating on a held-out {validation_duration:g} s run…"
    )
    val, _ = record(robot, true_params, plant_fr, held_out.motion, validation_duration,
                    seed=seed + 1)  # fmt: skip
    w, f, proc = base_regressor(val, reg, q_home, base)
    wls, consistent = (result.estimate(m).values for m in ("wls", "consistent"))
    forces = _forces(w, f, reg.n_actuated, wls=wls, consistent=consistent, nominal=nominal)
    report = {
        "seed": seed,
        "perturb": perturb,
        "perturb_mode": perturb_mode,
        "friction": FRICTION if friction else None,
        "noise": NOISE,
        "duration_s": duration,
        "validation_duration_s": validation_duration,
        "condition_number": result.condition_number,
        "excitation": _excitation_summary(exc),
        **_accuracy(result, base, reg, truth, nominal, friction, forces),
        "identify_time_s": t_identify,
        "wall_time_s": time.perf_counter() - t0,
        "_series": {
            "time": proc.time,
            "measured": forces["measured"],
            "identified": forces["wls"],
            "nominal": forces["nominal"],
        },
    }
    if fig4:
        log("Fig. 4 on that plant: identified, true-plant and nominal feed-forward…")
        report["fig4"] = fig4_feedforward(result, true_params, plant_fr)
    report["wall_time_s"] = time.perf_counter() - t0
    return report


def _excitations(robot, reg, base, seed: int, design_iterations: int, duration: float, log):
    """The optimised excitation (seed ``seed``) and the held-out one (``seed + 1``, not
    optimised), logged."""
    from itd_pin.robots.itd2.excitation import design_excitation

    log(f"base parameters: {base.n_base} of {reg.n_parameters} standard; designing the excitation…")
    exc = design_excitation(robot, reg, base, seed=seed, maxiter=design_iterations, **DESIGN)
    held_out = design_excitation(robot, reg, base, seed=seed + 1, maxiter=0, **DESIGN)
    log(
        f"excitation: condition number {exc.initial_condition_number:.3g} -> "
        f"{exc.condition_number:.3g}; recording {duration:g} s on the perturbed plant…"
    )
    return exc, held_out


def _true_base_parameters(base, true_params, friction) -> np.ndarray:
    """The base parameters of the plant (its standard parameters and ``friction``)."""
    from itd_pin import Robot
    from itd_pin.identification.regressor import ClosedChainRegressor

    truth_std = ClosedChainRegressor.for_robot(Robot(true_params)).standard_parameters(
        friction=friction
    )
    return base.project(truth_std)


def _true_params(params, perturb: float, perturb_mode: str, seed: int):
    """The "real" robot: ``params`` perturbed (see :func:`simulate_identification`).

    Raises:
        InvalidInputError: unknown ``perturb_mode``.
    """
    if perturb_mode == "uniform":
        return params.perturbed(mass_rel=perturb, inertia_rel=perturb, seed=seed)
    if perturb_mode == "scale":
        return heavier(params, 1.0 + perturb)
    raise InvalidInputError("perturb_mode", f"expected 'uniform' or 'scale', got {perturb_mode!r}")


def _excitation_summary(exc) -> dict:
    """The report's ``excitation`` entry: the designed trajectory's figures."""
    return {
        "base_frequency_hz": exc.base_frequency,
        "harmonics": DESIGN["harmonics"],
        "condition_number_start": exc.initial_condition_number,
        "condition_number_design": exc.condition_number,
        "peak_slider_speed_m_s": exc.peak_slider_speed,
        "peak_force_N": exc.peak_force,
    }


def _on_a_stand(chain: ClosedChain | None = None):
    """``(robot, regressor, q_home, base)``: the default robot (or ``chain``) on a stand,
    its regressor, its home configuration (a chain's reference assembly) and its
    structural base parameters there."""
    from itd_pin import Robot
    from itd_pin.identification.identify import structural_base_parameters
    from itd_pin.identification.regressor import ClosedChainRegressor

    robot = Robot.itd2() if chain is None else chain
    reg = ClosedChainRegressor.for_robot(robot)
    if chain is None:
        q_home = robot.configuration(robot.params.tool_home_in_base)
    else:
        q_home = chain.q_reference
    return robot, reg, q_home, structural_base_parameters(reg, q_home)


def _forces(w, f, n_a: int, **parameters) -> dict:
    """(n, n_a) [N] actuator forces: the ``measured`` ones (``f``) and, for each named base
    parameter vector, the ones it predicts (regressor ``w``)."""
    out = {"measured": f.reshape(-1, n_a)}
    out.update({name: (w @ values).reshape(-1, n_a) for name, values in parameters.items()})
    return out


def _rms(e) -> float:
    return float(np.sqrt(np.mean(e**2)))


def _accuracy(result, base, reg, truth, nominal, friction: bool, forces: dict) -> dict:
    """The report's parameter and validation errors (its keys in the report's order)."""
    names = base.base_names()
    masses = base.leads(".m")
    fric = base.independent >= reg.n_rigid
    measured = forces["measured"]
    return {
        "n_base_parameters": base.n_base,
        "n_estimated": int(result.estimated.sum()),
        "identified": _identified(result, names),
        "truth": {n: float(v) for n, v, e in zip(names, truth, result.estimated, strict=True) if e},
        "expressions": dict(zip(names, base.expressions(), strict=True)),
        "mass_relative_error_max": _relative(result.wls.values, truth, masses),
        "friction_relative_error_max": _relative(result.wls.values, truth, fric)
        if friction
        else None,
        "consistent": {
            "mass_relative_error_max": _relative(result.consistent.values, truth, masses),
            "friction_relative_error_max": (
                _relative(result.consistent.values, truth, fric) if friction else None
            ),
            "validation_force_rms_N": _rms(forces["consistent"] - measured),
        },
        "nominal_mass_relative_error_max": _relative(nominal, truth, masses),
        "validation_force_rms_N": _rms(forces["wls"] - measured),
        "validation_force_rms_nominal_N": _rms(forces["nominal"] - measured),
    }


def identify_csv(
    path: str | Path,
    motor_constant: float | None = None,
    held_forces: bool = False,
    chain: ClosedChain | None = None,
    log: Callable[[str], object] = print,
) -> dict:
    """Identify the default robot (or ``chain``), on a stand, from a recording CSV
    (:meth:`~itd_pin.identification.data.Recording.from_csv`); the JSON-ready report, with
    the recording's own measured and predicted forces under ``"_series"``.

    Args:
        path: The recording.
        motor_constant: [N/A] for current columns.
        held_forces: The forces are commands held over each sample.
        chain: The robot recorded (default: the ITD II), its root at rest at its
            reference assembly.
        log: Where the progress lines go.

    Raises:
        RecordingError: The recording is unusable, its base moves, or it has another axis
            count than the robot's actuators.
    """
    import time

    from itd_pin.exceptions import RecordingError
    from itd_pin.identification.data import Recording
    from itd_pin.identification.identify import base_regressor, identify

    t0 = time.perf_counter()
    rec = Recording.from_csv(path, motor_constant=motor_constant)
    if held_forces:
        rec = replace(rec, force_hold=True)
    log(f"read {path}: {rec.time.size} samples over {rec.duration:.3g} s, {rec.n_axes} axes")
    _, reg, q_home, base = _on_a_stand(chain)
    if rec.n_axes != reg.n_actuated:
        raise RecordingError(
            "path", "axes", f"{rec.n_axes} axes recorded (q0..), the robot has {reg.n_actuated} "
            "actuators: give the --robot it was recorded on"
        )  # fmt: skip
    log(f"base parameters: {base.n_base} of {reg.n_parameters} standard; identifying…")
    result = identify(rec, reg, q_home, base=base)
    log(f"identified in {time.perf_counter() - t0:.2f} s")
    w, f, proc = base_regressor(rec, reg, q_home, base)
    nominal = base.project(reg.standard_parameters())
    forces = _forces(w, f, reg.n_actuated, identified=result.wls.values, nominal=nominal)
    measured, ident, nom = forces["measured"], forces["identified"], forces["nominal"]
    names = base.base_names()
    return {
        "data": str(path),
        "condition_number": result.condition_number,
        "n_base_parameters": base.n_base,
        "n_estimated": int(result.estimated.sum()),
        "identified": _identified(result, names),
        "expressions": dict(zip(names, base.expressions(), strict=True)),
        # in-sample: the recording is both the fit and the check (there is no held-out run)
        "residual_force_rms_N": _rms(ident - measured),
        "residual_force_rms_nominal_N": _rms(nom - measured),
        "_series": {"time": proc.time, "measured": measured, "identified": ident, "nominal": nom},
    }


def fig4_feedforward(
    model: IdentifiedModel,
    true_params: RobotParams,
    friction: Friction | None,
    duration: float = 1.0,
    seed: int = 0,
) -> dict:
    """The Fig. 4 case (12 Hz, 1 mm base translation in x, tool held at home; Ω = 60 1/s,
    1 ms sample and sensor delay) on a plant with ``true_params`` and ``friction``
    (distributed struts), with four feed-forwards: the ``model`` (identified), the one that
    knows the true plant (its parameters and friction), the nominal model
    (``pinocchio_distributed``) and none (PD only).

    Returns:
        ``{"transfer_db": {name: dB}, "identified_minus_true_db", "nominal_minus_identified_db"}``.
    """
    import math

    from itd_pin import Robot, motion
    from itd_pin.control.controller import ControllerConfig
    from itd_pin.control.sensors import BaseSensor, Sensors
    from itd_pin.identification.identify import IdentifiedModel
    from itd_pin.robots.itd2.feedforward import Identified
    from itd_pin.simulation.loop import simulate
    from itd_pin.simulation.plant import PlantConfig

    robot = Robot.itd2()
    base = motion.sine("x", 1e-3, 12.0)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    plant = PlantConfig(
        friction=friction,
        chain_options={"params": true_params},
        step=5e-4,
        formulation=DOCUMENTS_FORMULATION,
    )
    configs = {
        "identified": ControllerConfig(feedforward=Identified(robot, model)),
        "true_plant": ControllerConfig(
            feedforward=Identified(robot, IdentifiedModel.from_robot(Robot(true_params), friction))
        ),
        "nominal": ControllerConfig(feedforward="pinocchio_distributed"),
        "pd_only": ControllerConfig(feedforward="none"),
    }
    out = {}
    for name, cfg in configs.items():
        res = simulate(robot, base, tool, cfg, Sensors(BaseSensor(delay=1e-3)), plant, duration,
                       seed=seed, progress=False)  # fmt: skip
        out[name] = 20.0 * math.log10(res.transfer_factor())
    return {
        "transfer_db": out,
        "identified_minus_true_db": out["identified"] - out["true_plant"],
        "nominal_minus_identified_db": out["nominal"] - out["identified"],
    }
