// The design load's configurations in one call (itd_pin/design/_load_forces.py): the
// extrapolated guess of each sample closed by chord steps (declarations; design_load.cpp).
#pragma once

#include "core.hpp"

namespace itd_pin_core
{
  // Rows k = 0 .. n - 1 of Q (n, nq): the configuration at sample k with the coordinates
  // held_q set to held_values' row k, on the closures. The guess of sample k is the
  // polynomial through the last m = min(k, weights.rows()) samples (sum_j weights(m - 1, j)
  // Q.row(k - m + j), oldest first; q_start at k = 0), closed by chord steps (up to three,
  // while they contract) with the closure Jacobian on the free v indices last factorised (LU
  // where square, the orthogonal decomposition otherwise) where they reach tol, else by
  // ClosedLoopCore::project (Gauss-Newton) from where they left it, at whose result the
  // Jacobian is factorised for the next samples. Each free
  // v index must be a one-DOF joint's whose q index is free_q's (q += v: revolute, prismatic;
  // the caller checks). Returns the first sample not closed to tol, -1 when all are.
  int project_sequence(
    ClosedLoopCore & core, const VecRef & q_start, const RowMatRef & held_values, const IVecRef & held_q,
    const IVecRef & free, const IVecRef & free_q, const RowMatRef & weights, double tol, int max_iter,
    RowMatOut Q);
} // namespace itd_pin_core
