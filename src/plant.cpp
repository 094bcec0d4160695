// The plant's integrator: Lie-group RK4 (or Kutta's RK3) of constraintDynamics (plant_dynamics.cpp) under a
// prescribed root motion and the projection onto the closures (the Python reference:
// itd_pin/simulation/plant.py).
#include <cmath>
#include <stdexcept>
#include <string>

#include "core.hpp"

#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/spatial.hpp"

namespace itd_pin_core
{
  // The plant: constraintDynamics (plant_dynamics.cpp) under the root's prescribed motion,
  // then the integrator's settings.
  void ClosedLoopCore::init_plant(
    int root_joint, const IVecRef & actuated, const VecRef & viscous, const VecRef & coulomb,
    double smoothing, bool friction, double step, double projection_tol, double max_drift,
    double prox_accuracy, double prox_mu, int prox_max_iter, int stages)
  {
    init_dynamics(
      root_joint, actuated, viscous, coulomb, smoothing, friction, prox_accuracy, prox_mu, prox_max_iter);
    StepSettings & s = step_;
    s.h = step;
    s.stages = stages;
    s.projection_tol = projection_tol;
    s.max_drift = max_drift;
    s.free.resize(model_.nv - 6);
    Eigen::Index k = 0;
    for (int i = 0; i < model_.nv; ++i)
      if (i < root_v_ || i >= root_v_ + 6)
        s.free[k++] = i;
    s.free_flyers.clear();
    s.others.clear();
    for (int j = 1; j < model_.njoints; ++j)
    {
      if (j == root_joint || model_.joints[j].nq() == model_.joints[j].nv())
        continue;
      if (model_.joints[j].shortname() == "JointModelFreeFlyer")
        s.free_flyers.push_back(model_.idx_vs[j]);
      else
        s.others.push_back(j);
    }
    s.dint = Mat::Zero(model_.nv, model_.nv);
  }

  // d theta / dt = J(theta)^-1 v on every non-Euclidean joint but the root (J: dIntegrate
  // with respect to theta, ARG1); the root's entries do not matter (it is set to its
  // prescribed motion). A free flyer's block of dIntegrate is Jexp6(theta) (Pinocchio's
  // SE(3) group): computed alone instead of the whole (nv, nv) matrix.
  void ClosedLoopCore::theta_rate(const Vec & q0, const Vec & theta, const Vec & v, Vec & rate)
  {
    StepSettings & p = step_;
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

  // n Runge-Kutta steps (Munthe-Kaas on q = q0 (+) theta; RK4 or Kutta's RK3, step_.stages)
  // with the forces held, each followed by the projection onto the closures (root held) and
  // the velocity completion. The root's motion is given on the half-step grid: rows 2k, 2k+1,
  // 2k+2 for step k (both schemes sample it there: c = 0, 1/2, 1/2, 1 and c = 0, 1/2, 1).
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
    const StepSettings & p = step_;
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
      if (p.stages == 3)
      {
        // Kutta's third order: a31 = -1, a32 = 2 at c = 1; b = (1/6, 2/3, 1/6)
        th3 = h * (2.0 * r2 - v);
        pin::integrate(model_, q, th3, q3);
        v3 = v + h * (2.0 * k2 - k1);
        set_root(q3, v3, root_q.row(s2), root_v.row(s2));
        k3 = acceleration(q3, v3, forces, root_acc.row(s2).transpose());
        theta_rate(q, th3, v3, r3);
        th4 = (h / 6.0) * (v + 4.0 * r2 + r3); // the full increment
        v_new = v + (h / 6.0) * (k1 + 4.0 * k2 + k3);
      }
      else
      {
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
        v_new = v + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      }
      pin::integrate(model_, q, th4, q_new);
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
      // project() leaves the kinematics at q_new: the Jacobians from them, without a
      // second kinematic pass (the same products computeJointJacobians(model, data, q) forms)
      pin::computeJointJacobians(model_, data_);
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
