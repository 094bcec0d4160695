// The plant: constraintDynamics under a prescribed root motion, Lie-group RK4 and the
// projection onto the closures (the Python reference: itd_pin/simulation/plant.py).
// constraintDynamics is not among the wheel's precompiled instantiations: this is the
// heaviest translation unit, kept apart so that the others compile beside it.
#include <cmath>
#include <stdexcept>
#include <string>

#include "core.hpp"

#include "pinocchio/algorithm/constrained-dynamics.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/spatial.hpp"

namespace itd_pin_core
{
  struct PlantState
  {
    pin::RigidConstraintModelVector cms;
    pin::RigidConstraintDataVector cds;
    pin::ProximalSettings prox;
    IVec act, free;
    Vec viscous, coulomb, tau;
    double smoothing = 1.0, h = 1e-4, projection_tol = 1e-12, max_drift = 1e-6;
    bool friction = false;
    // the joints whose configuration is not Euclidean (theta_rate), root excluded
    std::vector<int> free_flyers; // first velocity index of each free-flyer joint
    std::vector<int> others;      // joint ids of the other non-Euclidean joints
    Mat dint;
  };

  void PlantDeleter::operator()(PlantState * p) const
  {
    delete p;
  }

  // Forward dynamics with the root joint driven along a prescribed motion (a 6-D constraint
  // root-world whose desired acceleration is set on its data), see simulation/plant.py.
  void ClosedLoopCore::init_plant(
    int root_joint, const IVecRef & actuated, const VecRef & viscous, const VecRef & coulomb,
    double smoothing, bool friction, double step, double projection_tol, double max_drift,
    double prox_accuracy, double prox_mu, int prox_max_iter)
  {
    if (
      root_joint < 1 || root_joint >= model_.njoints || model_.joints[root_joint].nv() != 6
      || model_.joints[root_joint].nq() != 7)
      throw std::invalid_argument("the prescribed root must be a free-flyer joint");
    std::unique_ptr<PlantState, PlantDeleter> p(new PlantState());
    for (const Loop & l : loops_)
      p->cms.emplace_back(
        l.size == 3 ? pin::CONTACT_3D : pin::CONTACT_6D, model_, l.joint1, l.placement1, l.joint2,
        l.placement2, pin::LOCAL);
    p->cms.emplace_back(
      pin::CONTACT_6D, model_, pin::JointIndex(root_joint), pin::SE3::Identity(), pin::JointIndex(0),
      pin::SE3::Identity(), pin::LOCAL);
    for (const auto & cm : p->cms)
      p->cds.emplace_back(cm);
    pin::initConstraintDynamics(model_, data_, p->cms, p->cds);
    p->prox = pin::ProximalSettings(prox_accuracy, prox_mu, prox_max_iter);
    root_q_ = model_.idx_qs[root_joint];
    root_v_ = model_.idx_vs[root_joint];
    root_joint_ = root_joint;
    p->act = actuated;
    p->viscous = viscous;
    p->coulomb = coulomb;
    p->smoothing = smoothing;
    p->friction = friction;
    p->h = step;
    p->projection_tol = projection_tol;
    p->max_drift = max_drift;
    p->free.resize(model_.nv - 6);
    Eigen::Index k = 0;
    for (int i = 0; i < model_.nv; ++i)
      if (i < root_v_ || i >= root_v_ + 6)
        p->free[k++] = i;
    p->tau = Vec::Zero(model_.nv);
    for (int j = 1; j < model_.njoints; ++j)
    {
      if (j == root_joint || model_.joints[j].nq() == model_.joints[j].nv())
        continue;
      if (model_.joints[j].shortname() == "JointModelFreeFlyer")
        p->free_flyers.push_back(model_.idx_vs[j]);
      else
        p->others.push_back(j);
    }
    p->dint = Mat::Zero(model_.nv, model_.nv);
    plant_ = std::move(p);
  }

  // Full acceleration for actuator forces (held) and the root's spatial acceleration.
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
    return pin::constraintDynamics(model_, data_, q, v, p.tau, p.cms, p.cds, p.prox);
  }

  // d theta / dt = J(theta)^-1 v on every non-Euclidean joint but the root (J: dIntegrate
  // with respect to theta, ARG1); the root's entries do not matter (it is set to its
  // prescribed motion). A free flyer's block of dIntegrate is Jexp6(theta) (Pinocchio's
  // SE(3) group): computed alone instead of the whole (nv, nv) matrix.
  void ClosedLoopCore::theta_rate(const Vec & q0, const Vec & theta, const Vec & v, Vec & rate)
  {
    PlantState & p = *plant_;
    rate = v;
    Eigen::Matrix<double, 6, 6> jexp;
    for (int iv : p.free_flyers)
    {
      pin::Jexp6(pin::Motion(Eigen::Matrix<double, 6, 1>(theta.segment<6>(iv))), jexp);
      rate.segment<6>(iv) = jexp.partialPivLu().solve(v.segment<6>(iv));
    }
    if (p.others.empty())
      return;
    pin::dIntegrate(model_, q0, theta, p.dint, pin::ARG1);
    for (int j : p.others)
    {
      const int iv = model_.idx_vs[j], nvj = model_.joints[j].nv();
      rate.segment(iv, nvj) = p.dint.block(iv, iv, nvj, nvj).partialPivLu().solve(v.segment(iv, nvj));
    }
  }

  // n RK4 steps (Runge-Kutta-Munthe-Kaas on q = q0 (+) theta) with the forces held, each
  // followed by the projection onto the closures (root held) and the velocity completion.
  // The root's motion is given on the half-step grid: rows 2k, 2k+1, 2k+2 for step k.
  // Returns the state after every step; status: 0 ok, 1 non-finite, 2 drift above max_drift,
  // 3 projection did not converge, 4 velocity completion singular; failed = step index.
  std::tuple<int, int, double> ClosedLoopCore::steps(
    const VecRef & q0, const VecRef & v0, const VecRef & forces, const RowMatRef & root_q,
    const RowMatRef & root_v, const RowMatRef & root_acc, int n, RowMatOut Q, RowMatOut V, VecOut res)
  {
    if (!plant_)
      throw std::invalid_argument("init_plant was not called");
    if (root_q.rows() < 2 * n + 1 || root_v.rows() < 2 * n + 1 || root_acc.rows() < 2 * n + 1)
      throw std::invalid_argument("the root motion grid needs 2 n + 1 rows");
    PlantState & p = *plant_;
    Vec q = q0, v = v0;
    const double h = p.h;
    Vec k1, k2, k3, k4, q2(model_.nq), q3(model_.nq), q4(model_.nq), q_new(model_.nq);
    Vec v2, v3, v4, th2, th3, th4, r2, r3, r4, gap, v_new;
    for (int k = 0; k < n; ++k)
    {
      const Eigen::Index s0 = 2 * k, s1 = 2 * k + 1, s2 = 2 * k + 2;
      set_root(q, v, root_q.row(s0), root_v.row(s0));
      k1 = acceleration(q, v, forces, root_acc.row(s0).transpose());
      th2 = 0.5 * h * v;
      pin::integrate(model_, q, th2, q2);
      v2 = v + 0.5 * h * k1;
      set_root(q2, v2, root_q.row(s1), root_v.row(s1));
      k2 = acceleration(q2, v2, forces, root_acc.row(s1).transpose());
      theta_rate(q, th2, v2, r2);
      th3 = 0.5 * h * r2;
      pin::integrate(model_, q, th3, q3);
      v3 = v + 0.5 * h * k2;
      set_root(q3, v3, root_q.row(s1), root_v.row(s1));
      k3 = acceleration(q3, v3, forces, root_acc.row(s1).transpose());
      theta_rate(q, th3, v3, r3);
      th4 = h * r3;
      pin::integrate(model_, q, th4, q4);
      v4 = v + h * k3;
      set_root(q4, v4, root_q.row(s2), root_v.row(s2));
      k4 = acceleration(q4, v4, forces, root_acc.row(s2).transpose());
      theta_rate(q, th4, v4, r4);
      th4 = (h / 6.0) * (v + 2.0 * r2 + 2.0 * r3 + r4); // reused as the full increment
      pin::integrate(model_, q, th4, q_new);
      v_new = v + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      if (!q_new.allFinite() || !v_new.allFinite())
        return {1, k, 0.0};
      set_root(q_new, v_new, root_q.row(s2), root_v.row(s2));
      pin::forwardKinematics(model_, data_, q_new);
      gap = residual_after_fk();
      const double drift = nc_ ? gap.cwiseAbs().maxCoeff() : 0.0;
      if (drift > p.max_drift)
        return {2, k, drift};
      if (!project(q_new, p.free, p.projection_tol, 50, gap))
        return {3, k, gap.cwiseAbs().maxCoeff()};
      pin::computeJointJacobians(model_, data_, q_new);
      fill_jacobian();
      if (!complete_velocity_inplace(v_new, p.free))
        return {4, k, 0.0};
      q = q_new;
      v = v_new;
      Q.row(k) = q.transpose();
      V.row(k) = v.transpose();
      res[k] = nc_ ? gap.cwiseAbs().maxCoeff() : 0.0;
    }
    return {0, n, 0.0};
  }

} // namespace itd_pin_core
