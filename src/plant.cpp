// The plant's stepping: Lie-group RK4 (or Kutta's RK3) of constraintDynamics (plant_dynamics.cpp)
// under a prescribed root motion and the projection onto the closures (the Python reference:
// itd_pin/simulation/plant.py), and simulate()'s closed loop over a block of samples on it
// (the PD, feed-forward and clip, then the steps; the reference: itd_pin/simulation/loop.py).
#include <algorithm>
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

  // Samples k0 .. k1 - 1 of simulate()'s closed loop on this plant (itd_pin/simulation/loop.py,
  // whose stepwise loop on Plant.advance is the reference): at sample k the actuators'
  // true positions and velocities (q[act_q], v[act_v]: ideal encoders), the PD force
  // F_PD = M_k (kp (q_d,k - q_a) + kd (qd_d,k - v_a)) (each row summed in column order),
  // F = clip(F_PD + F_FF,k) at +-clip (inf: none); then, below sample n, `substeps` plant
  // steps with F held. Rows: mass (N n_a, n_a) (M_k stacked), q_d, qd_d, ff, F, FPD (N, n_a);
  // the run's half-step grid (2 n substeps + 1 rows); Q, V (n substeps, nq / nv), res
  // (n substeps). Returns (status, sample, steps done in it, value); status 0: all done.
  std::tuple<int, int, int, double> ClosedLoopCore::closed_loop(
    const VecRef & q0, const VecRef & v0, int k0, int k1, int n, int substeps, const RowMatRef & mass,
    const RowMatRef & q_d, const RowMatRef & qd_d, const RowMatRef & ff, double kp, double kd,
    const VecRef & clip, const IVecRef & act_q, const IVecRef & act_v, const RowMatRef & root_q,
    const RowMatRef & root_v, const RowMatRef & root_acc, RowMatOut Q, RowMatOut V, VecOut res, RowMatOut F,
    RowMatOut FPD)
  {
    const Eigen::Index na = act_q.size();
    const Eigen::Index s = substeps;
    if (s < 1 || n < 0 || k0 < 0 || k1 < k0 || k1 > n + 1)
      throw std::invalid_argument("samples");
    if (act_v.size() != na || clip.size() != na || mass.cols() != na || q_d.cols() != na
        || qd_d.cols() != na || ff.cols() != na || F.cols() != na || FPD.cols() != na)
      throw std::invalid_argument("actuators");
    if (mass.rows() < k1 * na || q_d.rows() < k1 || qd_d.rows() < k1 || ff.rows() < k1 || F.rows() < k1
        || FPD.rows() < k1)
      throw std::invalid_argument("plan rows");
    if (Q.rows() < n * s || V.rows() < n * s || res.size() < n * s || Q.cols() != model_.nq
        || V.cols() != model_.nv || root_q.rows() < 2 * n * s + 1 || root_v.rows() < 2 * n * s + 1
        || root_acc.rows() < 2 * n * s + 1 || q0.size() != model_.nq || v0.size() != model_.nv)
      throw std::invalid_argument("state rows");
    for (Eigen::Index i = 0; i < na; ++i)
      if (act_q[i] < 0 || act_q[i] >= model_.nq || act_v[i] < 0 || act_v[i] >= model_.nv)
        throw std::invalid_argument("actuator index");
    Vec q = q0, v = v0, x(na), f(na);
    for (int k = k0; k < k1; ++k)
    {
      for (Eigen::Index i = 0; i < na; ++i)
        x[i] = kp * (q_d(k, i) - q[act_q[i]]) + kd * (qd_d(k, i) - v[act_v[i]]);
      for (Eigen::Index i = 0; i < na; ++i)
      {
        double sum = 0.0;
        for (Eigen::Index j = 0; j < na; ++j)
          sum += mass(k * na + i, j) * x[j];
        FPD(k, i) = sum;
        // numpy's minimum(maximum(f, -clip), clip), NaN kept
        f[i] = std::min(std::max(sum + ff(k, i), -clip[i]), clip[i]);
        F(k, i) = f[i];
      }
      if (k >= n)
        break;
      const auto [status, done, value] = steps(
        q, v, f, root_q.middleRows(2 * s * k, 2 * s + 1), root_v.middleRows(2 * s * k, 2 * s + 1),
        root_acc.middleRows(2 * s * k, 2 * s + 1), int(s), Q.middleRows(k * s, s), V.middleRows(k * s, s),
        res.segment(k * s, s));
      if (status)
        return {status, k, done, value};
      q = Q.row(k * s + s - 1).transpose();
      v = V.row(k * s + s - 1).transpose();
    }
    return {0, k1, 0, 0.0};
  }

} // namespace itd_pin_core
