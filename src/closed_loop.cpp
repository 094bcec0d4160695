// Closure kinematics, state completion, projection and closed-loop inverse dynamics
// (the Python reference: itd_pin/model/closures.py, itd_pin/dynamics/closed_loop.py).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "core.hpp"
#include "core_entry.hpp"

#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/spatial.hpp"

namespace itd_pin_core
{
  namespace
  {
    bool same(const IVec & a, const IVecRef & b)
    {
      return a.size() == b.size() && (a.size() == 0 || (a.array() == b.array()).all());
    }

    template<typename X>
    double max_abs(const X & x)
    {
      return x.size() ? x.cwiseAbs().maxCoeff() : 0.0;
    }

    // numerics/force_system.amplified: a square solve whose max|A| max|x| / max|b| exceeds
    // 1e10 (AMPLIFICATION_LIMIT) is singular (a rank-deficient LU's rounding: the five-bar with
    // one actuator gave a closure force of -1e16 N with a zero residual)
    bool amplified(double max_a, double max_x, double max_b)
    {
      return max_a * max_x > 1e10 * std::max(max_b, 1e-300);
    }

    // rows += sign * the world-aligned Jacobian of the world point p carried by joint j: the
    // columns of j's support, v + w x p of each (data.J's spatial columns after
    // computeJointJacobians). What pin::getFrameJacobian(..., LOCAL_WORLD_ALIGNED) gives in
    // its linear rows, the same operations (v - p x w), bit for bit, without the 6 x nv
    // matrices it fills and the caller zeroes (issue 24: the 3-D closures of a single call)
    // (skip > 0: stop at joint skip, its columns and those above it left out)
    template<typename Rows>
    void add_point_jacobian(
      const pin::Model & model, const pin::Data & data, pin::JointIndex j, const Eigen::Vector3d & p, double sign,
      Rows && rows, pin::JointIndex skip = 0)
    {
      for (; j > 0 && j != skip; j = model.parents[j])
      {
        const int i0 = model.idx_vs[j], n = model.nvs[j];
        for (int c = i0; c < i0 + n; ++c)
        {
          const auto col = data.J.col(c);
          const Eigen::Vector3d lin = col.template head<3>() - p.cross(col.template tail<3>());
          if (sign > 0)
            rows.col(c) += lin;
          else
            rows.col(c) -= lin;
        }
      }
    }

    pin::SE3 se3_from_matrix(const Eigen::Matrix4d & m)
    {
      return pin::SE3(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
    }
  } // namespace

  ClosedLoopCore::ClosedLoopCore(
    const std::string & model_string,
    const std::vector<int> & sizes,
    const std::vector<int> & joints1,
    const std::vector<Eigen::Matrix4d> & placements1,
    const std::vector<int> & joints2,
    const std::vector<Eigen::Matrix4d> & placements2,
    bool binary)
  {
    try
    {
      load_model(model_, model_string, binary);
    }
    catch (const std::exception & e)
    {
      throw std::invalid_argument(std::string("the model could not be read: ") + e.what());
    }
    const std::size_t n = sizes.size();
    if (joints1.size() != n || joints2.size() != n || placements1.size() != n || placements2.size() != n)
      throw std::invalid_argument("loop descriptions of unequal lengths");
    nc_ = 0;
    for (std::size_t k = 0; k < n; ++k)
    {
      if (sizes[k] != 3 && sizes[k] != 6)
        throw std::invalid_argument("loop " + std::to_string(k) + ": size must be 3 or 6");
      for (int j : {joints1[k], joints2[k]})
        if (j < 0 || j >= model_.njoints)
          throw std::invalid_argument("loop " + std::to_string(k) + ": joint id out of range");
      loops_.push_back(
        {sizes[k], pin::JointIndex(joints1[k]), pin::JointIndex(joints2[k]),
         se3_from_matrix(placements1[k]), se3_from_matrix(placements2[k])});
      nc_ += sizes[k];
    }
    data_ = pin::Data(model_);
    for (const Loop & l : loops_)
    {
      std::vector<char> on(std::size_t(model_.nv), model_.nvExtended != model_.nv);
      for (pin::JointIndex j0 : {l.joint1, l.joint2})
        for (pin::JointIndex j = j0; j > 0; j = model_.parents[j])
          for (int c = model_.idx_vs[j]; c < model_.idx_vs[j] + model_.nvs[j]; ++c)
            on[std::size_t(c)] = 1;
      IVec cols(std::count(on.begin(), on.end(), char(1)));
      for (Eigen::Index c = 0, k = 0; c < model_.nv; ++c)
        if (on[std::size_t(c)])
          cols[k++] = c;
      loop_cols_.push_back(std::move(cols));
    }
    jac6a_ = Mat::Zero(6, model_.nv);
    jac6b_ = Mat::Zero(6, model_.nv);
    jac_ = Mat::Zero(nc_, model_.nv);
    zero_v_ = Vec::Zero(model_.nv);
  }

  // ------------------------------------------------------------ closure kinematics
  Vec ClosedLoopCore::residual(const VecRef & q)
  {
    chk::size(q.size(), model_.nq, "q");
    pin::forwardKinematics(model_, data_, q);
    return residual_after_fk();
  }

  const Mat & ClosedLoopCore::jacobian(const VecRef & q)
  {
    chk::size(q.size(), model_.nq, "q");
    pin::computeJointJacobians(model_, data_, q);
    fill_jacobian();
    return jac_;
  }

  Vec ClosedLoopCore::drift(const VecRef & q, const VecRef & v)
  {
    chk::size(q.size(), model_.nq, "q");
    chk::size(v.size(), model_.nv, "v");
    pin::forwardKinematics(model_, data_, q, v, zero_v_);
    return drift_after_fk();
  }

  // ------------------------------------------------------------ inverse dynamics
  void ClosedLoopCore::inverse_dynamics(
    const VecRef & q, const VecRef & v, const VecRef & a, const IVecRef & actuated,
    const IVecRef & root, IdResult & out)
  {
    out.tau = pin::rnea(model_, data_, q, v, a);
    kinematics_after_rnea();
    fill_jacobian();
    solve_forces(out, actuated, root);
  }

  // rnea leaves the joint placements liMi and the joints' motion subspaces of (q, v): the
  // world placements and the joint Jacobians follow without a second kinematic pass (the
  // same products computeJointJacobians(model, data, q) forms).
  void ClosedLoopCore::kinematics_after_rnea()
  {
    for (pin::JointIndex j = 1; j < pin::JointIndex(model_.njoints); ++j)
    {
      const pin::JointIndex parent = model_.parents[j];
      if (parent > 0)
        data_.oMi[j] = data_.oMi[parent] * data_.liMi[j];
      else
        data_.oMi[j] = data_.liMi[j];
    }
    pin::computeJointJacobians(model_, data_);
  }

  std::tuple<RowMat, RowMat, RowMat, RowMat, Vec> ClosedLoopCore::inverse_dynamics_batch(
    const RowMatRef & Q, const RowMatRef & V, const RowMatRef & A, const IVecRef & actuated,
    const IVecRef & root)
  {
    const Eigen::Index n = Q.rows();
    chk::shape(Q.rows(), Q.cols(), -1, model_.nq, "q");
    chk::shape(V.rows(), V.cols(), n, model_.nv, "v");
    chk::shape(A.rows(), A.cols(), n, model_.nv, "a");
    check_indices(actuated, "actuated_v");
    check_indices(root, "root_v");
    RowMat act(n, actuated.size()), clo(n, nc_), rw(n, root.size() ? root.size() : 6), tau(n, model_.nv);
    Vec res(n);
    IdResult r;
    for (Eigen::Index k = 0; k < n; ++k)
    {
      inverse_dynamics(Q.row(k).transpose(), V.row(k).transpose(), A.row(k).transpose(), actuated, root, r);
      act.row(k) = r.actuator.transpose();
      clo.row(k) = r.closure.transpose();
      rw.row(k) = r.root.transpose();
      tau.row(k) = r.tau.transpose();
      res[k] = r.residual;
    }
    return {act, clo, rw, tau, res};
  }

  bool ClosedLoopCore::inverse_dynamics_into(
    const VecRef & q, const VecRef & v, const VecRef & a, const IVecRef & actuated, const IVecRef & root,
    double tol, VecOut out)
  {
    check_dynamics_args(q, v, a, actuated, root);
    const Eigen::Index na = actuated.size(), nr = root.size() ? root.size() : 6;
    chk::size(out.size(), na + nc_ + nr + model_.nv + 1, "out");
    IdResult & r = scratch_;
    inverse_dynamics(q, v, a, actuated, root, r);
    out.head(na) = r.actuator;
    out.segment(na, nc_) = r.closure;
    out.segment(na + nc_, nr) = r.root;
    out.segment(na + nc_ + nr, model_.nv) = r.tau;
    out[out.size() - 1] = r.residual;
    return r.residual <= tol * std::max(1.0, r.tau.cwiseAbs().maxCoeff());
  }

  // ------------------------------------------------------------------ completion
  bool ClosedLoopCore::complete_velocity_inplace(Vec & v, const IVecRef & free)
  {
    gather_free(free);
    rhs_ = jac_ * v;
    if (!solve_free(rhs_))
      return false;
    for (Eigen::Index i = 0; i < free.size(); ++i)
      v[free[i]] -= x_[i];
    return true;
  }

  // factored: jf_ and lu_ still hold J_free of this q and its LU from
  // complete_velocity_inplace (the same matrix: not gathered or factored again)
  bool ClosedLoopCore::complete_acceleration_inplace(
    const VecRef & q, const Vec & v, Vec & a, const IVecRef & free, bool factored)
  {
    pin::forwardKinematics(model_, data_, q, v, zero_v_);
    rhs_ = jac_ * a + drift_after_fk();
    if (!factored)
      gather_free(free);
    if (!solve_free(rhs_, factored))
      return false;
    for (Eigen::Index i = 0; i < free.size(); ++i)
      a[free[i]] -= x_[i];
    return true;
  }

  int ClosedLoopCore::complete_and_solve(
    Vec & v, Vec & a, const VecRef & q, const IVecRef & free, const IVecRef & actuated,
    const IVecRef & root, IdResult & out)
  {
    pin::computeJointJacobians(model_, data_, q);
    fill_jacobian();
    if (!complete_velocity_inplace(v, free))
      return 1;
    if (!complete_acceleration_inplace(q, v, a, free, true))
      return 2;
    out.tau = pin::rnea(model_, data_, q, v, a);
    solve_forces(out, actuated, root);
    return 0;
  }

  int ClosedLoopCore::complete(const VecRef & q, Vec & v, Vec & a, const IVecRef & free)
  {
    chk::size(q.size(), model_.nq, "q");
    chk::size(v.size(), model_.nv, "v");
    chk::size(a.size(), model_.nv, "a");
    check_indices(free, "free");
    jacobian(q);
    if (!complete_velocity_inplace(v, free))
      return 1;
    if (!complete_acceleration_inplace(q, v, a, free, true))
      return 2;
    return 0;
  }

  std::tuple<int, int> ClosedLoopCore::complete_and_solve_batch_into(
    const RowMatRef & Q, RowMatOut V, RowMatOut A, const IVecRef & free, const IVecRef & actuated,
    const IVecRef & root, RowMatOut act, RowMatOut clo, RowMatOut rw, RowMatOut tau, VecOut res, double tol)
  {
    const Eigen::Index n = Q.rows(), nr = root.size() ? root.size() : 6;
    check_indices(free, "free");
    check_indices(actuated, "actuated_v");
    check_indices(root, "root_v");
    chk::shape(Q.rows(), Q.cols(), -1, model_.nq, "q");
    chk::shape(V.rows(), V.cols(), n, model_.nv, "v");
    chk::shape(A.rows(), A.cols(), n, model_.nv, "a");
    chk::shape(act.rows(), act.cols(), n, actuated.size(), "actuator_out");
    chk::shape(clo.rows(), clo.cols(), n, nc_, "closure_out");
    chk::shape(rw.rows(), rw.cols(), n, nr, "root_out");
    chk::shape(tau.rows(), tau.cols(), n, model_.nv, "tau_out");
    chk::size(res.size(), n, "residual_out");
    IdResult & r = scratch_;
    Vec v, a;
    for (Eigen::Index k = 0; k < n; ++k)
    {
      v = V.row(k).transpose();
      a = A.row(k).transpose();
      if (complete_and_solve(v, a, Q.row(k).transpose(), free, actuated, root, r) != 0)
        return {int(k), -1};
      V.row(k) = v.transpose();
      A.row(k) = a.transpose();
      act.row(k) = r.actuator.transpose();
      clo.row(k) = r.closure.transpose();
      rw.row(k) = r.root.transpose();
      tau.row(k) = r.tau.transpose();
      res[k] = r.residual;
      if (!(r.residual <= tol * std::max(1.0, r.tau.cwiseAbs().maxCoeff())))
        return {-1, int(k)};
    }
    return {-1, -1};
  }

  // ------------------------------------------------------------------ projection
  // Minimum-norm Gauss-Newton steps with backtracking. False if it did not converge; res
  // holds the final residual.
  // The kinematics (data_.oMi and the joints' data) are left at the returned q: the caller
  // may form the Jacobians there with computeJointJacobians(model, data) (plant.cpp does).
  // Buffers are members (no allocation per call once the sizes are known).
  bool ClosedLoopCore::project(Vec & q, const IVecRef & free, double tol, int max_iter, Vec & res)
  {
    return project_llt(q, free, tol, max_iter, res, false);
  }

  // The Gauss-Newton above, its minimum-norm step solved through J_f J_f^T where cholesky
  // (the same step as the orthogonal decomposition's where J_f has full row rank, at a
  // fraction of its cost; where the Cholesky fails, rank-deficient rows, the orthogonal
  // decomposition), through the orthogonal decomposition alone otherwise (project()).
  bool ClosedLoopCore::project_llt(
    Vec & q, const IVecRef & free, double tol, int max_iter, Vec & res, bool cholesky)
  {
    const Eigen::Index nfree = free.size();
    ProjectBuffers & b = project_;
    b.jf.resize(nc_, nfree);
    b.dv.setZero(model_.nv);
    b.q_new.resize(model_.nq);
    Mat & jf = b.jf;
    Vec &dv = b.dv, &q_new = b.q_new, &res_new = b.res_new, &step = b.step;
    const double rcond = std::numeric_limits<double>::epsilon() * double(std::max<Eigen::Index>(nc_, nfree));
    for (int it = 0; it < max_iter; ++it)
    {
      if (nc_ == 0 || res.cwiseAbs().maxCoeff() <= tol)
        return true;
      pin::computeJointJacobians(model_, data_, q);
      fill_jacobian();
      // the reduced plant's loop-local split: the least-norm step from N's blocks
      // (plant_dynamics.cpp), without J_f J_f^T
      const bool blocks = cholesky && projection_step_blocks(res, step);
      if (!blocks)
        for (Eigen::Index i = 0; i < nfree; ++i)
          jf.col(i) = jac_.col(free[i]);
      bool llt_ok = false;
      if (cholesky && !blocks)
      {
        b.jjt.noalias() = jf.lazyProduct(jf.transpose());
        b.llt.compute(b.jjt);
        // well conditioned (J_f's singular values within 1e-7 of each other, roughly): the
        // Cholesky's step; else the rank-revealing decomposition's
        llt_ok = b.llt.info() == Eigen::Success && nc_ <= nfree
          && b.llt.matrixLLT().diagonal().minCoeff() > 1e-7 * b.llt.matrixLLT().diagonal().maxCoeff();
      }
      if (llt_ok)
        step.noalias() = jf.transpose() * b.llt.solve(res);
      else if (!blocks)
      {
        b.cod.setThreshold(rcond); // before compute: its rank sets the Z step solve applies
        b.cod.compute(jf);
        step = b.cod.solve(res);
      }
      dv.setZero();
      for (Eigen::Index i = 0; i < nfree; ++i)
        dv[free[i]] = -step[i];
      const double norm = res.norm();
      bool descent = false;
      for (int k = 0; k < 30; ++k)
      {
        pin::integrate(model_, q, dv, q_new);
        pin::forwardKinematics(model_, data_, q_new);
        res_new = residual_after_fk();
        if (res_new.norm() < norm)
        {
          descent = true;
          break;
        }
        dv *= 0.5;
      }
      if (!descent)
        break;
      q = q_new;
      res = res_new;
    }
    return nc_ == 0 || res.cwiseAbs().maxCoeff() <= tol;
  }

  // ------------------------------------------------------------------ internals
  void ClosedLoopCore::gather_free(const IVecRef & free)
  {
    jf_.resize(nc_, free.size());
    for (Eigen::Index i = 0; i < free.size(); ++i)
      jf_.col(i) = jac_.col(free[i]);
  }

  // closures._solve: exact solve of a square system, minimum-norm least squares otherwise;
  // false where rank deficient (relative to rcond = 1e-10).
  // factored: lu_ (square) or cod_ (overdetermined) already holds the factorisation of jf_
  // (complete_velocity_inplace's).
  bool ClosedLoopCore::solve_free(const Vec & rhs, bool factored)
  {
    const double rcond = 1e-10;
    const Eigen::Index m = jf_.rows(), n = jf_.cols();
    if (m == 0)
    {
      x_ = Vec::Zero(n);
      return true;
    }
    if (m == n)
    {
      if (!factored)
        lu_.compute(jf_);
      x_ = lu_.solve(rhs);
      if (!x_.allFinite())
        return false;
      const double amplification =
        jf_.cwiseAbs().maxCoeff() * x_.cwiseAbs().maxCoeff() / std::max(rhs.cwiseAbs().maxCoeff(), 1e-300);
      return amplification <= 1.0 / rcond;
    }
    if (m < n)
    {
      const Vec y = Eigen::PartialPivLU<Mat>(jf_ * jf_.transpose()).solve(rhs);
      if (!y.allFinite())
        return false;
      x_ = jf_.transpose() * y;
      return (jf_ * x_ - rhs).cwiseAbs().maxCoeff() <= 1e-9 * std::max(rhs.cwiseAbs().maxCoeff(), 1e-300);
    }
    // overdetermined: the orthogonal decomposition, kept in cod_ for the acceleration's
    // solve with the same jf_ (factored)
    if (!factored)
    {
      cod_.setThreshold(rcond); // before compute: its rank sets the Z step solve applies
      cod_.compute(jf_);
    }
    x_ = cod_.solve(rhs);
    return cod_.rank() == n;
  }

  Vec ClosedLoopCore::residual_after_fk()
  {
    Vec out(nc_);
    Eigen::Index row = 0;
    for (const Loop & l : loops_)
    {
      const pin::SE3 m1 = data_.oMi[l.joint1] * l.placement1;
      const pin::SE3 m2 = data_.oMi[l.joint2] * l.placement2;
      if (l.size == 3)
        out.segment<3>(row) = m1.translation() - m2.translation();
      else
        out.segment<6>(row) = pin::log6(m1.actInv(m2)).toVector();
      row += l.size;
    }
    return out;
  }

  void ClosedLoopCore::fill_jacobian(pin::JointIndex skip)
  {
    Eigen::Index row = 0;
    for (const Loop & l : loops_)
    {
      if (l.size == 3 && model_.nvExtended == model_.nv) // no mimic joint: data.J's columns are v's
      {
        // the anchors' world points, as oMi * placement's translation
        const Eigen::Vector3d p1 = data_.oMi[l.joint1].act(l.placement1.translation());
        const Eigen::Vector3d p2 = data_.oMi[l.joint2].act(l.placement2.translation());
        auto rows = jac_.middleRows<3>(row);
        rows.setZero();
        add_point_jacobian(model_, data_, l.joint1, p1, 1.0, rows, skip);
        add_point_jacobian(model_, data_, l.joint2, p2, -1.0, rows, skip);
      }
      else if (l.size == 3)
      {
        jac6a_.setZero();
        jac6b_.setZero();
        pin::getFrameJacobian(model_, data_, l.joint1, l.placement1, pin::LOCAL_WORLD_ALIGNED, jac6a_);
        pin::getFrameJacobian(model_, data_, l.joint2, l.placement2, pin::LOCAL_WORLD_ALIGNED, jac6b_);
        jac_.middleRows<3>(row) = jac6a_.topRows<3>() - jac6b_.topRows<3>();
      }
      else
      {
        jac6a_.setZero();
        jac6b_.setZero();
        const pin::SE3 m1 = data_.oMi[l.joint1] * l.placement1;
        const pin::SE3 m2 = data_.oMi[l.joint2] * l.placement2;
        const pin::SE3 m1m2 = m1.actInv(m2);
        pin::getFrameJacobian(model_, data_, l.joint1, l.placement1, pin::LOCAL, jac6a_);
        pin::getFrameJacobian(model_, data_, l.joint2, l.placement2, pin::LOCAL, jac6b_);
        Eigen::Matrix<double, 6, 6> jlog;
        pin::Jlog6(m1m2, jlog);
        jac_.middleRows<6>(row) = jlog * (jac6b_ - m1m2.inverse().toActionMatrix() * jac6a_);
      }
      row += l.size;
    }
  }

  // The 3-D loops' rows of jac_ from the kinematics of `m`, the model without the root joint
  // (the reduced plant's stages, plant_dynamics.cpp: crba on it; every loop 3-D, the root's v
  // indices first): model_'s joint j is m's map[j] (the root: m's universe), m's v index c
  // jac_'s column c + 6; the root's columns zero (a stage reads the free ones alone). The
  // columns in the root's frame: the same rows as fill_jacobian's rotated by the root's
  // orientation, which N = -J_d^-1 J_i and the drift's solve do not see.
  void ClosedLoopCore::fill_jacobian_from(
    const pin::Model & m, const pin::Data & d, const std::vector<pin::JointIndex> & map)
  {
    Eigen::Index row = 0;
    for (const Loop & l : loops_)
    {
      const pin::JointIndex j1 = map[l.joint1], j2 = map[l.joint2];
      const Eigen::Vector3d p1 = d.oMi[j1].act(l.placement1.translation());
      const Eigen::Vector3d p2 = d.oMi[j2].act(l.placement2.translation());
      auto all = jac_.middleRows<3>(row);
      all.setZero();
      auto rows = all.rightCols(m.nv);
      add_point_jacobian(m, d, j1, p1, 1.0, rows);
      add_point_jacobian(m, d, j2, p2, -1.0, rows);
      row += 3;
    }
  }

  Vec ClosedLoopCore::drift_after_fk()
  {
    Vec out(nc_);
    Eigen::Index row = 0;
    for (const Loop & l : loops_)
    {
      if (l.size == 3)
      {
        const auto a1 =
          pin::getFrameClassicalAcceleration(model_, data_, l.joint1, l.placement1, pin::LOCAL_WORLD_ALIGNED);
        const auto a2 =
          pin::getFrameClassicalAcceleration(model_, data_, l.joint2, l.placement2, pin::LOCAL_WORLD_ALIGNED);
        out.segment<3>(row) = a1.linear() - a2.linear();
      }
      else
      {
        const pin::SE3 m1 = data_.oMi[l.joint1] * l.placement1;
        const pin::SE3 m2 = data_.oMi[l.joint2] * l.placement2;
        const pin::SE3 m2m1 = m2.actInv(m1);
        const pin::Motion nu1 = pin::getFrameVelocity(model_, data_, l.joint1, l.placement1, pin::LOCAL);
        const pin::Motion nu2 = pin::getFrameVelocity(model_, data_, l.joint2, l.placement2, pin::LOCAL);
        const pin::Motion acc1 = pin::getFrameAcceleration(model_, data_, l.joint1, l.placement1, pin::LOCAL);
        const pin::Motion acc2 = pin::getFrameAcceleration(model_, data_, l.joint2, l.placement2, pin::LOCAL);
        const pin::Motion nu_rel = nu2 - m2m1.act(nu1);
        out.segment<6>(row) = (acc2 - m2m1.act(acc1) - nu2.cross(nu_rel)).toVector();
      }
      row += l.size;
    }
    return out;
  }

  // Solve [S_a^T, J^T, S_r^T] x = tau (exact if square, minimum-norm least squares otherwise).
  void ClosedLoopCore::solve_forces(IdResult & out, const IVecRef & actuated, const IVecRef & root)
  {
    const Eigen::Index na = actuated.size(), nr = root.size(), nv = model_.nv;
    // The actuator and root columns are unit vectors: where the other ("passive") rows are as
    // many as the closure forces, the system is block triangular: J_P^T lambda = tau_P, then
    // F = tau_a - J_a^T lambda, w = tau_r - J_r^T lambda (same solution, smaller solve). The
    // passive rows are found once per (actuated, root) pair.
    if (!passive_ready_ || !same(last_actuated_, actuated) || !same(last_root_, root))
    {
      std::vector<int> mark(std::size_t(nv), 0);
      bool disjoint = true;
      for (Eigen::Index i = 0; i < na; ++i)
        disjoint &= mark[std::size_t(actuated[i])]++ == 0;
      for (Eigen::Index i = 0; i < nr; ++i)
        disjoint &= mark[std::size_t(root[i])]++ == 0;
      passive_.clear();
      for (Eigen::Index i = 0; i < nv; ++i)
        if (!mark[std::size_t(i)])
          passive_.push_back(i);
      block_triangular_ = disjoint && Eigen::Index(passive_.size()) == nc_;
      build_force_blocks(actuated, root); // closed_loop_blocks.cpp
      last_actuated_ = actuated;
      last_root_ = root;
      passive_ready_ = true;
    }
    out.actuator.resize(na);
    out.root.resize(nr ? nr : 6);
    force_blocks_ran_ = 0;
    if (block_triangular_ && force_blocks_.active)
    {
      force_blocks_ran_ = int(force_blocks_.loops.size());
      solve_force_blocks(out, actuated, root);
      return;
    }
    if (block_triangular_)
    {
      jpt_.resize(nc_, nc_); // J_P^T, row k = column passive_[k] of J
      taup_.resize(nc_);
      for (Eigen::Index k = 0; k < nc_; ++k)
      {
        jpt_.row(k) = jac_.col(passive_[std::size_t(k)]).transpose();
        taup_[k] = out.tau[passive_[std::size_t(k)]];
      }
      if (nc_ > 0)
      {
        lu_.compute(jpt_);
        lambda_ = lu_.solve(taup_);
      }
      else
        lambda_.resize(0);
      for (Eigen::Index i = 0; i < na; ++i)
        out.actuator[i] = out.tau[actuated[i]] - jac_.col(actuated[i]).dot(lambda_);
      out.root.setZero();
      for (Eigen::Index i = 0; i < nr; ++i)
        out.root[i] = out.tau[root[i]] - jac_.col(root[i]).dot(lambda_);
      out.closure = lambda_;
      if (nc_ == 0)
        out.residual = 0.0;
      else if (!lambda_.allFinite() || amplified(std::max(double(na + nr > 0), jac_.cwiseAbs().maxCoeff()),
                                                 std::max({max_abs(out.actuator), max_abs(lambda_),
                                                           nr ? max_abs(out.root.head(nr)) : 0.0}),
                                                 max_abs(out.tau)))
        out.residual = std::numeric_limits<double>::infinity();
      else
        out.residual = (jpt_ * lambda_ - taup_).cwiseAbs().maxCoeff();
      return;
    }
    system_.setZero(nv, na + nc_ + nr);
    for (Eigen::Index i = 0; i < na; ++i)
      system_(actuated[i], i) = 1.0;
    system_.middleCols(na, nc_) = jac_.transpose();
    for (Eigen::Index i = 0; i < nr; ++i)
      system_(root[i], na + nc_ + i) = 1.0;
    Vec x;
    if (system_.rows() == system_.cols())
      x = Eigen::PartialPivLU<Mat>(system_).solve(out.tau);
    else
    {
      // minimum-norm least squares (numpy's lstsq with its default rcond)
      // the threshold before compute: its rank sets the Z step solve applies
      Eigen::CompleteOrthogonalDecomposition<Mat> cod(system_.rows(), system_.cols());
      cod.setThreshold(std::numeric_limits<double>::epsilon() * double(std::max(system_.rows(), system_.cols())));
      cod.compute(system_);
      x = cod.solve(out.tau);
    }
    // the residual check is the caller's (same messages as the Python path); a singular
    // system gives a non-finite residual
    const bool square = system_.rows() == system_.cols();
    out.residual = x.allFinite() && !(square && amplified(max_abs(system_), max_abs(x), max_abs(out.tau)))
                     ? (system_ * x - out.tau).cwiseAbs().maxCoeff()
                     : std::numeric_limits<double>::infinity();
    out.actuator = x.head(na);
    out.closure = x.segment(na, nc_);
    if (nr)
      out.root = x.tail(nr);
    else
      out.root.setZero();
  }

  // ------------------------------------------------------------------ boundary checks
  void ClosedLoopCore::check_vector(const VecRef & x, Eigen::Index n, const char * name) const
  {
    chk::size(x.size(), n, name);
    chk::finite(x, name);
  }

  void ClosedLoopCore::check_indices(const IVecRef & idx, const char * name) const
  {
    chk::indices(idx, model_.nv, name);
  }

  void ClosedLoopCore::check_dynamics_args(
    const VecRef & q, const VecRef & v, const VecRef & a, const IVecRef & actuated, const IVecRef & root) const
  {
    check_vector(q, model_.nq, "q");
    check_vector(v, model_.nv, "v");
    check_vector(a, model_.nv, "a");
    check_indices(actuated, "actuated_v");
    check_indices(root, "root_v");
  }

  void ClosedLoopCore::frame_poses(const RowMatRef & Q, const IVecRef & frames, double * out)
  {
    chk::shape(Q.rows(), Q.cols(), -1, model_.nq, "q");
    chk::indices(frames, model_.nframes, "frames");
    Vec q(model_.nq);
    for (Eigen::Index k = 0; k < Q.rows(); ++k)
    {
      q = Q.row(k).transpose();
      pin::forwardKinematics(model_, data_, q);
      for (Eigen::Index f = 0; f < frames.size(); ++f)
      {
        const pin::FrameIndex id = pin::FrameIndex(frames[f]);
        pin::updateFramePlacement(model_, data_, id);
        const Eigen::Matrix4d m = data_.oMf[id].toHomogeneousMatrix();
        double * o = out + 16 * (k * frames.size() + f);
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b)
            o[4 * a + b] = m(a, b);
      }
    }
  }

  void log3_batch(const double * R, std::int64_t n, double * out)
  {
    for (std::int64_t k = 0; k < n; ++k)
    {
      const Eigen::Matrix3d r = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R + 9 * k);
      Eigen::Map<Eigen::Vector3d>(out + 3 * k) = pin::log3(r);
    }
  }

} // namespace itd_pin_core

// ---------------------------------------------------------------- the C entry (core_entry.hpp)
namespace itd_pin_entry
{
  namespace
  {
    int inverse_dynamics_into(
      void * p, const double * q, const double * v, const double * a, const std::int64_t * actuated,
      std::int64_t n_actuated, const std::int64_t * root, std::int64_t n_root, double tol, double * out,
      std::int64_t n_out, char * message)
    {
      using namespace itd_pin_core;
      auto & core = *static_cast<ClosedLoopCore *>(p);
      try
      {
        const ClosedLoopCore::Busy busy(core);
        const Eigen::Map<const Vec> qm(q, core.nq()), vm(v, core.nv()), am(a, core.nv());
        const Eigen::Map<const IVec> act(actuated, n_actuated), rt(root, n_root);
        Eigen::Map<Vec> o(out, n_out);
        return core.inverse_dynamics_into(qm, vm, am, act, rt, tol, o) ? kSolved : kNotSolved;
      }
      catch (const std::exception & e)
      {
        std::snprintf(message, std::size_t(kMessageSize), "%s", e.what());
        return kError;
      }
    }
  } // namespace

  InverseDynamicsEntry make_entry(void * core)
  {
    const auto & c = *static_cast<itd_pin_core::ClosedLoopCore *>(core);
    return {core, &inverse_dynamics_into, c.nq(), c.nv(), c.n_constraints()};
  }
} // namespace itd_pin_entry
