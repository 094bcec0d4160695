// The plant's forward dynamics: Pinocchio's constraintDynamics with the loop closures and a
// 6-D root-world constraint whose desired acceleration is the root's prescribed spatial
// acceleration, set on the constraint *data* (pin 4.1 ignores it on the model); see
// itd_pin/simulation/plant.py. Called with plain VectorXd arguments, constraintDynamics links
// the wheel's precompiled instantiation (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION) instead of
// being compiled here; its headers still make this the heaviest translation unit. Long (the
// reduced formulation's splits and their products beside the dynamics they serve, sharing
// PlantState, which no other translation unit sees).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "core.hpp"

#include "pinocchio/algorithm/constrained-dynamics.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/model.hpp"
#include "pinocchio/algorithm/rnea.hpp"

namespace itd_pin_core
{
  // one diagonal block of J_d (a loop-local split): the loop's rows from `row`, its
  // dependent columns (positions in step_.free), the block and its LU
  struct ReducedBlock
  {
    Eigen::Index row = 0;
    IVec cols;
    Mat jd, inv; // the block and its inverse (blocks are small: a loop's 3 or 6 rows)
    Eigen::PartialPivLU<Mat> lu;
    // the independent coordinates (positions in PlantState::ind, ascending) on the loop's
    // kinematic paths, its rows' only structurally non-zero independent columns, and its
    // dependent coordinates' rows of N there: -J_d,b^-1 J(rows, supp) (null_blocks)
    IVec supp;
    RowMat nb;
    // a block-triangular split (choose_split; issue 24, the tower): its first position in
    // PlantState::dep, the earlier blocks whose dependent columns its rows touch (the
    // coordinates below its anchors' common ancestor that other loops' paths also cross),
    // J(its rows, their dependent columns) and their supports' positions in its own
    Eigen::Index off = 0;
    std::vector<int> lower;
    std::vector<Mat> jl;
    std::vector<std::vector<Eigen::Index>> lpos;
    // a chain of loops (chain_of_loops; issue 24, the tower): a 3-D loop's rows of J on the
    // coordinates both its paths cross (below its anchors' common ancestor) are the
    // ancestor's angular velocity times the loop's gap, J(rows, c) = w_c x g, so that its
    // rows of N are K S + E, K = J_d,b^-1 [g]x, E = -J_d,b^-1 J(rows, its independent
    // coordinates on one path) and S (3, dof) the sum of w_c n_c over those coordinates,
    // which the next loop's S extends: S' = T S + U, T = I + sum_r w_r K.row(r) over its rows
    // whose coordinates the next loop's paths share (drow), U = sum_r w_r E.row(r) + the
    // shared independent coordinates' w_c (dind). Structural: drow, sind (positions in ind)
    // and sind_f (in step_.free), ucols (U's columns: sind, then dind), dind_v (v indices);
    // at each factorisation: g, wd (drow's w), wi (dind's), K, E, T, U and the rows nd (3, dof)
    std::vector<int> drow;
    std::vector<Eigen::Index> sind, sind_f, ucols, dind_v;
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    Eigen::Matrix3d k = Eigen::Matrix3d::Zero(), t = Eigen::Matrix3d::Identity();
    Eigen::Matrix<double, 3, Eigen::Dynamic> wd, wi, e, u;
    Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor> nd;
  };

  using Rows3 = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>;

  // one row of N, sparse: the independent coordinates (positions in PlantState::ind) it
  // touches and its values there (an independent coordinate's row: its own, 1)
  struct NullRow
  {
    const Eigen::Index * idx;
    const double * val;
    Eigen::Index n;
  };

  struct PlantState
  {
    pin::RigidConstraintModelVector cms;
    pin::RigidConstraintDataVector cds;
    pin::ProximalSettings prox;
    IVec act;
    // the loops' anchor joints, each once, ascending: the joints whose accelerations the
    // drift reads (drift_after_fk)
    std::vector<pin::JointIndex> anchors;
    Vec viscous, coulomb, tau, q, v;
    double smoothing = 1.0;
    bool friction = false;
    // the reduced formulation's work space (acceleration_reduced)
    int formulation = 0; // 0: constraintDynamics (KKT), 1: reduced (Maggi)
    Vec a0, b, a, z, delta, af;
    Mat jfree, jd, rhs2, sol2, mr, cmat, csol, gram;
    RowMat nmap, mn; // N (n_f, dof) and M_ff N, row by row (mass_times)
    Vec xp, y;
    // the structurally non-zero entries of M_ff above its diagonal, (i, j) positions in
    // step_.free: joints on one path from the root (crba's sparsity)
    std::vector<std::pair<Eigen::Index, Eigen::Index>> mass_pairs;
    bool mass_pairs_ready = false;
    Eigen::LLT<Mat> gram_llt;
    IVec dep, ind; // the split of the free coordinates (positions in step_.free)
    std::vector<ReducedBlock> blocks; // J_d's diagonal blocks (a loop-local split), or none
    // the loop-local split is block lower triangular (a loop's dependent coordinates its
    // own, but on other loops' paths: the tower), not block diagonal
    bool tri = false;
    // the block-triangular split's loops form a chain (chain_of_loops): N, J_d's solve,
    // N^T M_ff N's second half and N^T N from the blocks' K, E, T, U (issue 24, the tower)
    bool chain = false, home_chain = false;
    Rows3 srun, stmp, gacc, gtmp, zacc, wrun, fwd3;
    RowMat xt;
    // a chain's pairs of M_ff in mass_pairs' order, each as (the row of Y it adds to, the
    // shorter row of N it adds, its entry's offset in data_.M): reduced_mass_blocks' Y
    std::vector<Eigen::Index> pair_tgt, pair_src, pair_off;
    bool pair_plan_ready = false;
    Eigen::ColPivHouseholderQR<Mat> qr;
    Eigen::PartialPivLU<Mat> lu;
    Eigen::LLT<Mat> llt;
    // a loop-local split's index (index_split): each free coordinate's row of N (row_block:
    // its block, -1 for an independent one; row_pos: its row in the block, or its position in
    // ind), and the groups of independent coordinates that the blocks' supports and M_ff's
    // pairs couple: N^T M_ff N and N^T N are block diagonal on them, one Cholesky per group
    std::vector<int> row_block;
    std::vector<Eigen::Index> row_pos;
    std::vector<IVec> groups;
    std::vector<Eigen::LLT<Mat>> mass_llts, gram_llts;
    Mat sub, fwd;
    std::vector<NullRow> rows; // N's rows (reduced_mass_blocks on a block-triangular split)
    Vec zs, xfull, rv;
    bool reduced_ok = false; // the reduced mass's Cholesky succeeded (reduced_kinematics)
    bool split_ready = false; // dep, ind (and blocks) chosen (choose_split)
    // the first split chosen (home) and whether a later one replaced it, in which entry: each
    // entry starts from the home split, so that a call's result does not depend on what an
    // earlier call met (a split re-chosen near a singular J_d would otherwise outlive it)
    IVec home_dep, home_ind;
    std::vector<ReducedBlock> home_blocks;
    bool home_ready = false, split_moved = false, home_tri = false;
    std::uint64_t moved_call = 0;
    // the stages' crba on the model without the root joint (init_fixed_root; issue 24, the
    // 10 kHz loop): M_ff, the free columns of J and the anchors' placements in the root's
    // frame, without the root's six columns of crba (fixed_stage: the part at q is its)
    bool fixed_ready = false, fixed_stage = false;
    pin::Model fixed;
    pin::Data fixed_data;
    std::vector<pin::JointIndex> fixed_map; // model_'s joint -> fixed's (the root: 0)
    Vec fixed_q;
    // the q-part's cache (mark_reduced_cache): valid, at which q, in which entry
    bool cache_ok = false;
    Vec cache_q;
    std::uint64_t cache_call = 0;
  };

  namespace
  {
    // N stored and multiplied block by loop (a loop-local split whose independent coordinates
    // fall into more than one group: a fan of loops); where the blocks and M_ff couple them all
    // into one group (the ITD II, the Gough-Stewart: every leg meets the platform), every row
    // of N is dense on them and the dense products are cheaper (J_d still block by loop)
    bool sparse_null(const PlantState & p)
    {
      return !p.blocks.empty() && (p.groups.size() > 1 || p.tri);
    }

    // ------------------------------------ the dense path's small kernels (issue 24, 10 kHz)
    // The same products and sums, in the same order, as the Eigen expressions they replace
    // (results bit for bit), without the per-call dispatch of dynamic-size blocks that cost
    // more than their arithmetic at these sizes (a 3 x 3 block, a row of 6).

    // every block of J_d is 3 x 3 (spherical loops: the ITD II, the Gough-Stewart)
    bool blocks3(const std::vector<ReducedBlock> & blocks)
    {
      for (const ReducedBlock & b : blocks)
        if (b.cols.size() != 3)
          return false;
      return !blocks.empty();
    }

    // x = J_d^-1 r for a block-diagonal J_d of 3 x 3 blocks (blocks3; the dense path,
    // !sparse_null), r (n_c) in the closures' row order, x in p.dep's: each entry
    // (B_i0 r_0 + B_i1 r_1) + B_i2 r_2, the order of Eigen's dynamic-size lazy product
    // (solve_dependent's b.inv * rhs.middleRows)
    void solve_blocks3(const std::vector<ReducedBlock> & blocks, const double * r, double * x)
    {
      for (const ReducedBlock & b : blocks)
      {
        const double * rb = r + b.row;
        const double * inv = b.inv.data(); // column-major 3 x 3
        for (int i = 0; i < 3; ++i)
          x[i] = (inv[i] * rb[0] + inv[i + 3] * rb[1]) + inv[i + 6] * rb[2];
        x += 3;
      }
    }

    // every entry of a finite (allFinite's answer: x * 0 is 0 for a finite x, NaN for an
    // infinite or NaN one, and the sum of zeros is 0), one vectorised sum
    bool all_finite(const Mat & a)
    {
      return std::isfinite((a.array() * 0.0).sum());
    }

    // out = N^T Y for the dense path's N (nmap: its dependent rows dense, each independent
    // coordinate's row a unit row) and Y (n_f, d), both row-major: the dependent rows'
    // n_k^T y_k summed in p.dep's order, then each unit row's y_k on its column's row; the lower
    // triangle formed and mirrored (out is symmetric where Y = M_ff N or N: the reduced
    // mass, N^T N; the Cholesky reads the lower triangle). In place of Eigen's GEMM, whose
    // blocking costs more than these products' arithmetic (d = 6: 21 sums of n_c terms);
    // the same sums in another order (their rounding, 1e-16 relative)
    template<int W>
    void lower_null_gram(const RowMat & n, const RowMat & y, const IVec & dep, const IVec & ind, Mat & out)
    {
      const Eigen::Index d = W > 0 ? W : n.cols();
      out.resize(d, d);
      double acc[W > 0 ? W * W : 1];
      std::vector<double> dyn(W > 0 ? 0 : std::size_t(d * d));
      double * const a = W > 0 ? acc : dyn.data(); // row-major, lower triangle
      for (Eigen::Index i = 0; i < d * d; ++i)
        a[i] = 0.0;
      for (Eigen::Index k = 0; k < dep.size(); ++k)
      {
        const double * nk = n.data() + dep[k] * d;
        const double * yk = y.data() + dep[k] * d;
        for (Eigen::Index r = 0; r < d; ++r)
          for (Eigen::Index c = 0; c <= r; ++c)
            a[r * d + c] += nk[r] * yk[c];
      }
      for (Eigen::Index r = 0; r < d; ++r)
      {
        const double * yk = y.data() + ind[r] * d;
        for (Eigen::Index c = 0; c <= r; ++c)
          out(r, c) = out(c, r) = a[r * d + c] + yk[c];
      }
    }

    void null_gram(const RowMat & n, const RowMat & y, const IVec & dep, const IVec & ind, Mat & out)
    {
      if (n.cols() == 6)
        lower_null_gram<6>(n, y, dep, ind, out);
      else
        lower_null_gram<0>(n, y, dep, ind, out);
    }

    // dst[c] (+)= w src[c], c < n (W: n at compile time, 0: at run time)
    template<int W, bool Add>
    inline void scaled_row(double w, const double * src, double * dst, Eigen::Index n)
    {
      if constexpr (W > 0)
      {
        using Row = Eigen::Matrix<double, 1, W>;
        Eigen::Map<Row> out(dst);
        const Eigen::Map<const Row> in(src);
        if constexpr (Add)
          out += w * in;
        else
          out = w * in;
      }
      else
        for (Eigen::Index c = 0; c < n; ++c)
          dst[c] = Add ? dst[c] + w * src[c] : w * src[c];
    }

    // a chain's blocks: U's columns (sind's, then the dind's chain_of_loops put in ucols), the
    // work matrices sized
    void size_chain(PlantState & p)
    {
      for (ReducedBlock & b : p.blocks)
      {
        std::vector<Eigen::Index> cols(b.sind.begin(), b.sind.end());
        cols.insert(cols.end(), b.ucols.begin(), b.ucols.end());
        b.ucols = cols;
        b.wi.resize(3, Eigen::Index(b.dind_v.size()));
        b.wd.resize(3, Eigen::Index(b.drow.size()));
        b.e.resize(3, Eigen::Index(b.sind.size()));
        b.u.resize(3, Eigen::Index(b.ucols.size()));
      }
    }

    // Whether a block-triangular split's loops form a chain (ReducedBlock's drow ..., set
    // here): every loop 3-D and its block's three rows (no mimic joint: J's columns are v's);
    // the coordinates both paths of loop l cross (its shared ones; the first loop: none that
    // is free) those of loop l - 1 and some of loop l - 1's own (dependent or independent:
    // drow, dind); every free coordinate on one of its paths alone its own dependent one or
    // an independent one (sind). The tower: loop l shares the cranks and couplers below it,
    // loop l - 1's two of them the new ones.
    bool chain_of_loops(
      PlantState & p, const pin::Model & model, const IVec & free, const std::vector<Loop> & loops)
    {
      const Eigen::Index nf = free.size(), d = p.ind.size();
      const std::size_t nl = loops.size();
      if (!p.tri || model.nvExtended != model.nv || p.blocks.size() != nl)
        return false;
      std::vector<Eigen::Index> in_ind(std::size_t(nf), -1);
      for (Eigen::Index k = 0; k < d; ++k)
        in_ind[std::size_t(p.ind[k])] = k;
      std::vector<int> dep_block(std::size_t(nf), -1), dep_row(std::size_t(nf), -1);
      for (std::size_t b = 0; b < nl; ++b)
      {
        if (loops[b].size != 3 || p.blocks[b].cols.size() != 3)
          return false;
        for (int r = 0; r < 3; ++r)
        {
          dep_block[std::size_t(p.blocks[b].cols[r])] = int(b);
          dep_row[std::size_t(p.blocks[b].cols[r])] = r;
        }
      }
      std::vector<char> on1(std::size_t(model.nv)), on2(std::size_t(model.nv)), prev(std::size_t(nf), 0);
      for (std::size_t l = 0; l < nl; ++l)
      {
        ReducedBlock & b = p.blocks[l];
        b.drow.clear();
        b.sind.clear();
        b.sind_f.clear();
        b.ucols.clear();
        b.dind_v.clear();
        for (auto [j0, on] : {std::pair{loops[l].joint1, &on1}, std::pair{loops[l].joint2, &on2}})
        {
          std::fill(on->begin(), on->end(), 0);
          for (pin::JointIndex j = j0; j > 0; j = model.parents[j])
            for (int c = model.idx_vs[j]; c < model.idx_vs[j] + model.nvs[j]; ++c)
              (*on)[std::size_t(c)] = 1;
        }
        for (Eigen::Index i = 0; i < nf; ++i)
        {
          const std::size_t v = std::size_t(free[i]), si = std::size_t(i);
          const bool shared = on1[v] && on2[v];
          if (on1[v] != on2[v])
          {
            if (in_ind[si] >= 0)
            {
              b.sind.push_back(in_ind[si]);
              b.sind_f.push_back(i);
            }
            else if (dep_block[si] != int(l))
              return false; // another loop's dependent coordinate on one path
          }
          if (prev[si] && !shared)
            return false; // not nested
          if (shared && !prev[si])
          {
            if (l == 0)
              return false;
            ReducedBlock & below = p.blocks[l - 1];
            if (in_ind[si] >= 0)
            {
              below.ucols.push_back(in_ind[si]); // after sind's: appended below
              below.dind_v.push_back(free[i]);
            }
            else if (dep_block[si] == int(l) - 1)
              below.drow.push_back(dep_row[si]);
            else
              return false;
          }
          prev[si] = shared;
        }
      }
      size_chain(p);
      return true;
    }

    // out = L r (L: 3 x 3, r: (3, n) row-major), each row one pass over r's rows
    template<typename L>
    void times3(const L & l, const Rows3 & r, Rows3 & out)
    {
      out.resize(3, r.cols());
      for (int i = 0; i < 3; ++i)
        out.row(i) = l(i, 0) * r.row(0) + l(i, 1) * r.row(1) + l(i, 2) * r.row(2);
    }

    // PlantState::pair_tgt, pair_src, pair_off from mass_pairs and the rows of N (p.rows):
    // each pair on its shorter row (the first's where they are as long)
    void plan_pairs(PlantState & p, const IVec & free, Eigen::Index nv)
    {
      p.pair_tgt.clear();
      p.pair_src.clear();
      p.pair_off.clear();
      for (const auto & [i, j] : p.mass_pairs)
      {
        const bool j_shorter = p.rows[std::size_t(j)].n <= p.rows[std::size_t(i)].n;
        p.pair_tgt.push_back(j_shorter ? i : j);
        p.pair_src.push_back(j_shorter ? j : i);
        p.pair_off.push_back(std::min(free[i], free[j]) + std::max(free[i], free[j]) * nv);
      }
      p.pair_plan_ready = true;
    }

    // [x]_x: the matrix of w -> x cross w
    Eigen::Matrix3d skew(const Eigen::Vector3d & x)
    {
      Eigen::Matrix3d m;
      m << 0.0, -x.z(), x.y(), x.z(), 0.0, -x.x(), -x.y(), x.x(), 0.0;
      return m;
    }

    // x += sum_b N_b^T Y_b over a chain's blocks (N_b: block b's rows of N, K_b S_b + E_b;
    // Y_b: (3, d), its row r at yrow(b, r)): sum_b S_b^T Z_b, Z_b = K_b^T Y_b, by Horner's
    // scheme along the chain (S_0 = 0, S_(b+1) = T_b S_b + U_b: sum_a U_a^T G_a with
    // G_a = Z_(a+1) + T_(a+1)^T G_(a+1), G_(last) = 0), and sum_b E_b^T Y_b on E's
    // columns: O(loops x d) multiply-adds, where the rows' supports x d are O(loops^2 x d)
    template<typename YRow>
    void chain_transpose_times(PlantState & p, Eigen::Index d, const YRow & yrow, RowMat & x)
    {
      const int nl = int(p.blocks.size());
      Rows3 &g = p.gacc, &z = p.zacc, &gt = p.gtmp;
      g.setZero(3, d);
      z.resize(3, d);
      const auto z_of = [&](const ReducedBlock & b, int bi) { // z = K^T Y_b
        const Eigen::Map<const Eigen::RowVectorXd> y0(yrow(bi, 0), d), y1(yrow(bi, 1), d), y2(yrow(bi, 2), d);
        for (int r = 0; r < 3; ++r)
          z.row(r) = b.k(0, r) * y0 + b.k(1, r) * y1 + b.k(2, r) * y2;
      };
      for (int a = nl - 2; a >= 0; --a)
      {
        const ReducedBlock & up = p.blocks[std::size_t(a + 1)];
        z_of(up, a + 1);
        times3(up.t.transpose(), g, gt);
        g = gt + z;
        const ReducedBlock & b = p.blocks[std::size_t(a)];
        for (Eigen::Index c = 0; c < b.u.cols(); ++c)
          x.row(b.ucols[std::size_t(c)]).noalias() += b.u.col(c).transpose() * g;
      }
      for (int bi = 0; bi < nl; ++bi)
      {
        const ReducedBlock & b = p.blocks[std::size_t(bi)];
        const Eigen::Map<const Eigen::RowVectorXd> y0(yrow(bi, 0), d), y1(yrow(bi, 1), d), y2(yrow(bi, 2), d);
        for (Eigen::Index c = 0; c < b.e.cols(); ++c)
          x.row(b.sind[std::size_t(c)]) += b.e(0, c) * y0 + b.e(1, c) * y1 + b.e(2, c) * y2;
      }
    }
  } // namespace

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
    for (const Loop & l : loops_)
      for (const pin::JointIndex j : {l.joint1, l.joint2})
        if (j > 0) // the universe's acceleration is rnea's own (zero)
          p->anchors.push_back(j);
    std::sort(p->anchors.begin(), p->anchors.end());
    p->anchors.erase(std::unique(p->anchors.begin(), p->anchors.end()), p->anchors.end());
    pin::initConstraintDynamics(model_, data_, p->cms, p->cds);
    init_fixed_root(*p, root_joint);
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

  // The model without the root joint, for the reduced form's stages (PlantState::fixed): where
  // the root is a child of the universe placed at the identity, its coordinates first, every
  // other joint below it, every loop 3-D on joints other than the universe and no mimic
  // joint. Locked at the identity (pin::neutral's free flyer), its joints are model_'s below
  // the root with the same placements; crba on it is the full model's M_ff (M's free block
  // does not depend on the root's pose) and its Jacobian the free columns in the root's frame.
  void ClosedLoopCore::init_fixed_root(PlantState & p, int root_joint)
  {
    const pin::SE3 & placement = model_.jointPlacements[std::size_t(root_joint)];
    // a free flyer (its q[3..6] read as the quaternion that rotates gravity into the root's
    // frame; a composite joint of the same sizes is not one)
    bool ok = model_.joints[std::size_t(root_joint)].shortname() == "JointModelFreeFlyer"
              && model_.parents[std::size_t(root_joint)] == 0 && model_.idx_qs[root_joint] == 0
              && model_.idx_vs[root_joint] == 0 && model_.nvExtended == model_.nv
              && (placement.rotation().array() == Eigen::Matrix3d::Identity().array()).all()
              && (placement.translation().array() == 0.0).all();
    for (int j = 1; j < model_.njoints && ok; ++j)
      ok = j == root_joint || (model_.supports[std::size_t(j)].size() > 2 && model_.supports[std::size_t(j)][1] == pin::JointIndex(root_joint));
    for (const Loop & l : loops_)
      ok = ok && l.size == 3 && l.joint1 > 0 && l.joint2 > 0;
    if (!ok)
      return;
    try
    {
      pin::buildReducedModel(model_, std::vector<pin::JointIndex>{pin::JointIndex(root_joint)}, pin::neutral(model_), p.fixed);
    }
    catch (const std::exception &)
    {
      return; // the full model's crba at every stage
    }
    p.fixed_map.assign(std::size_t(model_.njoints), 0);
    for (int j = 1; j < model_.njoints && ok; ++j)
    {
      if (j == root_joint)
        continue;
      const pin::JointIndex k = p.fixed.getJointId(model_.names[std::size_t(j)]);
      ok = k < pin::JointIndex(p.fixed.njoints) && p.fixed.idx_vs[k] == model_.idx_vs[j] - 6
           && p.fixed.idx_qs[k] == model_.idx_qs[j] - 7;
      p.fixed_map[std::size_t(j)] = k;
    }
    if (!ok || p.fixed.nv != model_.nv - 6)
      return;
    p.fixed_data = pin::Data(p.fixed);
    p.fixed_ready = true;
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

  int ClosedLoopCore::reduced_split() const
  {
    if (!plant_ || !plant_->split_ready)
      return 0;
    return plant_->blocks.empty() ? 1 : plant_->tri ? 3 : 2;
  }

  bool ClosedLoopCore::reduced_chain() const
  {
    return plant_ && plant_->split_ready && plant_->chain;
  }

  bool ClosedLoopCore::reduced_fixed_root() const
  {
    return plant_ && plant_->fixed_ready;
  }

  // Full acceleration for actuator forces (held, minus the friction model's) and the root's
  // spatial acceleration: constraintDynamics, or the reduced formulation (set_formulation).
  const Vec & ClosedLoopCore::acceleration(
    const VecRef & q, const VecRef & v, const VecRef & forces, const VecRef & root_acc)
  {
    PlantState & p = *plant_;
    fill_tau(v, forces);
    if (p.formulation == 1)
    {
      reduced_kinematics(q);
      return reduced_acceleration(v, root_acc);
    }
    p.cds.back().contact_acceleration_desired = pin::Motion(root_acc);
    // plain vectors: the wheel's precompiled instantiation (VectorXd arguments) is linked
    // instead of compiling constraintDynamics here
    p.q = q;
    p.v = v;
    return pin::constraintDynamics(model_, data_, p.q, p.v, p.tau, p.cms, p.cds, p.prox);
  }

  // a Runge-Kutta stage's acceleration (steps()): the reduced form's part at q without J's
  // root columns (a stage reads the free ones alone: J_d, N; the drift is rnea's), the same
  // acceleration bit for bit; a later stage's (not first) from crba on the model without the
  // root (PlantState::fixed: the same acceleration to rounding). A first stage keeps the full
  // model's, as the part its predecessor's velocity completion kept (take_reduced_cache) has
  // it: a step's result does not depend on whether the kept part served it.
  const Vec & ClosedLoopCore::stage_acceleration(
    const VecRef & q, const VecRef & v, const VecRef & forces, const VecRef & root_acc, bool first)
  {
    PlantState & p = *plant_;
    if (p.formulation != 1)
      return acceleration(q, v, forces, root_acc);
    fill_tau(v, forces);
    reduced_kinematics(q, false, !first);
    return reduced_acceleration(v, root_acc);
  }


  // the joint torques of the actuator forces less the friction model's, into p.tau
  void ClosedLoopCore::fill_tau(const VecRef & v, const VecRef & forces)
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
  // joint Jacobians the closure Jacobian is read from), one rnea, J_d factored (block by
  // block where the split is loop-local: choose_split) and a Cholesky of the (dof, dof)
  // reduced mass, in place of the (nv + n_c) KKT system. The split is chosen at the first
  // call and again whenever J_d's estimated reciprocal condition falls below 1e-6 (any
  // split gives the same acceleration; a well-conditioned one keeps its rounding small).
  // Full-rank closures only (the plant runs redundant ones in Python). Two parts:
  // reduced_kinematics (q only) and reduced_acceleration (v, the forces, the root's
  // acceleration), so that a step reuses the first.
  // The reduced formulation's split of the free coordinates (positions in step_.free) into
  // n_c dependent ones (d) and dof independent ones (i), J_d invertible.
  // Loop-local split (blocks): each loop's dependent columns taken among the free coordinates
  // that no other loop's kinematic path moves (its own branch: an ITD leg's slider and strut
  // joints), the column pivots of a QR of its rows there; J_d is then block diagonal, one
  // (size, size) block per loop, factored block by block. Where a loop has fewer local
  // coordinates than rows, or a block is ill-conditioned, the global split: the column pivots
  // of a QR of the whole J_f, one dense LU.
  bool ClosedLoopCore::choose_split(bool local)
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size(), d = nf - nc_;
    std::vector<int> owner(std::size_t(model_.nv), -1); // the loop whose path moves v index, -2: several
    const int nl = int(loops_.size());
    for (int l = 0; l < nl && local; ++l)
      for (pin::JointIndex j0 : {loops_[l].joint1, loops_[l].joint2})
        for (pin::JointIndex j = j0; j > 0; j = model_.parents[j])
          for (int c = model_.idx_vs[j]; c < model_.idx_vs[j] + model_.nvs[j]; ++c)
            owner[std::size_t(c)] = owner[std::size_t(c)] == -1 || owner[std::size_t(c)] == l ? l : -2;
    p.blocks.clear();
    p.tri = false;
    p.chain = false;
    p.dep.resize(nc_);
    std::vector<char> is_dep(std::size_t(nf), 0);
    if (local)
    {
      // block diagonal where every loop has as many coordinates of its own as rows; else
      // block triangular: each loop's dependent columns among the coordinates on one of its
      // two paths alone (below its anchors' common ancestor; the tower's loops: their own
      // crank, coupler and rocker joints, which the loops above them also ride on), not
      // taken by an earlier loop, the loops in order
      bool diagonal = true;
      for (int l = 0; l < nl && diagonal; ++l)
      {
        Eigen::Index own = 0;
        for (Eigen::Index i = 0; i < nf; ++i)
          own += owner[std::size_t(free[i])] == l;
        diagonal = own >= loops_[l].size;
      }
      std::vector<char> path1(std::size_t(model_.nv)), path2(std::size_t(model_.nv));
      Eigen::Index row = 0, k = 0;
      for (int l = 0; l < nl; ++l)
      {
        const int m = loops_[l].size;
        if (!diagonal)
          for (auto [j0, on] : {std::pair{loops_[l].joint1, &path1}, std::pair{loops_[l].joint2, &path2}})
          {
            std::fill(on->begin(), on->end(), 0);
            for (pin::JointIndex j = j0; j > 0; j = model_.parents[j])
              for (int c = model_.idx_vs[j]; c < model_.idx_vs[j] + model_.nvs[j]; ++c)
                (*on)[std::size_t(c)] = 1;
          }
        std::vector<Eigen::Index> cand;
        for (Eigen::Index i = 0; i < nf; ++i)
          if (
            diagonal ? owner[std::size_t(free[i])] == l
                     : !is_dep[std::size_t(i)] && path1[std::size_t(free[i])] != path2[std::size_t(free[i])])
            cand.push_back(i);
        if (Eigen::Index(cand.size()) < m)
          return choose_split(false);
        Mat sub(m, Eigen::Index(cand.size()));
        for (Eigen::Index c = 0; c < sub.cols(); ++c)
          sub.col(c) = jac_.block(row, free[cand[std::size_t(c)]], m, 1);
        const Eigen::ColPivHouseholderQR<Mat> qr(sub);
        ReducedBlock b;
        b.row = row;
        b.off = k;
        b.cols.resize(m);
        for (int c = 0; c < m; ++c)
        {
          b.cols[c] = cand[std::size_t(qr.colsPermutation().indices()[c])];
          p.dep[k++] = b.cols[c];
          is_dep[std::size_t(b.cols[c])] = 1;
        }
        p.blocks.push_back(std::move(b));
        row += m;
      }
      if (!diagonal)
      {
        // J_d's block (l, l') is non-zero where loop l's paths cross loop l''s dependent
        // coordinates: only below the diagonal (l' < l), or the global split
        std::vector<char> on(std::size_t(model_.nv));
        for (int l = 0; l < nl; ++l)
        {
          std::fill(on.begin(), on.end(), 0);
          for (const std::int64_t c : loop_cols_[std::size_t(l)])
            on[std::size_t(c)] = 1;
          ReducedBlock & b = p.blocks[std::size_t(l)];
          for (int o = 0; o < nl; ++o)
          {
            const IVec & cols = p.blocks[std::size_t(o)].cols;
            bool touches = false;
            for (Eigen::Index c = 0; c < cols.size(); ++c)
              touches = touches || (o != l && on[std::size_t(free[cols[c]])]);
            if (touches && o > l)
              return choose_split(false);
            if (touches)
              b.lower.push_back(o);
          }
          b.jl.resize(b.lower.size());
        }
        p.tri = true;
      }
    }
    else
    {
      p.jfree.resize(nc_, nf);
      for (Eigen::Index i = 0; i < nf; ++i)
        p.jfree.col(i) = jac_.col(free[i]);
      p.qr.compute(p.jfree);
      const auto & perm = p.qr.colsPermutation().indices();
      for (Eigen::Index k = 0; k < nc_; ++k)
      {
        p.dep[k] = perm[k];
        is_dep[std::size_t(perm[k])] = 1;
      }
    }
    p.ind.resize(d);
    for (Eigen::Index i = 0, k = 0; i < nf; ++i)
      if (!is_dep[std::size_t(i)])
        p.ind[k++] = i;
    if (p.tri)
    {
      // the independent coordinates ordered by the first loop whose paths cross them (the
      // tower: loop by loop), so that each block's support (its own and its lower blocks')
      // is a contiguous range (null_row's rows, multiplied as segments)
      std::vector<int> first(std::size_t(model_.nv), nl);
      for (int l = nl - 1; l >= 0; --l)
        for (const std::int64_t c : loop_cols_[std::size_t(l)])
          first[std::size_t(c)] = l;
      std::stable_sort(p.ind.data(), p.ind.data() + d, [&](Eigen::Index a, Eigen::Index b) {
        return first[std::size_t(free[a])] < first[std::size_t(free[b])];
      });
    }
    if (local)
      index_split();
    p.chain = p.tri && chain_of_loops(p, model_, free, loops_);
    p.split_ready = true;
    if (!p.home_ready)
    {
      p.home_dep = p.dep;
      p.home_ind = p.ind;
      p.home_blocks = p.blocks;
      p.home_tri = p.tri;
      p.home_chain = p.chain;
      p.home_ready = true;
    }
    else
    {
      p.split_moved = true;
      p.moved_call = calls_;
    }
    return local;
  }

  // J_d's factorisation at the current jac_ (blocks or dense); its estimated reciprocal
  // condition (the blocks' smallest)
  double ClosedLoopCore::factor_dependent()
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    double rcond = std::numeric_limits<double>::infinity();
    if (!p.blocks.empty())
    {
      for (ReducedBlock & b : p.blocks)
      {
        const Eigen::Index m = b.cols.size();
        // the block's reciprocal condition in the 1-norm, from its inverse (exact, not
        // an estimate); non-finite (singular): 0
        double rc;
        if (m == 3) // closed form, in fixed size (issue 24: the 10 kHz loop)
        {
          Eigen::Matrix3d jd;
          for (int c = 0; c < 3; ++c)
            jd.col(c) = jac_.block<3, 1>(b.row, free[b.cols[c]]);
          const Eigen::Matrix3d inv = jd.inverse();
          b.jd = jd;
          b.inv = inv;
          rc = 1.0 / (jd.cwiseAbs().colwise().sum().maxCoeff() * inv.cwiseAbs().colwise().sum().maxCoeff());
        }
        else
        {
          b.jd.resize(m, m);
          for (Eigen::Index c = 0; c < m; ++c)
            b.jd.col(c) = jac_.block(b.row, free[b.cols[c]], m, 1);
          b.lu.compute(b.jd);
          b.inv = b.lu.inverse();
          rc = 1.0 / (b.jd.cwiseAbs().colwise().sum().maxCoeff() * b.inv.cwiseAbs().colwise().sum().maxCoeff());
        }
        rcond = std::min(rcond, rc >= 0.0 ? rc : 0.0);
        if (p.chain)
        {
          // the loop's gap and the world angular axes of the coordinates it hands the next
          // loop (data_.J: crba's or computeJointJacobians' at this q; the gap as fill_jacobian's)
          const Loop & l = loops_[std::size_t(&b - p.blocks.data())];
          b.g = data_.oMi[l.joint1].act(l.placement1.translation())
                - data_.oMi[l.joint2].act(l.placement2.translation());
          for (Eigen::Index c = 0; c < b.wd.cols(); ++c)
            b.wd.col(c) = data_.J.col(free[b.cols[b.drow[std::size_t(c)]]]).tail<3>();
          for (Eigen::Index c = 0; c < b.wi.cols(); ++c)
            b.wi.col(c) = data_.J.col(b.dind_v[std::size_t(c)]).tail<3>();
          continue;
        }
        // a block-triangular split: J(its rows, the earlier blocks' dependent columns) (the
        // split's conditioning read from the diagonal blocks, which alone decide J_d's rank)
        for (std::size_t t = 0; t < b.lower.size(); ++t)
        {
          const IVec & cols = p.blocks[std::size_t(b.lower[t])].cols;
          b.jl[t].resize(m, cols.size());
          for (Eigen::Index c = 0; c < cols.size(); ++c)
            b.jl[t].col(c) = jac_.block(b.row, free[cols[c]], m, 1);
        }
      }
      return rcond;
    }
    p.jd.resize(nc_, nc_);
    for (Eigen::Index k = 0; k < nc_; ++k)
      p.jd.col(k) = jac_.col(free[p.dep[k]]);
    p.lu.compute(p.jd);
    return p.lu.rcond();
  }

  // x = J_d^-1 rhs (rhs: (n_c, k), rows in the closures' order; x rows in p.dep's order)
  void ClosedLoopCore::solve_dependent(const Mat & rhs, Mat & x)
  {
    PlantState & p = *plant_;
    if (p.blocks.empty())
    {
      x.noalias() = p.lu.solve(rhs);
      return;
    }
    x.resize(rhs.rows(), rhs.cols());
    if (p.chain)
    {
      // a chain: J(loop l's rows, the loops' below dependent coordinates) x = -[g]x w, w the
      // sum of w_c x_c over those it shares, handed up the chain (ReducedBlock)
      const Eigen::Index k = rhs.cols();
      p.wrun.setZero(3, k);
      for (const ReducedBlock & b : p.blocks)
      {
        p.fwd3 = rhs.middleRows(b.row, 3);
        p.fwd3.noalias() += skew(b.g) * p.wrun;
        x.middleRows(b.off, 3).noalias() = Eigen::Map<const Eigen::Matrix3d>(b.inv.data()) * p.fwd3;
        for (Eigen::Index c = 0; c < b.wd.cols(); ++c)
          p.wrun.noalias() += b.wd.col(c) * x.row(b.off + b.drow[std::size_t(c)]);
      }
      return;
    }
    Eigen::Index k = 0;
    for (ReducedBlock & b : p.blocks)
    {
      const Eigen::Index m = b.cols.size();
      if (b.lower.empty())
        x.middleRows(k, m).noalias() = b.inv * rhs.middleRows(b.row, m);
      else
      {
        // block forward substitution: x_l = J_ll^-1 (rhs_l - sum_(l' < l) J_ll' x_l')
        p.fwd = rhs.middleRows(b.row, m);
        for (std::size_t t = 0; t < b.lower.size(); ++t)
        {
          const ReducedBlock & o = p.blocks[std::size_t(b.lower[t])];
          p.fwd.noalias() -= b.jl[t] * x.middleRows(o.off, o.cols.size());
        }
        x.middleRows(k, m).noalias() = b.inv * p.fwd;
      }
      k += m;
    }
  }

  // The q-dependent part of the reduced form at q: crba (world convention: M's upper
  // triangle, oMi and the joint Jacobians), the closure Jacobian, J_d factored, the null-space
  // map N and the reduced mass N^T M_ff N, Cholesky-factored. Nothing in it depends on v, the
  // forces or the root's acceleration: a step computes it once per stage configuration, and
  // the velocity completion's (at the step's end state) serves the next step's first stage.
  void ClosedLoopCore::reduced_kinematics(const VecRef & q, bool root_columns, bool fixed_root)
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size(), d = nf - nc_;
    p.cache_ok = false; // overwritten: no longer the marked state's
    p.q = q;
    // a stage on the dense path: crba on the model without the root (PlantState::fixed)
    p.fixed_stage = fixed_root && !root_columns && p.fixed_ready && p.split_ready && !sparse_null(p);
    if (p.fixed_stage)
    {
      p.fixed_q = q.tail(model_.nq - 7);
      pin::crba(p.fixed, p.fixed_data, p.fixed_q, pin::Convention::WORLD);
      fill_jacobian_from(p.fixed, p.fixed_data, p.fixed_map);
    }
    else
    {
      pin::crba(model_, data_, p.q, pin::Convention::WORLD); // M (upper triangle), oMi, J
      // a stage's: the 3-D loops' root columns zero (their anchors' paths stop below the root)
      fill_jacobian(root_columns ? pin::JointIndex(0) : pin::JointIndex(root_joint_));
    }
    if (!all_finite(jac_))
    {
      // a non-finite state (NaN q, or a stage after a NaN acceleration): no new split, which
      // would outlive this call and change later calls' rounding; the stage's acceleration
      // is NaN (reduced_acceleration), which steps() reports
      p.reduced_ok = false;
      return;
    }
    if (p.split_moved && p.moved_call != calls_) // re-chosen in an earlier entry: home again
    {
      p.dep = p.home_dep;
      p.ind = p.home_ind;
      p.blocks = p.home_blocks;
      p.tri = p.home_tri;
      p.chain = p.home_chain;
      p.split_moved = false;
      if (!p.blocks.empty())
        index_split();
    }
    if (!p.split_ready)
      choose_split(true);
    if (!(factor_dependent() >= 1e-6))
    {
      choose_split(!p.blocks.empty()); // new pivots on the same split kind, then the global one
      if (!(factor_dependent() >= 1e-6) && !p.blocks.empty())
      {
        choose_split(false);
        factor_dependent();
      }
    }
    if (sparse_null(p))
    {
      // a loop-local split: N stored and multiplied block by loop (issue 24: the closures'
      // sparsity), its reduced mass one Cholesky per group
      null_blocks();
      reduced_mass_blocks();
      return;
    }
    if (blocks3(p.blocks)) // J_d^-1 J_i, column by column from jac_'s
    {
      p.sol2.resize(nc_, d);
      for (Eigen::Index k = 0; k < d; ++k)
        solve_blocks3(p.blocks, jac_.col(free[p.ind[k]]).data(), p.sol2.col(k).data());
    }
    else
    {
      p.rhs2.resize(nc_, d);
      for (Eigen::Index k = 0; k < d; ++k)
        p.rhs2.col(k) = jac_.col(free[p.ind[k]]);
      solve_dependent(p.rhs2, p.sol2); // J_d^-1 J_i
    }
    p.nmap.setZero(nf, d);
    for (Eigen::Index k = 0; k < nc_; ++k)
      p.nmap.row(p.dep[k]) = -p.sol2.row(k);
    for (Eigen::Index k = 0; k < d; ++k)
      p.nmap(p.ind[k], k) = 1.0;
    mass_times(p.nmap, p.mn); // M_ff N on crba's sparsity
    null_gram(p.nmap, p.mn, p.dep, p.ind, p.mr); // N^T M_ff N
    p.llt.compute(p.mr);
    p.reduced_ok = p.llt.info() == Eigen::Success;
  }

  void ClosedLoopCore::mark_reduced_cache(const Vec & q)
  {
    PlantState & p = *plant_;
    p.cache_ok = true;
    p.cache_q = q;
    p.cache_call = calls_;
  }

  // the kept q-part serves q: marked at this q (bit for bit) in this entry or the one
  // before it, nothing run between (an entry in between moves data_ and jac_); taken: the
  // caller's stage is its only use (what runs after it moves data_)
  bool ClosedLoopCore::take_reduced_cache(const Vec & q)
  {
    PlantState & p = *plant_;
    const bool ok = p.cache_ok && calls_ - p.cache_call <= 1 && !(p.split_moved && p.moved_call != calls_)
                    && p.cache_q.size() == q.size()
                    && std::memcmp(q.data(), p.cache_q.data(), sizeof(double) * std::size_t(q.size())) == 0;
    p.cache_ok = false;
    return ok;
  }

  // the structurally non-zero entries of M_ff above its diagonal (PlantState::mass_pairs),
  // found once: M(i, j) is zero unless the joints of i and j lie on one path from the root
  // (an ITD leg's joints meet only their own leg's)
  void ClosedLoopCore::ensure_mass_pairs()
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size();
    if (!p.mass_pairs_ready)
    {
      std::vector<int> joint_of(std::size_t(model_.nv), 0);
      for (int j = 1; j < model_.njoints; ++j)
        for (int c = model_.idx_vs[j]; c < model_.idx_vs[j] + model_.nvs[j]; ++c)
          joint_of[std::size_t(c)] = j;
      const auto above = [this](pin::JointIndex a, pin::JointIndex b) { // a on b's path
        const auto & s = model_.supports[b];
        return std::find(s.begin(), s.end(), a) != s.end();
      };
      p.mass_pairs.clear();
      for (Eigen::Index i = 0; i < nf; ++i)
        for (Eigen::Index j = i + 1; j < nf; ++j)
        {
          const auto ji = pin::JointIndex(joint_of[std::size_t(free[i])]);
          const auto jj = pin::JointIndex(joint_of[std::size_t(free[j])]);
          if (ji == jj || above(ji, jj) || above(jj, ji))
            p.mass_pairs.emplace_back(i, j);
        }
      p.mass_pairs_ready = true;
    }
  }

  // y = M_ff x (x: (n_f, k), rows in step_.free's order) from crba's upper triangle, on its
  // sparsity (mass_pairs)
  template<typename X, typename Y>
  void ClosedLoopCore::mass_times(const X & x, Y & y)
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size();
    ensure_mass_pairs();
    // rows contiguous (a row-major matrix or a vector): y.row(i) = M_ii x.row(i), then
    // y.row(i) += M_ij x.row(j), y.row(j) += M_ij x.row(i) per pair, element by element
    static_assert(
      (X::IsRowMajor || X::ColsAtCompileTime == 1) && (Y::IsRowMajor || Y::ColsAtCompileTime == 1),
      "mass_times: rows must be contiguous");
    const Eigen::Index w = x.cols();
    y.resize(nf, w);
    const double * xd = x.data();
    double * yd = y.data();
    // M_ff: the full model's crba's, or the model without the root's (a stage: v index - 6)
    const Mat & M = p.fixed_stage ? p.fixed_data.M : data_.M;
    const Eigen::Index off = p.fixed_stage ? 6 : 0;
    const auto run = [&](auto width) {
      constexpr int W = decltype(width)::value;
      for (Eigen::Index i = 0; i < nf; ++i)
        scaled_row<W, false>(M(free[i] - off, free[i] - off), xd + i * w, yd + i * w, w);
      for (const auto & [i, j] : p.mass_pairs)
      {
        const double m = free[i] <= free[j] ? M(free[i] - off, free[j] - off) : M(free[j] - off, free[i] - off);
        scaled_row<W, true>(m, xd + j * w, yd + i * w, w);
        scaled_row<W, true>(m, xd + i * w, yd + j * w, w);
      }
    };
    if (w == 6) // N's columns on a six-DOF robot (the ITD II, the Gough-Stewart)
      run(std::integral_constant<int, 6>());
    else if (w == 1)
      run(std::integral_constant<int, 1>());
    else
      run(std::integral_constant<int, 0>());
  }

  // ------------------------------------------- a loop-local split's N, block by loop
  // (issue 24: the reduced step's cost following the closures' sparsity). Each loop's
  // dependent coordinates are its own (choose_split), so its rows of N_d = -J_d^-1 J_i are
  // its block's inverse times its rows of J on the independent coordinates its kinematic
  // paths move (the block's support): N is stored as those (size, support) blocks and the
  // independent coordinates' unit rows, and N^T M_ff N, N^T N, N^T x and N z are sums over
  // its rows' supports (on a fan of loops, each on its own joints, O(loops) flops).

  // the split's index (PlantState::row_block, row_pos, groups) and the blocks' supports:
  // after choose_split's loop-local split, or the home split restored
  void ClosedLoopCore::index_split()
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size(), d = p.ind.size();
    ensure_mass_pairs();
    p.pair_plan_ready = false; // the rows' supports are chosen again below
    p.row_block.assign(std::size_t(nf), -1);
    p.row_pos.assign(std::size_t(nf), 0);
    std::vector<Eigen::Index> of_v(std::size_t(model_.nv), -1); // v index -> position in ind
    for (Eigen::Index k = 0; k < d; ++k)
    {
      p.row_pos[std::size_t(p.ind[k])] = k;
      of_v[std::size_t(free[p.ind[k]])] = k;
    }
    std::vector<Eigen::Index> parent(static_cast<std::size_t>(d));
    for (Eigen::Index k = 0; k < d; ++k)
      parent[std::size_t(k)] = k;
    const auto find = [&parent](Eigen::Index k) {
      while (parent[std::size_t(k)] != k)
        k = parent[std::size_t(k)] = parent[std::size_t(parent[std::size_t(k)])];
      return k;
    };
    const auto unite = [&](Eigen::Index a, Eigen::Index b) {
      a = find(a);
      b = find(b);
      if (a != b)
        parent[std::size_t(std::max(a, b))] = std::min(a, b);
    };
    for (std::size_t b = 0; b < p.blocks.size(); ++b) // one block per loop, in the loops' order
    {
      ReducedBlock & blk = p.blocks[b];
      for (Eigen::Index r = 0; r < blk.cols.size(); ++r)
      {
        p.row_block[std::size_t(blk.cols[r])] = int(b);
        p.row_pos[std::size_t(blk.cols[r])] = r;
      }
      std::vector<Eigen::Index> supp;
      for (const std::int64_t c : loop_cols_[b])
        if (of_v[std::size_t(c)] >= 0)
          supp.push_back(of_v[std::size_t(c)]);
      // a block-triangular split: its rows of N also reach the earlier blocks' supports
      // (N_l = -J_ll^-1 (J_l,i + sum_(l' < l) J_ll' N_l'))
      for (const int o : blk.lower)
        for (const Eigen::Index c : p.blocks[std::size_t(o)].supp)
          supp.push_back(c);
      std::sort(supp.begin(), supp.end());
      supp.erase(std::unique(supp.begin(), supp.end()), supp.end());
      blk.lpos.resize(blk.lower.size());
      for (std::size_t t = 0; t < blk.lower.size(); ++t)
      {
        const IVec & os = p.blocks[std::size_t(blk.lower[t])].supp;
        blk.lpos[t].resize(std::size_t(os.size()));
        for (Eigen::Index c = 0; c < os.size(); ++c)
          blk.lpos[t][std::size_t(c)] = std::lower_bound(supp.begin(), supp.end(), os[c]) - supp.begin();
      }
      blk.supp.resize(Eigen::Index(supp.size()));
      for (std::size_t c = 0; c < supp.size(); ++c)
      {
        blk.supp[Eigen::Index(c)] = supp[c];
        unite(supp[0], supp[c]);
      }
    }
    const auto first = [&p](Eigen::Index i) -> Eigen::Index { // one coordinate of n_i's support
      const int b = p.row_block[std::size_t(i)];
      if (b < 0)
        return p.row_pos[std::size_t(i)];
      return p.blocks[std::size_t(b)].supp.size() ? p.blocks[std::size_t(b)].supp[0] : -1;
    };
    for (const auto & [i, j] : p.mass_pairs)
      if (first(i) >= 0 && first(j) >= 0)
        unite(first(i), first(j));
    p.groups.clear();
    std::vector<Eigen::Index> group_of(std::size_t(d), -1);
    std::vector<std::vector<Eigen::Index>> members;
    for (Eigen::Index k = 0; k < d; ++k)
    {
      const Eigen::Index root = find(k);
      if (group_of[std::size_t(root)] < 0)
      {
        group_of[std::size_t(root)] = Eigen::Index(members.size());
        members.emplace_back();
      }
      members[std::size_t(group_of[std::size_t(root)])].push_back(k);
    }
    for (const auto & m : members)
    {
      IVec g(Eigen::Index(m.size()));
      for (std::size_t c = 0; c < m.size(); ++c)
        g[Eigen::Index(c)] = m[c];
      p.groups.push_back(std::move(g));
    }
  }

  namespace
  {
    // free coordinate i's row of N (after index_split and null_blocks)
    NullRow null_row(const PlantState & p, Eigen::Index i)
    {
      static const double one = 1.0;
      const int b = p.row_block[std::size_t(i)];
      if (b < 0)
        return {&p.row_pos[std::size_t(i)], &one, 1};
      const ReducedBlock & blk = p.blocks[std::size_t(b)];
      return {blk.supp.data(), blk.nb.row(p.row_pos[std::size_t(i)]).data(), blk.supp.size()};
    }

    // the row's support is one range of independent coordinates
    bool contiguous(const NullRow & r)
    {
      return r.n > 0 && r.idx[r.n - 1] - r.idx[0] + 1 == r.n;
    }

    // out += w n_a n_b^T on the rows' supports
    void add_outer(Mat & out, double w, const NullRow & a, const NullRow & b)
    {
      for (Eigen::Index s = 0; s < a.n; ++s)
      {
        const double ws = w * a.val[s];
        for (Eigen::Index t = 0; t < b.n; ++t)
          out(a.idx[s], b.idx[t]) += ws * b.val[t];
      }
    }
  } // namespace

  // each block's rows of N at the current jac_ and factorisation (factor_dependent):
  // -J_d,b^-1 J(rows, support)
  void ClosedLoopCore::null_blocks()
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    if (p.chain)
    {
      // a chain: loop l's rows K S + E with S handed up the chain (ReducedBlock), O(loops x
      // dof) in place of the forward substitution's O(loops^2 x dof)
      const Eigen::Index d = p.ind.size();
      p.srun.setZero(3, d);
      for (ReducedBlock & b : p.blocks)
      {
        const Eigen::Map<const Eigen::Matrix3d> inv(b.inv.data());
        b.k.noalias() = inv * skew(b.g);
        times3(b.k, p.srun, p.stmp);
        b.nd = p.stmp;
        for (Eigen::Index c = 0; c < b.e.cols(); ++c)
        {
          b.e.col(c) = -(inv * jac_.block<3, 1>(b.row, free[b.sind_f[std::size_t(c)]]));
          b.nd.col(b.sind[std::size_t(c)]) += b.e.col(c);
        }
        const Eigen::Index ns = b.supp.size();
        if (ns > 0 && b.supp[ns - 1] - b.supp[0] + 1 == ns)
          b.nb = b.nd.middleCols(b.supp[0], ns);
        else
        {
          b.nb.resize(3, ns);
          for (Eigen::Index c = 0; c < ns; ++c)
            b.nb.col(c) = b.nd.col(b.supp[c]);
        }
        // the next loop's S = T S + U
        b.t.setIdentity();
        b.u.setZero();
        for (Eigen::Index r = 0; r < b.wd.cols(); ++r)
        {
          const int row = b.drow[std::size_t(r)];
          b.t.noalias() += b.wd.col(r) * b.k.row(row);
          for (Eigen::Index c = 0; c < b.e.cols(); ++c)
            b.u.col(c) += b.wd.col(r) * b.e(row, c);
        }
        b.u.rightCols(b.wi.cols()) += b.wi;
        times3(b.t, p.srun, p.stmp);
        p.srun = p.stmp;
        for (Eigen::Index c = 0; c < b.u.cols(); ++c)
          p.srun.col(b.ucols[std::size_t(c)]) += b.u.col(c);
      }
      return;
    }
    for (ReducedBlock & b : p.blocks)
    {
      const Eigen::Index m = b.cols.size(), ns = b.supp.size();
      p.sub.resize(m, ns);
      for (Eigen::Index c = 0; c < ns; ++c)
        p.sub.col(c) = jac_.block(b.row, free[p.ind[b.supp[c]]], m, 1);
      // a block-triangular split: block forward substitution, the earlier blocks' rows of N
      // through J(its rows, their dependent columns), scattered onto its support
      for (std::size_t t = 0; t < b.lower.size(); ++t)
      {
        const ReducedBlock & o = p.blocks[std::size_t(b.lower[t])];
        const std::vector<Eigen::Index> & pos = b.lpos[t];
        const Eigen::Index n = Eigen::Index(pos.size());
        if (n > 0 && pos.back() - pos.front() + 1 == n && m == 3 && o.cols.size() == 3) // the tower's
          p.sub.middleCols(pos.front(), n).noalias()
            += Eigen::Map<const Eigen::Matrix3d>(b.jl[t].data()).lazyProduct(o.nb);
        else if (n > 0 && pos.back() - pos.front() + 1 == n) // contiguous
          p.sub.middleCols(pos.front(), n).noalias() += b.jl[t].lazyProduct(o.nb);
        else
        {
          p.fwd.noalias() = b.jl[t].lazyProduct(o.nb);
          for (Eigen::Index c = 0; c < n; ++c)
            p.sub.col(pos[std::size_t(c)]) += p.fwd.col(c);
        }
      }
      if (b.lower.empty())
        b.nb.noalias() = b.inv * p.sub;
      else
        b.nb.noalias() = b.inv.lazyProduct(p.sub);
      b.nb *= -1.0;
    }
  }

  // a's groups' diagonal blocks Cholesky-factored into llts; false where one is not
  // positive definite
  bool ClosedLoopCore::factor_groups(const Mat & a, std::vector<Eigen::LLT<Mat>> & llts)
  {
    PlantState & p = *plant_;
    llts.resize(p.groups.size());
    bool ok = true;
    for (std::size_t g = 0; g < p.groups.size(); ++g)
    {
      p.sub = a(p.groups[g], p.groups[g]);
      llts[g].compute(p.sub);
      ok = ok && llts[g].info() == Eigen::Success;
    }
    return ok;
  }

  // z = A^-1 z, A block diagonal on the groups, factored in llts (factor_groups)
  void ClosedLoopCore::solve_groups(const std::vector<Eigen::LLT<Mat>> & llts, Vec & z)
  {
    PlantState & p = *plant_;
    for (std::size_t g = 0; g < p.groups.size(); ++g)
    {
      p.zs = z(p.groups[g]);
      llts[g].solveInPlace(p.zs);
      z(p.groups[g]) = p.zs;
    }
  }

  // N^T M_ff N into p.mr, from crba's upper triangle on its sparsity, row by row of N:
  // sum_i M_ii n_i n_i^T + sum_(i < j) M_ij (n_i n_j^T + n_j n_i^T) over mass_pairs; then its
  // groups' Cholesky (reduced_ok)
  void ClosedLoopCore::reduced_mass_blocks()
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size(), d = p.ind.size();
    if (p.tri)
    {
      // a block-triangular split's rows of N reach all the earlier loops' independent
      // coordinates (the tower: row pairs would cost pairs x support^2): half of M_ff N first,
      // row by row over crba's sparsity and N's supports, then N^T of it over the supports
      p.mn.setZero(nf, d);
      p.rows.resize(std::size_t(nf));
      for (Eigen::Index i = 0; i < nf; ++i)
        p.rows[std::size_t(i)] = null_row(p, i);
      double * const y = p.mn.data(); // row-major: row i at y + i d
      const auto add_row = [y, d](Eigen::Index i, double w, const NullRow & r) {
        double * const yi = y + i * d;
        if (contiguous(r))
          Eigen::Map<Eigen::VectorXd>(yi + r.idx[0], r.n) += w * Eigen::Map<const Eigen::VectorXd>(r.val, r.n);
        else
          for (Eigen::Index s = 0; s < r.n; ++s)
            yi[r.idx[s]] += w * r.val[s];
      };
      // Y = (D / 2 + W) N, M_ff = D + U + U^T, W taking each pair's (i, j) entry of U or U^T,
      // whichever multiplies the shorter row of N: N^T Y + Y^T N = N^T M_ff N, each pair
      // once on its shorter support (the tower: about a third of both rows')
      for (Eigen::Index i = 0; i < nf; ++i)
        add_row(i, 0.5 * data_.M(free[i], free[i]), p.rows[std::size_t(i)]);
      if (p.chain)
      {
        // the same pairs, rows and order, their orientation and M's offsets found once
        if (!p.pair_plan_ready)
          plan_pairs(p, free, model_.nv);
        const double * const mass = data_.M.data();
        for (std::size_t k = 0; k < p.pair_tgt.size(); ++k)
          add_row(p.pair_tgt[k], mass[p.pair_off[k]], p.rows[std::size_t(p.pair_src[k])]);
      }
      else
        for (const auto & [i, j] : p.mass_pairs)
        {
          const double m = free[i] <= free[j] ? data_.M(free[i], free[j]) : data_.M(free[j], free[i]);
          if (p.rows[std::size_t(j)].n <= p.rows[std::size_t(i)].n)
            add_row(i, m, p.rows[std::size_t(j)]);
          else
            add_row(j, m, p.rows[std::size_t(i)]);
        }
      if (p.chain)
      {
        // N^T Y by Horner's scheme along the chain (chain_transpose_times), the independent
        // coordinates' unit rows beside it; N^T M_ff N = N^T Y + (N^T Y)^T
        p.xt.setZero(d, d);
        chain_transpose_times(
          p, d, [&](int b, int r) -> const double * { return y + p.blocks[std::size_t(b)].cols[r] * d; }, p.xt);
        for (Eigen::Index k = 0; k < d; ++k)
          p.xt.row(k) += p.mn.row(p.ind[k]);
        p.mr = p.xt + p.xt.transpose();
        p.reduced_ok = factor_groups(p.mr, p.mass_llts);
        return;
      }
      p.mr.setZero(d, d);
      for (Eigen::Index i = 0; i < nf; ++i) // column idx[s] of N^T Y += n_i[s] y_i^T
      {
        const NullRow & r = p.rows[std::size_t(i)];
        const double * const yi = y + i * d;
        const Eigen::Map<const Eigen::VectorXd> yv(yi, d);
        for (Eigen::Index s = 0; s < r.n; ++s)
          p.mr.col(r.idx[s]) += r.val[s] * yv;
      }
      p.gram = p.mr.transpose(); // N^T Y + (N^T Y)^T
      p.mr += p.gram;
      p.reduced_ok = factor_groups(p.mr, p.mass_llts);
      return;
    }
    p.mr.setZero(d, d);
    for (Eigen::Index i = 0; i < nf; ++i)
    {
      const NullRow r = null_row(p, i);
      add_outer(p.mr, data_.M(free[i], free[i]), r, r);
    }
    for (const auto & [i, j] : p.mass_pairs)
    {
      const double m = free[i] <= free[j] ? data_.M(free[i], free[j]) : data_.M(free[j], free[i]);
      const NullRow ri = null_row(p, i), rj = null_row(p, j);
      add_outer(p.mr, m, ri, rj);
      add_outer(p.mr, m, rj, ri);
    }
    p.reduced_ok = factor_groups(p.mr, p.mass_llts);
  }

  // z = N^T x (x: n_f, in step_.free's order)
  void ClosedLoopCore::null_transpose_times(const Vec & x, Vec & z)
  {
    PlantState & p = *plant_;
    z.setZero(p.ind.size());
    for (Eigen::Index i = 0; i < x.size(); ++i)
    {
      const NullRow r = null_row(p, i);
      for (Eigen::Index s = 0; s < r.n; ++s)
        z[r.idx[s]] += r.val[s] * x[i];
    }
  }

  // y = N z (y: n_f, in step_.free's order)
  void ClosedLoopCore::null_times(const Vec & z, Vec & y)
  {
    PlantState & p = *plant_;
    const Eigen::Index nf = step_.free.size();
    y.resize(nf);
    for (Eigen::Index i = 0; i < nf; ++i)
    {
      const NullRow r = null_row(p, i);
      double sum = 0.0;
      for (Eigen::Index s = 0; s < r.n; ++s)
        sum += r.val[s] * z[r.idx[s]];
      y[i] = sum;
    }
  }

  // x = the least-norm solution of J_f x = r (x: n_f, in step_.free's order) from J_d's
  // blocks and N's at this q: x_p = (J_d^-1 r on the dependent coordinates, 0) less its
  // component in the null space, x_p - N (N^T N)^-1 N^T x_p, N^T N = I + sum_b N_b^T N_b
  // on the groups; false where N^T N is not positive definite or x is not finite
  bool ClosedLoopCore::min_norm_blocks(const Vec & r, Vec & x)
  {
    PlantState & p = *plant_;
    const Eigen::Index nf = step_.free.size(), d = p.ind.size();
    p.cmat = r;
    solve_dependent(p.cmat, p.csol);
    x.setZero(nf);
    for (Eigen::Index k = 0; k < nc_; ++k)
      x[p.dep[k]] = p.csol(k, 0);
    if (p.chain)
    {
      // N^T N = I + sum_b N_b^T N_b by Horner's scheme along the chain, symmetrised
      p.xt.setZero(d, d);
      chain_transpose_times(
        p, d, [&](int b, int r) -> const double * { return p.blocks[std::size_t(b)].nd.row(r).data(); }, p.xt);
      p.gram = 0.5 * (p.xt + p.xt.transpose());
      p.gram.diagonal().array() += 1.0;
    }
    else
    {
      p.gram.setZero(d, d);
      for (Eigen::Index i = 0; i < nf; ++i)
      {
        const NullRow row = null_row(p, i);
        if (p.tri && contiguous(row)) // a block-triangular split's rows: a rank-one block update
        {
          const Eigen::Map<const Eigen::VectorXd> n(row.val, row.n);
          p.gram.block(row.idx[0], row.idx[0], row.n, row.n).noalias() += n * n.transpose();
        }
        else
          add_outer(p.gram, 1.0, row, row);
      }
    }
    if (!factor_groups(p.gram, p.gram_llts))
      return false;
    null_transpose_times(x, p.z);
    solve_groups(p.gram_llts, p.z);
    null_times(p.z, p.y);
    x -= p.y;
    return x.allFinite();
  }

  // out = J x (x: nv) on the loops' kinematic paths, where jac_'s rows are non-zero
  void ClosedLoopCore::jacobian_times(const Vec & x, Vec & out) const
  {
    out.resize(nc_);
    Eigen::Index row = 0;
    for (std::size_t l = 0; l < loops_.size(); ++l)
    {
      const int m = loops_[l].size;
      auto seg = out.segment(row, m);
      seg.setZero();
      for (const std::int64_t c : loop_cols_[l])
        seg += jac_.col(c).segment(row, m) * x[c];
      row += m;
    }
  }

  // the reduced plant's projection step (project_llt): the least-norm solution of
  // J_f step = res at the current jac_ from N's blocks (min_norm_blocks) where the split is
  // loop-local and J_d's blocks are well conditioned here (reciprocal condition >= 1e-6, as
  // reduced_kinematics asks); false otherwise (the caller's Cholesky of J_f J_f^T). The
  // blocks' factorisations are then this q's: the cache is dropped
  bool ClosedLoopCore::projection_step_blocks(const Vec & res, Vec & step)
  {
    if (!plant_ || plant_->formulation != 1 || !plant_->split_ready || !sparse_null(*plant_))
      return false;
    plant_->cache_ok = false;
    if (!(factor_dependent() >= 1e-6))
      return false;
    null_blocks();
    return min_norm_blocks(res, step);
  }

  // The velocity completion's minimum-norm correction (complete_velocity_inplace's) from the
  // reduced form's factorisations at this q (reduced_kinematics): with r = J v, the
  // particular solution x_p = (J_d^-1 r on the dependent coordinates, 0) less its component
  // in the null space, x = x_p - N (N^T N)^-1 N^T x_p, is the least-norm x with J_f x = r;
  // v_f -= x. False where N^T N is not positive definite or x misses J_f x = r by more than
  // 1e-9 of |r| (the checks of complete_velocity_inplace).
  bool ClosedLoopCore::complete_velocity_reduced(Vec & v)
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size();
    if (nc_ == 0)
      return true;
    if (sparse_null(p))
    {
      jacobian_times(v, p.rv);
      if (!min_norm_blocks(p.rv, p.xp))
        return false;
      p.xfull.setZero(model_.nv);
      for (Eigen::Index i = 0; i < nf; ++i)
        p.xfull[free[i]] = p.xp[i];
      Vec check;
      jacobian_times(p.xfull, check);
      check -= p.rv;
      if (check.cwiseAbs().maxCoeff() > 1e-9 * std::max(p.rv.cwiseAbs().maxCoeff(), 1e-300))
        return false;
      for (Eigen::Index i = 0; i < nf; ++i)
        v[free[i]] -= p.xp[i];
      return true;
    }
    const Vec r = jac_ * v;
    p.cmat = r;
    if (blocks3(p.blocks))
    {
      p.csol.resize(nc_, 1);
      solve_blocks3(p.blocks, p.cmat.data(), p.csol.data());
    }
    else
      solve_dependent(p.cmat, p.csol);
    p.xp.setZero(nf);
    for (Eigen::Index k = 0; k < nc_; ++k)
      p.xp[p.dep[k]] = p.csol(k, 0);
    null_gram(p.nmap, p.nmap, p.dep, p.ind, p.gram); // N^T N
    p.gram_llt.compute(p.gram);
    if (p.gram_llt.info() != Eigen::Success)
      return false;
    p.z.noalias() = p.nmap.transpose() * p.xp;
    p.gram_llt.solveInPlace(p.z);
    p.xp.noalias() -= p.nmap * p.z;
    if (!p.xp.allFinite())
      return false;
    Vec check = -r;
    for (Eigen::Index i = 0; i < nf; ++i)
      check.noalias() += jac_.col(free[i]) * p.xp[i];
    if (check.cwiseAbs().maxCoeff() > 1e-9 * std::max(r.cwiseAbs().maxCoeff(), 1e-300))
      return false;
    for (Eigen::Index i = 0; i < nf; ++i)
      v[free[i]] -= p.xp[i];
    return true;
  }

  // The rest of the reduced form at (q, v) after reduced_kinematics(q) (its oMi, N, the
  // factorisations): rnea for b = M a0 + h and the joints' accelerations, the drift
  // c = J a0 + gamma, delta = -J_d^-1 c, the reduced equation's solve; tau: p.tau.
  const Vec & ClosedLoopCore::reduced_acceleration(const VecRef & v, const VecRef & root_acc)
  {
    PlantState & p = *plant_;
    const IVec & free = step_.free;
    const Eigen::Index nf = free.size();
    p.v = v;
    p.a0.setZero(model_.nv);
    p.a0.segment<6>(root_v_) = root_acc;
    if (!p.reduced_ok)
    {
      // no factorisation at this q (a non-finite state, or the reduced mass not positive
      // definite): the free accelerations NaN, which steps() reports (status 1)
      p.a = p.a0;
      for (Eigen::Index i = 0; i < nf; ++i)
        p.a[free[i]] = std::numeric_limits<double>::quiet_NaN();
      return p.a;
    }
    p.b = pin::rnea(model_, data_, p.q, p.v, p.a0); // M a0 + h; data.v, data.a_gf
    // rnea's accelerations carry gravity (a_gf[0] = -g, carried down the tree): the
    // joints' own spatial accelerations a_i = a_gf_i + oMi^-1 g, what the drift reads (at
    // the anchors' joints alone)
    if (p.fixed_stage)
    {
      // the part at q in the root's frame: the anchors' placements there, gravity with them
      // (the root's rotation: its free flyer's quaternion, as Pinocchio's joint forms it)
      const Eigen::Quaterniond quat(p.q[6], p.q[3], p.q[4], p.q[5]);
      const pin::Motion g(quat.matrix().transpose() * model_.gravity.linear(), Eigen::Vector3d::Zero());
      for (const pin::JointIndex j : p.anchors)
      {
        data_.oMi[j] = p.fixed_data.oMi[p.fixed_map[j]];
        data_.a[j] = data_.a_gf[j] + data_.oMi[j].actInv(g);
      }
    }
    else
      for (const pin::JointIndex j : p.anchors)
        data_.a[j] = data_.a_gf[j] + data_.oMi[j].actInv(model_.gravity);
    p.cmat = drift_after_fk(); // J a0 + gamma
    if (!sparse_null(p) && blocks3(p.blocks))
    {
      p.csol.resize(nc_, 1);
      solve_blocks3(p.blocks, p.cmat.data(), p.csol.data());
    }
    else
      solve_dependent(p.cmat, p.csol);
    p.delta.setZero(nf);
    for (Eigen::Index k = 0; k < nc_; ++k)
      p.delta[p.dep[k]] = -p.csol(k, 0);
    p.af.resize(nf);
    for (Eigen::Index i = 0; i < nf; ++i)
      p.af[i] = p.tau[free[i]] - p.b[free[i]];
    p.y.resize(nf);
    if (p.chain && nf > 0 && free[nf - 1] - free[0] + 1 == nf)
      // a chain (the tower: M_ff dense but for its rockers'): one symmetric product on
      // crba's upper triangle (its structural zeros are zeros)
      p.y.noalias() = data_.M.block(free[0], free[0], nf, nf).selfadjointView<Eigen::Upper>() * p.delta;
    else
      mass_times(p.delta, p.y);
    p.af -= p.y;
    p.a = p.a0;
    if (sparse_null(p))
    {
      null_transpose_times(p.af, p.z);
      solve_groups(p.mass_llts, p.z);
      null_times(p.z, p.af);
    }
    else
    {
      p.z.noalias() = p.nmap.transpose() * p.af;
      p.llt.solveInPlace(p.z);
      p.af.noalias() = p.nmap * p.z;
    }
    for (Eigen::Index i = 0; i < nf; ++i)
      p.a[free[i]] = p.delta[i] + p.af[i];
    return p.a;
  }
} // namespace itd_pin_core
