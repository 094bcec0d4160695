"""A summary of a robot: structure, workspace check, static holding forces."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from itd_pin._provenance import versions
from itd_pin.chain_summary import chain_summary, format_chain_summary
from itd_pin.exceptions import InvalidInputError
from itd_pin.model import closures
from itd_pin.model.chain import ClosedChain
from itd_pin.robots.itd2.params import N_AXES
from itd_pin.robots.itd2.robot import Robot
from itd_pin.state import BodyState


def robot_summary(robot: Robot, n_interior: int = 1000, seed: int = 0) -> dict:
    """Machine-readable summary of ``robot`` (JSON-serialisable).

    Keys: ``structure`` (joints, nq, nv, closures, mobility), ``workspace``
    (the :class:`~itd_pin.robots.itd2.robot.WorkspaceReport` fields), ``home_forces``
    (actuator forces [N] and hand wrench holding the tool at home, base
    upright, at rest, for both strut models), ``versions``.
    """
    clm = robot.closed_loop("distributed")
    model = clm.model
    idx = robot.indices
    q_home = robot.configuration(robot.params.tool_home_in_base)
    jac = closures.closure_jacobian(clm, robot.data(), q_home)
    rank = int(np.linalg.matrix_rank(jac))
    joint_types = {}
    for j in model.joints[1:]:
        joint_types[j.shortname()] = joint_types.get(j.shortname(), 0) + 1
    ws = robot.check_workspace(n_interior, seed)
    home = {}
    rest_tool = BodyState.at_rest(robot.params.tool_home_in_base)
    rest_base = BodyState.at_rest(np.eye(4))
    for strut_model in ("lumped", "distributed"):
        f = robot.closed_loop_forces(rest_tool, rest_base, strut_model)
        home[strut_model] = {
            "actuator_N": f.actuator.tolist(),
            "hand_force_base_N": f.root_wrench[:3].tolist(),
            "hand_torque_base_Nm": f.root_wrench[3:].tolist(),
        }
    p = robot.params
    return {
        "structure": {
            "joints": [model.names[i] for i in range(1, model.njoints)],
            "joint_types": joint_types,
            "nq": model.nq,
            "nv": model.nv,
            "loop_closures": len(clm.loops),
            "closure_equations": clm.n_constraints,
            "closure_jacobian_rank": rank,
            "mobility": model.nv - rank,
            "actuated_v": idx.slider_v.tolist(),
            "moving_mass_kg": float(p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()),
            "total_mass_kg": float(
                p.base_mass + p.tool_mass + p.slider_masses.sum() + p.strut_masses.sum()
            ),
        },
        "workspace": {
            "n_poses": ws.n_poses,
            "n_corners": ws.n_corners,
            "seed": ws.seed,
            "reachable": ws.reachable,
            "q_min_m": ws.q_min.tolist(),
            "q_max_m": ws.q_max.tolist(),
            "stroke_min_m": p.stroke_min.tolist(),
            "stroke_max_m": p.stroke_max.tolist(),
            "stroke_margin_m": ws.stroke_margin,
            "min_strut_z_ratio": ws.min_strut_z_ratio,
            "max_condition": ws.max_condition,
            "condition_length_m": ws.condition_length,
            "max_universal_angle_rad": ws.max_universal_angle,
            "ok": ws.ok,
        },
        "home_forces": home,
        "versions": versions(),
    }


def format_summary(s: dict) -> str:
    """Human-readable text of :func:`robot_summary`."""
    st, ws, hf = s["structure"], s["workspace"], s["home_forces"]
    types = ", ".join(f"{n} x{c}" for c, n in sorted((c, n) for n, c in st["joint_types"].items()))
    lines = [
        "itd-pin: ITD II-like hand-held hexapod "
        "(default parameters are assumptions; docs/PARAMETERS.md)",
        "",
        "Structure",
        f"  joints (tree): {len(st['joints'])}  [{types}]",
        f"  nq = {st['nq']}, nv = {st['nv']}; {st['loop_closures']} spherical loop closures = "
        f"{st['closure_equations']} equations (rank {st['closure_jacobian_rank']})",
        f"  mobility nv - rank = {st['mobility']} (6 base in the hand + 6 tool relative to base)",
        f"  actuators: {N_AXES} prismatic sliders along base z; "
        f"moving mass {st['moving_mass_kg']:.3f} kg,"
        f" total {st['total_mass_kg']:.3f} kg",
        "",
        f"Workspace check ({ws['n_corners']} corners + {ws['n_poses'] - ws['n_corners']} seeded "
        f"interior poses, seed {ws['seed']}): {'OK' if ws['ok'] else 'FAILED'}",
        f"  all struts assemble: {ws['reachable']}",
        "  slider range [mm]: "
        + " ".join(
            f"[{a * 1e3:+.1f},{b * 1e3:+.1f}]"
            for a, b in zip(ws["q_min_m"], ws["q_max_m"], strict=True)
        ),
        f"  stroke [{ws['stroke_min_m'][0] * 1e3:+.0f}, {ws['stroke_max_m'][0] * 1e3:+.0f}] mm;"
        f" smallest margin {ws['stroke_margin_m'] * 1e3:.1f} mm",
        f"  worst Jacobian condition number {ws['max_condition']:.2f}"
        f" (angular columns / {ws['condition_length_m'] * 1e3:.0f} mm)",
        f"  smallest |r_st,z|/l {ws['min_strut_z_ratio']:.3f}; largest universal-joint angle "
        f"{np.degrees(ws['max_universal_angle_rad']):.1f} deg",
        "",
        "Actuator forces holding the tool at home (base upright, at rest, gravity -z)",
    ]
    for model_name, f in hf.items():
        lines.append(
            f"  {model_name:11s} F [N] = "
            + " ".join(f"{x:+.4f}" for x in f["actuator_N"])
            + f"   sum {sum(f['actuator_N']):.4f} N"
        )
    f = hf["distributed"]
    lines.append(
        "  hand force on the base [N] = "
        + " ".join(f"{x:+.4f}" for x in f["hand_force_base_N"])
        + "  (carries the total weight)"
    )
    v = s["versions"]
    lines += [
        "",
        f"itd-pin {v['itd_pin']}, pinocchio {v['pinocchio']}, numpy {v['numpy']}, "
        f"python {v['python']}",
    ]
    return "\n".join(lines)


@dataclass(frozen=True)
class Summary:
    """How a kind of robot is summarised (``itd-pin summary``).

    Attributes:
        build: ``build(system, samples, seed) -> dict``: the JSON summary (``samples``:
            the workspace sample's size).
        format: ``format(summary) -> str``: its text.
        samples: The default workspace sample.
    """

    build: Callable[[object, int, int], dict]
    format: Callable[[dict], str]
    samples: int


_SUMMARIES: dict[type, Summary] = {}


def register_summary(kind: type, summary: Summary) -> None:
    """Summarise robots of type ``kind`` (and its subclasses) with ``summary``.

    Raises:
        InvalidInputError: ``kind`` is not a type, or ``summary`` not a :class:`Summary`.
    """
    if not isinstance(kind, type):
        raise InvalidInputError("kind", f"expected a type, got {kind!r}")
    if not isinstance(summary, Summary):
        raise InvalidInputError("summary", f"expected a Summary, got {type(summary).__name__}")
    _SUMMARIES[kind] = summary


def summarise(system: object, samples: int | None = None, seed: int = 0) -> tuple[dict, str, bool]:
    """``(summary, text, ok)`` of ``system`` by the :class:`Summary` registered for its type
    (the nearest in its MRO); ``ok``: the workspace check passed (true when there is none).

    Raises:
        InvalidInputError: no summary is registered for the system's type.
    """
    for kind in type(system).__mro__:
        if kind in _SUMMARIES:
            entry = _SUMMARIES[kind]
            summary = entry.build(system, entry.samples if samples is None else samples, seed)
            return (
                summary,
                entry.format(summary),
                bool(summary.get("workspace", {}).get("ok", True)),
            )
    raise InvalidInputError("robot", f"no summary is registered for {type(system).__name__}")


register_summary(
    ClosedChain,
    Summary(lambda c, n, seed: chain_summary(c, n_samples=n, seed=seed), format_chain_summary, 200),
)
register_summary(
    Robot,
    Summary(lambda r, n, seed: robot_summary(r, n_interior=n, seed=seed), format_summary, 1000),
)

__all__ = ["Summary", "format_summary", "register_summary", "robot_summary", "summarise"]
