// The plant's forward dynamics: Pinocchio's constraintDynamics with the loop closures and a
// 6-D root-world constraint whose desired acceleration is the root's prescribed spatial
// acceleration, set on the constraint *data* (pin 4.1 ignores it on the model); see
// itd_pin/simulation/plant.py. Called with plain VectorXd arguments, constraintDynamics links
// the wheel's precompiled instantiation (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION) instead of
// being compiled here; its headers still make this the heaviest translation unit.
#include <cmath>
#include <stdexcept>

#include "core.hpp"

#include "pinocchio/algorithm/constrained-dynamics.hpp"

namespace itd_pin_core
{
  struct PlantState
  {
    pin::RigidConstraintModelVector cms;
    pin::RigidConstraintDataVector cds;
    pin::ProximalSettings prox;
    IVec act;
    Vec viscous, coulomb, tau, q, v;
    double smoothing = 1.0;
    bool friction = false;
  };

  void PlantDeleter::operator()(PlantState * p) const
  {
    delete p;
  }

  void ClosedLoopCore::init_dynamics(
    int root_joint, const IVecRef & actuated, const VecRef & viscous, const VecRef & coulomb,
    double smoothing, bool friction, double prox_accuracy, double prox_mu, int prox_max_iter)
  {
    if (
      root_joint < 1 || root_joint >= model_.njoints || model_.joints[root_joint].nv() != 6
      || model_.joints[root_joint].nq() != 7)
      chk::fail("root_joint", "the prescribed root must be a free-flyer joint");
    std::unique_ptr<PlantState, PlantDeleter> p(new PlantState());
    // the loops in world-aligned rows: the same acceleration as the loader's LOCAL rows,
    // cheaper to factor (the Python oracle does the same: ClosedChain.constraint_set)
    for (const Loop & l : loops_)
      p->cms.emplace_back(
        l.size == 3 ? pin::CONTACT_3D : pin::CONTACT_6D, model_, l.joint1, l.placement1, l.joint2,
        l.placement2, pin::LOCAL_WORLD_ALIGNED);
    p->cms.emplace_back(
      pin::CONTACT_6D, model_, pin::JointIndex(root_joint), pin::SE3::Identity(), pin::JointIndex(0),
      pin::SE3::Identity(), pin::LOCAL);
    for (const auto & cm : p->cms)
      p->cds.emplace_back(cm);
    pin::initConstraintDynamics(model_, data_, p->cms, p->cds);
    p->prox = pin::ProximalSettings(prox_accuracy, prox_mu, prox_max_iter);
    p->act = actuated;
    p->viscous = viscous;
    p->coulomb = coulomb;
    p->smoothing = smoothing;
    p->friction = friction;
    p->tau = Vec::Zero(model_.nv);
    root_q_ = model_.idx_qs[root_joint];
    root_v_ = model_.idx_vs[root_joint];
    root_joint_ = root_joint;
    plant_ = std::move(p);
  }

  // Full acceleration for actuator forces (held, minus the friction model's) and the root's
  // spatial acceleration.
  const Vec & ClosedLoopCore::acceleration(
    const VecRef & q, const VecRef & v, const VecRef & forces, const VecRef & root_acc)
  {
    PlantState & p = *plant_;
    p.tau.setZero();
    for (Eigen::Index i = 0; i < p.act.size(); ++i)
    {
      double f = forces[i];
      if (p.friction)
      {
        const double w = v[p.act[i]];
        f += -(p.viscous[i] * w + p.coulomb[i] * std::tanh(w / p.smoothing));
      }
      p.tau[p.act[i]] = f;
    }
    p.cds.back().contact_acceleration_desired = pin::Motion(root_acc);
    // plain vectors: the wheel's precompiled instantiation (VectorXd arguments) is linked
    // instead of compiling constraintDynamics here
    p.q = q;
    p.v = v;
    return pin::constraintDynamics(model_, data_, p.q, p.v, p.tau, p.cms, p.cds, p.prox);
  }
} // namespace itd_pin_core
