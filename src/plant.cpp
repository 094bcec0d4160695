// The plant's stepping: a Lie-group explicit Runge-Kutta (any tableau on the half-step grid:
// itd_pin/simulation/integrators.py) of constraintDynamics (plant_dynamics.cpp)
// under a prescribed root motion and the projection onto the closures (the Python reference:
// itd_pin/simulation/plant.py), and simulate()'s closed loop over a block of samples on it
// (the PD, feed-forward and clip, then the steps; the reference: itd_pin/simulation/loop.py).
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core.hpp"

#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/spatial.hpp"

namespace itd_pin_core
{
  // The plant: constraintDynamics (plant_dynamics.cpp) under the root's prescribed motion,
  // then the integrator's settings: an explicit Runge-Kutta tableau (c, a, b / b_denominator;
  // itd_pin/simulation/integrators.py) whose stage times lie on the half-step grid, checked
  // here (the argument's name thrown: "tableau").
  void ClosedLoopCore::init_plant(
    int root_joint, const IVecRef & actuated, const VecRef & viscous, const VecRef & coulomb,
    double smoothing, bool friction, double step, double projection_tol, double max_drift,
    double prox_accuracy, double prox_mu, int prox_max_iter, const VecRef & c, const RowMatRef & a,
    const VecRef & b, double b_denominator)
  {
    const Eigen::Index n_stages = c.size();
    if (n_stages < 1 || n_stages > max_stages)
      chk::fail("tableau", "1 to " + std::to_string(max_stages) + " stages");
    if (a.rows() != n_stages || a.cols() != n_stages || b.size() != n_stages)
      chk::fail("tableau", "a must be (s, s) and b (s,) for s = len(c)");
    if (!c.allFinite() || !a.allFinite() || !b.allFinite() || !std::isfinite(b_denominator) || b_denominator == 0.0)
      chk::fail("tableau", "coefficients must be finite, b_denominator non-zero");
    for (Eigen::Index i = 0; i < n_stages; ++i)
    {
      if (c[i] != 0.0 && c[i] != 0.5 && c[i] != 1.0)
        chk::fail("tableau", "stage times c must be 0, 1/2 or 1 (the half-step grid)");
      for (Eigen::Index j = i; j < n_stages; ++j)
        if (a(i, j) != 0.0)
          chk::fail("tableau", "a must be strictly lower triangular (explicit)");
    }
    if (c[0] != 0.0)
      chk::fail("tableau", "the first stage must be at c = 0");
    if (!(step > 0.0) || !std::isfinite(step))
      chk::fail("step", "must be positive and finite");
    check_indices(actuated, "actuated_v");
    chk::size(viscous.size(), actuated.size(), "viscous");
    chk::size(coulomb.size(), actuated.size(), "coulomb");
    chk::finite(viscous, "viscous");
    chk::finite(coulomb, "coulomb");
    if (friction && !(smoothing > 0.0 && std::isfinite(smoothing)))
      chk::fail("smoothing", "must be positive and finite");
    chk::finite_scalar(projection_tol, "projection_tol");
    chk::finite_scalar(max_drift, "max_drift");
    chk::count(prox_max_iter, 1, 100000, "prox_max_iter");
    if (!(prox_accuracy >= 0.0 && std::isfinite(prox_accuracy)))  // else Pinocchio's own ValueError
      chk::fail("prox_accuracy", "must be non-negative and finite");
    if (!(prox_mu >= 0.0 && std::isfinite(prox_mu)))
      chk::fail("prox_mu", "must be non-negative and finite");
    init_dynamics(
      root_joint, actuated, viscous, coulomb, smoothing, friction, prox_accuracy, prox_mu, prox_max_iter);
    StepSettings & s = step_;
    s.h = step;
    s.a = a;
    s.b = b;
    s.b_denominator = b_denominator;
    s.c_row.resize(n_stages);
    for (Eigen::Index i = 0; i < n_stages; ++i)
      s.c_row[i] = int(2.0 * c[i]);
    s.ks.assign(n_stages, Vec());
    s.rs.assign(n_stages, Vec());
    s.q_stage.resize(model_.nq); // pin::integrate writes into it without resizing
    s.projection_tol = projection_tol;
    s.max_drift = max_drift;
    n_actuated_ = actuated.size();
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
  // SE(3) group): computed alone instead of the whole (nv, nv) matrix, and solved by its
  // blocks: Jexp6 = [A B; 0 A] (linear rows first, A = Jexp3 of the rotation), so the angular
  // rate is A^-1 v_w and the linear one A^-1 (v_v - B r_w), one 3 x 3 LU (the 6 x 6 LU's
  // pivots are A's twice: the same solution, its rounding 1e-16 relative).
  void ClosedLoopCore::theta_rate(const Vec & q0, const Vec & theta, const Vec & v, Vec & rate)
  {
    StepSettings & p = step_;
    rate = v;
    Eigen::Matrix<double, 6, 6> jexp;
    for (int iv : p.free_flyers)
    {
      pin::Jexp6(pin::Motion(Eigen::Matrix<double, 6, 1>(theta.segment<6>(iv))), jexp);
      const Eigen::PartialPivLU<Eigen::Matrix3d> lu(jexp.bottomRightCorner<3, 3>());
      const Eigen::Vector3d w = lu.solve(v.segment<3>(iv + 3));
      const Eigen::Vector3d lin = v.segment<3>(iv) - jexp.topRightCorner<3, 3>() * w;
      rate.segment<3>(iv) = lu.solve(lin);
      rate.segment<3>(iv + 3) = w;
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

  // sum_j c[j] x[j] over j < count in order, zero coefficients skipped: a tableau row on the
  // stages' rates or accelerations (itd_pin/simulation/integrators.py's combine, the same sums
  // and roundings); zero where every coefficient is
  template<typename Coefficients>
  static void combine(const Coefficients & c, const std::vector<Vec> & x, int count, Vec & out)
  {
    bool first = true;
    for (int j = 0; j < count; ++j)
    {
      const double cj = c[j];
      if (cj == 0.0)
        continue;
      if (first)
        out = cj * x[j];
      else
        out += cj * x[j];
      first = false;
    }
    if (first)
      out.setZero(x[0].size());
  }

  // n Runge-Kutta steps (Munthe-Kaas on q = q0 (+) theta) of the tableau init_plant took, with
  // the forces held, each followed by the projection onto the closures (root held) and the
  // velocity completion. Stage i at q0 (+) h sum_j a_ij r_j with velocity v0 + h sum_j a_ij k_j
  // (r_j = J(theta_j)^-1 v_j, k_j its acceleration); the step q0 (+) (h / d) sum_j b_j r_j,
  // v0 + (h / d) sum_j b_j k_j. The root's motion is given on the half-step grid: rows 2k,
  // 2k+1, 2k+2 for step k, stage i on row 2k + 2 c_i (c_i = 0, 1/2 or 1).
  // Returns the state after every step; status: 0 ok, 1 non-finite, 2 drift above max_drift,
  // 3 projection did not converge, 4 velocity completion singular; failed = step index.
  // The reduced formulation (formulation 1) computes its part at q once per configuration:
  // the step's velocity completion at the end state runs reduced_kinematics there (crba:
  // the kinematics and Jacobian the completion needs, and N, the reduced mass' Cholesky),
  // which the next step's first stage, at the same q, reuses (reduced_acceleration alone:
  // in this call, or the next one where nothing ran between and q is the same bit for bit;
  // taken once: a step that fails after its first stage has moved the kinematics, so a
  // retry from the same q computes its part again);
  // its projection solves J_f J_f^T by Cholesky (project_llt) and its velocity completion
  // reuses the reduced form's factorisations (complete_velocity_reduced): the same
  // minimum-norm corrections. constraintDynamics' steps are as they were.
  std::tuple<int, int, double> ClosedLoopCore::steps(
    const VecRef & q0, const VecRef & v0, const VecRef & forces, const RowMatRef & root_q,
    const RowMatRef & root_v, const RowMatRef & root_acc, int n, RowMatOut Q, RowMatOut V, VecOut res)
  {
    check_plant_args(q0, v0, forces);
    chk::count(n, 0, std::numeric_limits<int>::max() / 2 - 1, "n");
    check_root_grid(root_q, root_v, root_acc, n);
    chk::min_rows(Q.rows(), n, "q_out");
    chk::shape(Q.rows(), Q.cols(), -1, model_.nq, "q_out");
    chk::min_rows(V.rows(), n, "v_out");
    chk::shape(V.rows(), V.cols(), -1, model_.nv, "v_out");
    chk::count(res.size(), n, std::numeric_limits<Eigen::Index>::max(), "residual_out");
    StepSettings & p = step_;
    const int s = int(p.c_row.size());
    Vec q = q0, v = v0;
    const double h = p.h, w = p.h / p.b_denominator;
    std::vector<Vec> & ks = p.ks;
    std::vector<Vec> & rs = p.rs;
    Vec & th = p.theta;
    Vec & dv = p.dv;
    Vec & qs = p.q_stage;
    Vec & vs = p.v_stage;
    Vec q_new(model_.nq), v_new, gap;
    const bool reduced = formulation() == 1;
    for (int k = 0; k < n; ++k)
    {
      const Eigen::Index s0 = 2 * k, s2 = 2 * k + 2;
      set_root(q, v, root_q.row(s0), root_v.row(s0));
      if (reduced && take_reduced_cache(q))
      {
        fill_tau(v, forces);
        ks[0] = reduced_acceleration(v, root_acc.row(s0).transpose());
      }
      else
        ks[0] = stage_acceleration(q, v, forces, root_acc.row(s0).transpose(), true);
      rs[0] = v;
      for (int i = 1; i < s; ++i)
      {
        const Eigen::Index row = s0 + p.c_row[i];
        combine(p.a.row(i), rs, i, th);
        th *= h;
        combine(p.a.row(i), ks, i, dv);
        vs = v + h * dv;
        pin::integrate(model_, q, th, qs);
        set_root(qs, vs, root_q.row(row), root_v.row(row));
        ks[i] = stage_acceleration(qs, vs, forces, root_acc.row(row).transpose(), false);
        theta_rate(q, th, vs, rs[i]);
      }
      combine(p.b, rs, s, th);
      th *= w; // the full increment
      combine(p.b, ks, s, dv);
      v_new = v + w * dv;
      pin::integrate(model_, q, th, q_new);
      if (!q_new.allFinite() || !v_new.allFinite())
        return {1, k, 0.0};
      set_root(q_new, v_new, root_q.row(s2), root_v.row(s2));
      // the reduced form's part at q_new (crba: the Jacobian the completion needs, and the
      // next step's first stage's part) before the gap where the last step's gap needed no
      // projection: its placements are forwardKinematics' (the same products), so the gap
      // is read from them and no kinematic pass of its own runs; else the kinematics first
      // (a projected q_new needs its own part). The same results either way.
      const bool part_first = reduced && !p.projected;
      if (part_first)
        reduced_kinematics(q_new);
      else
        pin::forwardKinematics(model_, data_, q_new);
      gap = residual_after_fk();
      const double drift = nc_ ? gap.cwiseAbs().maxCoeff() : 0.0;
      if (drift > p.max_drift)
        return {2, k, drift};
      if (reduced)
      {
        p.projected = drift > p.projection_tol; // project_llt moves q_new (else returns at once)
        if (!project_llt(q_new, p.free, p.projection_tol, 50, gap))
          return {3, k, gap.cwiseAbs().maxCoeff()};
        if (p.projected || !part_first)
          reduced_kinematics(q_new); // the Jacobian at q_new, and the next step's first stage's part
        if (!complete_velocity_reduced(v_new))
          return {4, k, 0.0};
        mark_reduced_cache(q_new);
      }
      else
      {
        if (!project(q_new, p.free, p.projection_tol, 50, gap))
          return {3, k, gap.cwiseAbs().maxCoeff()};
        // project() leaves the kinematics at q_new: the Jacobians from them, without a
        // second kinematic pass (the same products computeJointJacobians(model, data, q) forms)
        pin::computeJointJacobians(model_, data_);
        fill_jacobian();
        if (!complete_velocity_inplace(v_new, p.free))
          return {4, k, 0.0};
      }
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
    // the counts first (bounded so that the products below cannot overflow), then the arrays
    chk::count(substeps, 1, 1 << 20, "substeps");
    chk::count(n, 0, (1 << 30) / substeps, "n");
    chk::count(k0, 0, n + 1, "k0");
    chk::count(k1, k0, n + 1, "k1");
    check_plant_args(q0, v0, clip, "clip");
    chk::size(act_q.size(), n_actuated_, "act_q");
    chk::size(act_v.size(), na, "act_v");
    chk::indices(act_q, model_.nq, "act_q");
    chk::indices(act_v, model_.nv, "act_v");
    chk::shape(mass.rows(), mass.cols(), -1, na, "mass");
    chk::min_rows(mass.rows(), k1 * na, "mass");
    const std::pair<const RowMatRef *, const char *> plans[] = {{&q_d, "q_d"}, {&qd_d, "qd_d"}, {&ff, "ff"}};
    for (const auto & [m, name] : plans)
    {
      chk::shape(m->rows(), m->cols(), -1, na, name);
      chk::min_rows(m->rows(), k1, name);
    }
    chk::shape(F.rows(), F.cols(), -1, na, "force_out");
    chk::min_rows(F.rows(), k1, "force_out");
    chk::shape(FPD.rows(), FPD.cols(), -1, na, "force_pd_out");
    chk::min_rows(FPD.rows(), k1, "force_pd_out");
    check_root_grid(root_q, root_v, root_acc, n * s);
    chk::shape(Q.rows(), Q.cols(), -1, model_.nq, "q_out");
    chk::min_rows(Q.rows(), n * s, "q_out");
    chk::shape(V.rows(), V.cols(), -1, model_.nv, "v_out");
    chk::min_rows(V.rows(), n * s, "v_out");
    chk::count(res.size(), n * s, std::numeric_limits<Eigen::Index>::max(), "residual_out");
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

  // ------------------------------------------------------------------ boundary checks
  void ClosedLoopCore::check_plant_args(
    const VecRef & q, const VecRef & v, const VecRef & forces, const char * forces_name) const
  {
    if (!plant_)
      throw chk::CallOrderError("the compiled plant is not set up: call init_plant first");
    chk::size(q.size(), model_.nq, "q");
    chk::size(v.size(), model_.nv, "v");
    chk::size(forces.size(), n_actuated_, forces_name);
  }

  void ClosedLoopCore::check_root_grid(
    const RowMatRef & root_q, const RowMatRef & root_v, const RowMatRef & root_acc, Eigen::Index n) const
  {
    chk::shape(root_q.rows(), root_q.cols(), -1, 7, "root_q");
    chk::shape(root_v.rows(), root_v.cols(), -1, 6, "root_v");
    chk::shape(root_acc.rows(), root_acc.cols(), -1, 6, "root_acc");
    chk::min_rows(root_q.rows(), 2 * n + 1, "root_q");
    chk::min_rows(root_v.rows(), 2 * n + 1, "root_v");
    chk::min_rows(root_acc.rows(), 2 * n + 1, "root_acc");
  }
} // namespace itd_pin_core
