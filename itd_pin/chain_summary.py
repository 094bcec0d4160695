"""A summary of any :class:`~itd_pin.model.chain.ClosedChain`: structure, workspace, forces."""

from __future__ import annotations

import numpy as np

from itd_pin.exceptions import ConvergenceError, SingularityError
from itd_pin.model.chain import AXES, ClosedChain


def chain_summary(chain: ClosedChain, n_samples: int = 200, seed: int = 0) -> dict:
    """Machine-readable summary (JSON-serialisable).

    Keys: ``structure`` (joints, nq, nv, loops, closure rows and rank, mobility, actuated,
    passive and idle directions, joints without position limits),
    ``workspace`` (FK ∘ IK over ``n_samples`` seeded tool poses of ``chain.workspace``:
    largest error, actuator range, smallest passive singular value), ``home_forces``
    (actuator forces holding the reference assembly at rest; an under-actuated chain's in
    the least-squares sense, with their ``residual``), ``versions``.
    """
    from itd_pin._provenance import versions

    model = chain.model
    types: dict[str, int] = {}
    for j in model.joints[1:]:
        types[j.shortname()] = types.get(j.shortname(), 0) + 1
    rest = np.zeros(chain.nv)
    # an under-actuated chain: the least-squares forces (the passive directions fall)
    hold = chain.inverse_dynamics(
        chain.q_reference, rest, rest, least_squares=not chain.fully_actuated
    )
    out = {
        "source": chain.source,
        "structure": {
            "root": chain.root,
            "joints": [model.names[i] for i in range(1, model.njoints)],
            "joint_types": types,
            "nq": chain.nq,
            "nv": chain.nv,
            "loop_closures": len(chain.clm.loops),
            "closure_equations": chain.clm.n_constraints,
            "closure_jacobian_rank": chain.closure_rank,
            "mobility": chain.mobility,
            "actuated": list(chain.actuated),
            "passive_directions": chain.n_passive,
            "idle_directions": int(chain.idle_directions().shape[1]),
            "unlimited_joints": list(chain.clm.unlimited_joints),
            "tool": chain.tool,
            "task_axes": [AXES[i] for i in chain.task_axes],
            "total_mass_kg": float(sum(i.mass for i in model.inertias)),
        },
        "home_forces": {
            "actuator": hold.actuator.tolist(),
            "root_wrench": hold.root_wrench.tolist(),
            "residual": hold.residual,
        },
        "versions": versions(),
    }
    if chain.workspace is not None and chain.tool_frame is not None:
        out["workspace"] = _workspace(chain, n_samples, seed)
    return out


def _workspace(chain: ClosedChain, n: int, seed: int) -> dict:
    errors, actuators, sigma, failed = [], [], [], 0
    for target in chain.workspace.sample(n, seed):
        try:
            q_ik = chain.inverse_kinematics(target)
            q = chain.assemble(chain.actuator_positions(q_ik))
        except (ConvergenceError, SingularityError):
            failed += 1
            continue
        errors.append(float(np.abs(chain.task_error(q, target)).max()))
        actuators.append(chain.actuator_positions(q))
        sigma.append(chain.passive_conditioning(q))
    act = np.array(actuators) if actuators else np.full((1, chain.n_actuated), np.nan)
    return {
        "n_poses": n,
        "seed": seed,
        "unreached": failed,
        "max_fk_ik_error": max(errors) if errors else float("nan"),
        "actuator_min": act.min(axis=0).tolist(),
        "actuator_max": act.max(axis=0).tolist(),
        "min_passive_singular_value": min(sigma) if sigma else float("nan"),
        "half_range": chain.workspace.half_range.tolist(),
        "ok": failed == 0 and bool(errors) and max(errors) <= 1e-10,
    }


def format_chain_summary(s: dict) -> str:
    """Human-readable text of :func:`chain_summary`."""
    st = s["structure"]
    types = ", ".join(f"{n} x{c}" for c, n in sorted((c, n) for n, c in st["joint_types"].items()))
    lines = [
        f"itd-pin: closed chain from {s['source']} ({st['root']} root)",
        "",
        "Structure",
        f"  joints (tree): {len(st['joints'])}  [{types}]",
        f"  nq = {st['nq']}, nv = {st['nv']}; {st['loop_closures']} loop closures = "
        f"{st['closure_equations']} equations (rank {st['closure_jacobian_rank']})",
        f"  mobility = {st['mobility']} (root held); actuated: {', '.join(st['actuated'])}",
    ]
    if st["passive_directions"]:  # under-actuated (a fully actuated chain's text unchanged)
        lines.append(
            f"  under-actuated: {st['passive_directions']} passive directions, "
            f"{st['idle_directions']} of them idle (moving no centre of mass, no tool)"
        )
    if st["unlimited_joints"]:
        lines.append(f"  no position limit (no lower/upper): {', '.join(st['unlimited_joints'])}")
    lines += [
        f"  tool {st['tool']}, task axes {' '.join(st['task_axes'])}; "
        f"total mass {st['total_mass_kg']:.3f} kg",
    ]
    ws = s.get("workspace")
    if ws:
        lines += [
            "",
            f"Workspace check ({ws['n_poses']} seeded tool poses, seed {ws['seed']}): "
            f"{'OK' if ws['ok'] else 'FAILED'}",
            f"  unreached {ws['unreached']}; largest FK∘IK error {ws['max_fk_ik_error']:.2e}",
            "  actuator range: "
            + " ".join(
                f"[{a:+.4f},{b:+.4f}]"
                for a, b in zip(ws["actuator_min"], ws["actuator_max"], strict=True)
            ),
            f"  smallest passive singular value {ws['min_passive_singular_value']:.3e}",
        ]
    lines += [
        "",
        "Actuator forces holding the reference assembly at rest (gravity -z)",
        "  F = " + " ".join(f"{x:+.4f}" for x in s["home_forces"]["actuator"]),
    ]
    if st["passive_directions"]:
        lines.append(
            f"  (least squares: the passive directions are not held; residual "
            f"{s['home_forces']['residual']:.3g} N or N m)"
        )
    if st["root"] == "free":
        lines.append(
            "  hand wrench on the root = "
            + " ".join(f"{x:+.4f}" for x in s["home_forces"]["root_wrench"])
        )
    v = s["versions"]
    lines += ["", f"itd-pin {v['itd_pin']}, pinocchio {v['pinocchio']}, numpy {v['numpy']}"]
    return "\n".join(lines)


__all__ = ["chain_summary", "format_chain_summary"]
