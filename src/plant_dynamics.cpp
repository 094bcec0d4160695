// The plant's forward dynamics: Pinocchio's constraintDynamics with the loop closures and a
// 6-D root-world constraint whose desired acceleration is the root's prescribed spatial
// acceleration, set on the constraint *data* (pin 4.1 ignores it on the model); see
// itd_pin/simulation/plant.py. Called with plain VectorXd arguments, constraintDynamics links
// the wheel's precompiled instantiation (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION) instead of
// being compiled here; its headers still make this the heaviest translation unit.
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core.hpp"

#include "pinocchio/algorithm/constrained-dynamics.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/rnea.hpp"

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
    // the reduced formulation's work space (acceleration_reduced)
    int formulation = 0; // 0: constraintDynamics (KKT), 1: reduced (Maggi)
    Vec a0, b, c, a, z, delta, af;
    Mat jfree, jd, rhs2, sol2, nmap, mff, mn, mr;
    IVec dep, ind; // the split of the free coordinates (positions in step_.free)
    Eigen::ColPivHouseholderQR<Mat> qr;
    Eigen::PartialPivLU<Mat> lu;
    Eigen::LLT<Mat> llt;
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

  void ClosedLoopCore::set_formulation(int formulation)
  {
    if (!plant_)
      throw chk::CallOrderError("the compiled plant is not set up: call init_plant first");
    chk::count(formulation, 0, 1, "formulation");
    plant_->formulation = formulation;
  }

  int ClosedLoopCore::formulation() const
  {
    return plant_ ? plant_->formulation : 0;
  }

  // Full acceleration for actuator forces (held, minus the friction model's) and the root's
  // spatial acceleration: constraintDynamics, or the reduced formulation (set_formulation).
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
    if (p.formulation == 1)
      return acceleration_reduced(q, v, root_acc);
    p.cds.back().contact_acceleration_desired = pin::Motion(root_acc);
    // plain vectors: the wheel's precompiled instantiation (VectorXd arguments) is linked
    // instead of compiling constraintDynamics here
    p.q = q;
    p.v = v;
    return pin::constraintDynamics(model_, data_, p.q, p.v, p.tau, p.cms, p.cds, p.prox);
  }

  // The same acceleration in reduced coordinates (Maggi's / Kane's form), from Pinocchio's
  // crba and rnea and the closures' Jacobian and drift (closed_loop.cpp): with the root's
  // acceleration prescribed (a_r = root_acc) and f the other v indices,
  //   M a + h = tau + J^T lambda,   J_f a_f + c = 0,   c = J a0 + gamma  (a0: root_acc only),
  // the free coordinates split into n_c dependent ones (d) and dof independent ones (i), J_d
  // invertible: a_f = delta + N z with delta_d = -J_d^-1 c, delta_i = 0 and the null-space
  // map N_d = -J_d^-1 J_i, N_i = I; then
  //   (N^T M_ff N) z = N^T (tau_f - b_f - M_ff delta),   b = rnea(q, v, a0) = M a0 + h,
  // which removes lambda (J_f N = 0). One crba (world convention: it leaves oMi and the
  // joint Jacobians the closure Jacobian is read from), one rnea, an LU of the (n_c, n_c) J_d
  // and a Cholesky of the (dof, dof) reduced mass, in place of the (nv + n_c) KKT system.
  // The split is the column pivots of a QR of J_f, chosen at the first call and again
  // whenever J_d's estimated reciprocal condition falls below 1e-6 (any split gives the
  // same acceleration; a well-conditioned one keeps its rounding small). Full-rank closures
  // only (the plant runs redundant ones in Python). tau: p.tau, filled by acceleration().
  const Vec & ClosedLoopCore::acceleration_reduced(const VecRef & q, const VecRef & v, const VecRef & root_acc)
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size(), d = nf - nc_;
    p.q = q;
    p.v = v;
    p.a0.setZero(model_.nv);
    p.a0.segment<6>(root_v_) = root_acc;
    pin::crba(model_, data_, p.q, pin::Convention::WORLD); // M (upper triangle), oMi, J
    fill_jacobian();
    p.b = pin::rnea(model_, data_, p.q, p.v, p.a0); // M a0 + h; data.v, data.a_gf
    // rnea's accelerations carry gravity (a_gf[0] = -g, carried down the tree): the
    // joints' own spatial accelerations a_i = a_gf_i + oMi^-1 g, what the drift reads
    for (pin::JointIndex j = 1; j < pin::JointIndex(model_.njoints); ++j)
      data_.a[j] = data_.a_gf[j] + data_.oMi[j].actInv(model_.gravity);
    p.c = drift_after_fk(); // J a0 + gamma
    for (int attempt = 0; attempt < 2; ++attempt)
    {
      if (attempt == 1 || p.dep.size() != nc_)
      {
        p.jfree.resize(nc_, nf);
        for (Eigen::Index i = 0; i < nf; ++i)
          p.jfree.col(i) = jac_.col(free[i]);
        p.qr.compute(p.jfree);
        const auto & perm = p.qr.colsPermutation().indices();
        p.dep = perm.head(nc_).cast<std::int64_t>();
        p.ind = perm.tail(d).cast<std::int64_t>();
      }
      p.jd.resize(nc_, nc_);
      p.rhs2.resize(nc_, d + 1);
      for (Eigen::Index k = 0; k < nc_; ++k)
        p.jd.col(k) = jac_.col(free[p.dep[k]]);
      for (Eigen::Index k = 0; k < d; ++k)
        p.rhs2.col(k) = jac_.col(free[p.ind[k]]);
      p.rhs2.col(d) = p.c;
      p.lu.compute(p.jd);
      if (p.lu.rcond() >= 1e-6)
        break;
    }
    p.sol2.noalias() = p.lu.solve(p.rhs2); // [J_d^-1 J_i, J_d^-1 c]
    p.nmap.setZero(nf, d);
    p.delta.setZero(nf);
    for (Eigen::Index k = 0; k < nc_; ++k)
    {
      p.nmap.row(p.dep[k]) = -p.sol2.row(k).head(d);
      p.delta[p.dep[k]] = -p.sol2(k, d);
    }
    for (Eigen::Index k = 0; k < d; ++k)
      p.nmap(p.ind[k], k) = 1.0;
    p.mff.resize(nf, nf);
    for (Eigen::Index j = 0; j < nf; ++j)
      for (Eigen::Index i = 0; i < nf; ++i)
        p.mff(i, j) = free[i] <= free[j] ? data_.M(free[i], free[j]) : data_.M(free[j], free[i]);
    p.af.resize(nf);
    for (Eigen::Index i = 0; i < nf; ++i)
      p.af[i] = p.tau[free[i]] - p.b[free[i]];
    p.af.noalias() -= p.mff * p.delta;
    p.mn.noalias() = p.mff * p.nmap;
    p.mr.noalias() = p.nmap.transpose() * p.mn;
    p.z.noalias() = p.nmap.transpose() * p.af;
    p.llt.compute(p.mr);
    if (p.llt.info() != Eigen::Success)
      p.z.setConstant(std::numeric_limits<double>::quiet_NaN()); // steps() reports it (status 1)
    else
      p.llt.solveInPlace(p.z);
    p.a = p.a0;
    p.af.noalias() = p.nmap * p.z;
    for (Eigen::Index i = 0; i < nf; ++i)
      p.a[free[i]] = p.delta[i] + p.af[i];
    return p.a;
  }
} // namespace itd_pin_core
