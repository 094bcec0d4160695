// The design load's configurations in one call (design_load.hpp; the Python loop it replaces
// and its reasons: itd_pin/design/_load_forces.py). Only ClosedLoopCore's public calls.
#include <algorithm>
#include <limits>

#include "design_load.hpp"

namespace itd_pin_core
{
  int project_sequence(
    ClosedLoopCore & core, const VecRef & q_start, const RowMatRef & held_values, const IVecRef & held_q,
    const IVecRef & free, const IVecRef & free_q, const RowMatRef & weights, double tol, int max_iter,
    RowMatOut Q)
  {
    const Eigen::Index nq = core.nq(), nc = core.n_constraints(), n = held_values.rows();
    const Eigen::Index nfree = free.size(), points = weights.rows();
    chk::size(q_start.size(), nq, "q_start");
    chk::finite(q_start, "q_start");
    chk::finite(held_values, "held_values");
    chk::size(held_values.cols(), held_q.size(), "held_values");
    chk::indices(held_q, nq, "held_q");
    core.check_indices(free, "free");
    chk::size(free_q.size(), nfree, "free_q");
    chk::indices(free_q, nq, "free_q");
    // free_q[i] is free[i]'s joint's q index (a one-DOF joint whose q is its v), and no free
    // coordinate is held: a mismatch would let the chord step move a held coordinate
    const pin::Model & model = core.model();
    for (Eigen::Index i = 0; i < nfree; ++i)
    {
      bool ok = false;
      for (pin::JointIndex j = 1; j < pin::JointIndex(model.njoints); ++j)
        if (model.idx_vs[j] == free[i])
          ok = model.nvs[j] == 1 && model.nqs[j] == 1 && model.idx_qs[j] == free_q[i];
      if (!ok)
        chk::fail("free_q", "entry " + std::to_string(i) + " (" + std::to_string(free_q[i]) +
                              ") is not the q index of the one-DOF joint at v index " + std::to_string(free[i]));
      for (Eigen::Index h = 0; h < held_q.size(); ++h)
        if (held_q[h] == free_q[i])
          chk::fail("free_q", "entry " + std::to_string(i) + " (" + std::to_string(free_q[i]) + ") is also in held_q");
    }
    if (!(tol > 0.0) || !std::isfinite(tol))
      chk::fail("tol", "must be positive and finite, got " + std::to_string(tol));
    chk::shape(weights.rows(), weights.cols(), points, points, "weights");
    chk::count(points, 1, 64, "weights");
    chk::finite(weights, "weights");
    chk::shape(Q.rows(), Q.cols(), n, nq, "q_out");
    chk::count(max_iter, 0, 100000, "max_iter");
    const bool square = nc == nfree;
    constexpr int chord_steps = 3;
    const double chord_tol = 1e-3 * tol;
    Eigen::PartialPivLU<Mat> lu;
    Eigen::CompleteOrthogonalDecomposition<Mat> cod;
    // overdetermined (the tool's pose held on a mechanism that commands less, the Delta):
    // the decomposition's pseudo-inverse, formed once per factorisation, so that each chord
    // step is one product (the decomposition's solve applies its Householder reflections one
    // by one, ~5x the product's cost; the same least-squares step to rounding)
    Mat pinv;
    bool factored = false;
    Mat jf(nc, nfree);
    Vec guess(nq), q1(nq), res, r1, step;
    for (Eigen::Index k = 0; k < n; ++k)
    {
      if (k == 0)
        guess = q_start;
      else
      {
        const Eigen::Index m = std::min(k, points);
        guess.setZero();
        for (Eigen::Index j = 0; j < m; ++j)
          guess += weights(m - 1, j) * Q.row(k - m + j).transpose();
      }
      for (Eigen::Index i = 0; i < held_q.size(); ++i)
        guess[held_q[i]] = held_values(k, i);
      res = core.residual(guess);
      bool closed = nc == 0 || res.cwiseAbs().maxCoeff() <= tol;
      // chord steps while they contract (the first leaves ~1e-11: the guess is ~1e-8 off and
      // the Jacobian ~1e-3 from the one factorised; the second closes to rounding)
      for (int s = 0; s < chord_steps && !closed && factored; ++s)
      {
        if (square)
          step = Vec(lu.solve(res));
        else
          step.noalias() = pinv * res;
        q1 = guess;
        for (Eigen::Index i = 0; i < nfree; ++i)
          q1[free_q[i]] -= step[i];
        r1 = core.residual(q1);
        if (!r1.allFinite() || r1.norm() >= res.norm())
          break;
        guess = q1;
        res = r1;
        // closed as far as the Gauss-Newton step closes it (quadratically: ~1e-15 from the
        // guess): a chord step just under tol leaves q ~tol / sigma_min off; tol at the last
        closed = res.cwiseAbs().maxCoeff() <= (s + 1 < chord_steps ? chord_tol : tol);
      }
      if (!closed)
      {
        if (!core.project(guess, free, tol, max_iter, res))
          return int(k);
        const Mat & jac = core.jacobian(guess);
        for (Eigen::Index i = 0; i < nfree; ++i)
          jf.col(i) = jac.col(free[i]);
        if (square)
          lu.compute(jf);
        else
        {
          // the threshold before compute: its rank sets the Z step solve applies
          cod.setThreshold(std::numeric_limits<double>::epsilon() * double(std::max(nc, nfree)));
          cod.compute(jf);
          pinv = cod.pseudoInverse();
        }
        factored = true;
      }
      Q.row(k) = guess.transpose();
    }
    return -1;
  }
} // namespace itd_pin_core
