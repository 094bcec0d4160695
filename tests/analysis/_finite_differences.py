"""The finite-difference oracle of the plant's linearisation (shared by
``test_frequency.py``, the ITD II, and ``test_linearise_chain.py``, the example chains):
central differences of the plant's closed-loop accelerations about an equilibrium."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.analysis.linearise import configuration_for_actuators
from itd_pin.model import closures

EPS = 1e-6
"""[m or rad] the step of the actuator positions, the base pose and the force gain."""


def plant_differences(plant, q: np.ndarray, lin) -> dict[str, np.ndarray]:
    """The linearisation ``lin = linearise_plant(plant, q)``'s matrices by central
    differences of ``plant.acceleration`` (the actuated rows): ``stiffness``, ``damping``,
    ``force_gain`` and the tool's motion per actuator (``tool``: (6, n_a)), and for a
    hand-held root ``base_pose``, ``base_twist`` and ``base_acceleration``."""
    chain = plant.chain
    n_a, nv = chain.n_actuated, plant.model.nv
    f0 = lin.holding_force
    rows, root = chain.actuated_v, chain.root_v
    zero = pin.Motion.Zero()

    def acc(qq, vv=None, f=f0, a_base=zero):
        return plant.acceleration(qq, np.zeros(nv) if vv is None else vv, f, a_base)[rows]

    fixed = np.r_[root, rows]
    cols = {"stiffness": [], "damping": [], "force_gain": [], "tool": []}
    for i in range(n_a):
        step = np.zeros(n_a)
        step[i] = EPS
        qp = configuration_for_actuators(plant, q, lin.actuator_q + step)
        qm = configuration_for_actuators(plant, q, lin.actuator_q - step)
        cols["stiffness"].append((acc(qp) - acc(qm)) / (2 * EPS))
        tp, _ = plant.poses(qp)
        tm, _ = plant.poses(qm)
        cols["tool"].append(
            np.r_[tp[:3, 3] - tm[:3, 3], pin.log3(tp[:3, :3] @ tm[:3, :3].T)] / (2 * EPS)
        )
        v = np.zeros(nv)
        v[rows[i]] = 1e-7  # far below the friction's smoothing velocity (1 mm/s)
        v = closures.complete_velocity(plant.clm, plant.data, q, v, fixed_dofs=fixed)
        cols["damping"].append((acc(q, v) - acc(q, -v)) / 2e-7)
        df = 1e-3 * step / EPS
        cols["force_gain"].append((acc(q, f=f0 + df) - acc(q, f=f0 - df)) / 2e-3)
    if chain.root == "free":
        cols.update({"base_pose": [], "base_twist": [], "base_acceleration": []})
        for i in range(6):
            dq = np.zeros(nv)
            dq[root[i]] = EPS
            cols["base_pose"].append(
                (acc(pin.integrate(plant.model, q, dq)) - acc(pin.integrate(plant.model, q, -dq)))
                / (2 * EPS)
            )
            vb = np.zeros(nv)
            vb[root[i]] = 1e-3
            cols["base_twist"].append((acc(q, vb) - acc(q, -vb)) / 2e-3)
            ab = np.zeros(6)
            ab[i] = 1e-3
            cols["base_acceleration"].append(
                (acc(q, a_base=pin.Motion(ab)) - acc(q, a_base=pin.Motion(-ab))) / 2e-3
            )
    return {name: np.array(c).T for name, c in cols.items()}


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b|."""
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def check_plant_linearisation(plant, q: np.ndarray, lin, rtol: float = 1e-6) -> None:
    """Every matrix of ``lin`` equals its finite differences to ``rtol`` (the base twist,
    quadratic at rest, is zero in both)."""
    n_a = plant.chain.n_actuated
    differences = plant_differences(plant, q, lin)
    names = {"stiffness", "damping", "force_gain", "tool"}
    if plant.chain.root == "free":
        names |= {"base_pose", "base_twist", "base_acceleration"}
    assert set(differences) == names
    for name, fd in differences.items():
        analytic = getattr(lin, name)[:, :n_a] if name == "tool" else getattr(lin, name)
        if name == "base_twist":
            assert np.abs(analytic).max() < 1e-9 and np.abs(fd).max() < 1e-9
            continue
        assert relative_error(analytic, fd) < rtol, (name, relative_error(analytic, fd))
