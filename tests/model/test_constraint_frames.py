"""The dynamics' closures in world-aligned rows: the same accelerations as the loader's local rows.

``ClosedChain.constraint_set`` (the plant's and ``forward_dynamics``' constraint set, and the
compiled plant's) writes every loop closure with ``LOCAL_WORLD_ALIGNED`` rows, which
constraintDynamics factors faster; the loader's closures (used for the kinematics) have
``LOCAL`` rows. The acceleration must not depend on the choice: checked on the ITD II under
a prescribed, tilted, rotating root, on every example chain (spherical loops, a planar loop
with redundant rows) and on a UR5 whose wrist is welded to its base (a 6-D loop).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from itd_pin import Robot
from itd_pin.description.examples import EXAMPLES
from itd_pin.model import closures
from itd_pin.model.chain import FD_MAX_ITER, FD_MU, ClosedChain, world_aligned
from itd_pin.model.loader import load_closed_loop_model
from tests.test_compiled import _ur5_fixed_loop_xml

REL = 1e-12


def _chains():
    yield "itd2", Robot().chain()
    for name in EXAMPLES:
        yield name, ClosedChain.example(name)


def _local_set(chain, prescribed: bool):
    """The loader's closures (LOCAL rows) and the same root constraint as constraint_set's."""
    cms = pin.StdVec_RigidConstraintModel()
    for cm in chain.constraint_models:
        assert cm.reference_frame == pin.ReferenceFrame.LOCAL
        cms.append(cm)
    if prescribed:
        cms.append(chain.constraint_set(True)[0][len(cms)])
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    return cms, cds


@pytest.mark.parametrize(
    "name, chain", list(_chains()), ids=lambda x: x if isinstance(x, str) else ""
)
def test_world_aligned_closures_give_the_same_acceleration(name, chain):
    rng = np.random.default_rng(3)
    model = chain.model
    data = model.createData()
    prescribed = chain.root_v.size > 0
    q = chain.q_reference.copy()
    if prescribed:
        q[chain.root_q] = pin.SE3ToXYZQUAT(
            pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        )
    known = np.r_[chain.root_v, chain.actuated_v].astype(int)
    q = closures.project_configuration(chain.clm, data, q, fixed_dofs=known)
    assert np.abs(chain.closure_residual(q)).max() < 1e-10
    v = closures.complete_velocity(chain.clm, data, q, rng.normal(size=model.nv), fixed_dofs=known)
    tau = rng.normal(size=model.nv)
    root_acc = pin.Motion(rng.normal(size=6))
    settings = pin.ProximalSettings(1e-13, FD_MU, FD_MAX_ITER)
    out = []
    for cms, cds in (_local_set(chain, prescribed), chain.constraint_set(prescribed)):
        if prescribed:
            assert cms[len(cms) - 1].reference_frame == pin.ReferenceFrame.LOCAL
            cds[len(cms) - 1].contact_acceleration_desired = root_acc
        d = model.createData()
        pin.initConstraintDynamics(model, d, cms, cds)
        out.append(pin.constraintDynamics(model, d, q, v, tau, cms, cds, settings).copy())
    world = chain.constraint_set(prescribed)[0]
    assert all(
        world[i].reference_frame == pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i in range(len(chain.constraint_models))
    )
    scale = np.abs(out[0]).max()
    assert np.abs(out[1] - out[0]).max() <= REL * scale, name


def test_world_aligned_weld_gives_the_same_acceleration():
    """A 6-D loop (a UR5's wrist welded to its base), free-flying root, no prescribed motion."""
    clm = load_closed_loop_model(_ur5_fixed_loop_xml(), root_joint="free_flyer")
    model = clm.model
    rng = np.random.default_rng(4)
    q = pin.neutral(model)
    q[:7] = pin.SE3ToXYZQUAT(pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)))
    q[7:] = [0.4, -1.1, 1.4, -0.7, 1.1, 0.4]
    q = closures.project_configuration(clm, model.createData(), q, fixed_dofs=np.arange(6))
    v = closures.complete_velocity(
        clm, model.createData(), q, rng.normal(size=model.nv), fixed_dofs=np.arange(6)
    )
    tau = rng.normal(size=model.nv)
    settings = pin.ProximalSettings(1e-13, FD_MU, FD_MAX_ITER)
    out = []
    for cms in (
        list(clm.constraint_models),
        [world_aligned(model, cm) for cm in clm.constraint_models],
    ):
        assert cms[0].type == pin.ContactType.CONTACT_6D
        models, datas = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
        for cm in cms:
            models.append(cm)
            datas.append(cm.createData())
        d = model.createData()
        pin.initConstraintDynamics(model, d, models, datas)
        out.append(pin.constraintDynamics(model, d, q, v, tau, models, datas, settings).copy())
    assert np.abs(out[1] - out[0]).max() <= REL * np.abs(out[0]).max()
