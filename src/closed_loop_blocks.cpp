// The closed-loop inverse dynamics' force system in its block-triangular form (issue 24:
// the ID's cost following the closures' sparsity; the dense solve: closed_loop.cpp's
// solve_forces). Where the passive rows are as many as the closure forces, the forces solve
// J_P^T lambda = tau_P, one equation per passive coordinate c, whose unknowns are the forces
// of the loops whose kinematic paths move c (J's other entries are structurally zero). Each
// equation is matched to one of its loops (each loop taking as many as it has rows); loop l
// then needs the forces of every other loop in its equations, and the strongly connected
// components of that graph (Tarjan's) are the diagonal blocks, solved in the order Tarjan
// emits them (a block after every block it needs), each one dense LU of its rows. On a fan
// of loops each on its own joints every loop is its own block (O(loops) flops); a tower's
// loops each need the loops above them (triangular). Where the graph is one component (an
// ITD II's legs all meet the platform) or the structure does not match, the dense solve.
// A structurally nonsingular block-triangular matrix is nonsingular exactly where its
// diagonal blocks are: the same solution, in other roundings.
#include <algorithm>
#include <functional>
#include <limits>

#include "core.hpp"

namespace itd_pin_core
{
  namespace
  {
    template<typename X>
    double max_abs(const X & x)
    {
      return x.size() ? x.cwiseAbs().maxCoeff() : 0.0;
    }
  } // namespace

  void ClosedLoopCore::build_force_blocks(const IVecRef & actuated, const IVecRef & root)
  {
    ForceBlocks & fb = force_blocks_;
    fb.active = false;
    if (!block_triangular_ || nc_ == 0)
      return;
    const int nl = int(loops_.size());
    fb.loop_row.assign(std::size_t(nl), 0);
    for (int l = 1; l < nl; ++l)
      fb.loop_row[std::size_t(l)] = fb.loop_row[std::size_t(l - 1)] + loops_[std::size_t(l - 1)].size;
    // the loops moving each passive, actuated and root coordinate
    const auto moving = [this, nl](Eigen::Index c) {
      std::vector<int> out;
      for (int l = 0; l < nl; ++l)
      {
        const IVec & cols = loop_cols_[std::size_t(l)];
        if (std::binary_search(cols.data(), cols.data() + cols.size(), std::int64_t(c)))
          out.push_back(l);
      }
      return out;
    };
    const Eigen::Index np = Eigen::Index(passive_.size());
    fb.touch.clear();
    for (Eigen::Index k = 0; k < np; ++k)
      fb.touch.push_back(moving(passive_[std::size_t(k)]));
    for (Eigen::Index i = 0; i < actuated.size(); ++i)
      fb.touch.push_back(moving(actuated[i]));
    for (Eigen::Index i = 0; i < root.size(); ++i)
      fb.touch.push_back(moving(root[i]));
    // each equation matched to a loop, loop l taking loops_[l].size of them (augmenting paths)
    fb.match.assign(std::size_t(np), -1);
    std::vector<std::vector<Eigen::Index>> taken(static_cast<std::size_t>(nl));
    std::vector<char> seen;
    const std::function<bool(Eigen::Index)> augment = [&](Eigen::Index k) {
      for (int l : fb.touch[std::size_t(k)])
      {
        if (seen[std::size_t(l)])
          continue;
        seen[std::size_t(l)] = 1;
        auto & t = taken[std::size_t(l)];
        if (int(t.size()) < loops_[std::size_t(l)].size)
        {
          t.push_back(k);
          fb.match[std::size_t(k)] = l;
          return true;
        }
        for (Eigen::Index & other : t)
          if (augment(other))
          {
            other = k;
            fb.match[std::size_t(k)] = l;
            return true;
          }
      }
      return false;
    };
    for (Eigen::Index k = 0; k < np; ++k)
    {
      seen.assign(std::size_t(nl), 0);
      if (!augment(k))
        return; // structurally singular: the dense solve (and its residual) says so
    }
    // Tarjan's strongly connected components of "loop l needs loop l'"
    std::vector<std::vector<int>> needs(static_cast<std::size_t>(nl));
    for (Eigen::Index k = 0; k < np; ++k)
      for (int l : fb.touch[std::size_t(k)])
        if (l != fb.match[std::size_t(k)])
          needs[std::size_t(fb.match[std::size_t(k)])].push_back(l);
    std::vector<int> index(std::size_t(nl), -1), low(std::size_t(nl), 0), stack;
    std::vector<char> on_stack(std::size_t(nl), 0);
    int counter = 0;
    fb.loops.clear();
    const std::function<void(int)> connect = [&](int l) {
      index[std::size_t(l)] = low[std::size_t(l)] = counter++;
      stack.push_back(l);
      on_stack[std::size_t(l)] = 1;
      for (int n : needs[std::size_t(l)])
        if (index[std::size_t(n)] < 0)
        {
          connect(n);
          low[std::size_t(l)] = std::min(low[std::size_t(l)], low[std::size_t(n)]);
        }
        else if (on_stack[std::size_t(n)])
          low[std::size_t(l)] = std::min(low[std::size_t(l)], index[std::size_t(n)]);
      if (low[std::size_t(l)] == index[std::size_t(l)])
      {
        std::vector<int> component;
        int n;
        do
        {
          n = stack.back();
          stack.pop_back();
          on_stack[std::size_t(n)] = 0;
          component.push_back(n);
        } while (n != l);
        std::sort(component.begin(), component.end());
        fb.loops.push_back(std::move(component));
      }
    };
    for (int l = 0; l < nl; ++l)
      if (index[std::size_t(l)] < 0)
        connect(l);
    if (fb.loops.size() < 2)
      return; // one block: the dense solve, as before
    fb.block_of.assign(std::size_t(nl), 0);
    fb.offset.assign(std::size_t(nl), 0);
    for (std::size_t b = 0; b < fb.loops.size(); ++b)
    {
      int off = 0;
      for (int l : fb.loops[b])
      {
        fb.block_of[std::size_t(l)] = int(b);
        fb.offset[std::size_t(l)] = off;
        off += loops_[std::size_t(l)].size;
      }
    }
    fb.rows.assign(fb.loops.size(), {});
    for (Eigen::Index k = 0; k < np; ++k)
      fb.rows[std::size_t(fb.block_of[std::size_t(fb.match[std::size_t(k)])])].push_back(k);
    fb.lu.resize(fb.loops.size());
    fb.active = true;
  }

  // solve_forces' block-triangular branch on force_blocks_: the forces block by block, then
  // the actuator and root forces, the residual max |J_P^T lambda - tau_P| and the
  // amplification check of the dense branch, every product on the loops' paths
  void ClosedLoopCore::solve_force_blocks(IdResult & out, const IVecRef & actuated, const IVecRef & root)
  {
    ForceBlocks & fb = force_blocks_;
    const Eigen::Index na = actuated.size(), nr = root.size(), np = Eigen::Index(passive_.size());
    lambda_.resize(nc_);
    // column c of J restricted to loop l's rows, dotted with lambda's
    const auto dot = [this, &fb](int l, Eigen::Index c) {
      const int m = loops_[std::size_t(l)].size;
      const Eigen::Index r = fb.loop_row[std::size_t(l)];
      return jac_.col(c).segment(r, m).dot(lambda_.segment(r, m));
    };
    bool finite = true;
    for (std::size_t b = 0; b < fb.loops.size(); ++b)
    {
      const auto & rows = fb.rows[b];
      const Eigen::Index n = Eigen::Index(rows.size());
      fb.a.setZero(n, n);
      fb.rhs.resize(n);
      for (Eigen::Index e = 0; e < n; ++e)
      {
        const Eigen::Index k = rows[std::size_t(e)], c = passive_[std::size_t(k)];
        double rhs = out.tau[c];
        for (int l : fb.touch[std::size_t(k)])
          if (fb.block_of[std::size_t(l)] == int(b))
            fb.a.block(e, fb.offset[std::size_t(l)], 1, loops_[std::size_t(l)].size) =
              jac_.block(fb.loop_row[std::size_t(l)], c, loops_[std::size_t(l)].size, 1).transpose();
          else
            rhs -= dot(l, c); // a block solved before this one
        fb.rhs[e] = rhs;
      }
      fb.lu[b].compute(fb.a);
      const Vec x = fb.lu[b].solve(fb.rhs);
      finite = finite && x.allFinite();
      for (int l : fb.loops[b])
        lambda_.segment(fb.loop_row[std::size_t(l)], loops_[std::size_t(l)].size) =
          x.segment(fb.offset[std::size_t(l)], loops_[std::size_t(l)].size);
    }
    out.actuator.resize(na);
    out.root.resize(nr ? nr : 6);
    out.root.setZero();
    for (Eigen::Index i = 0; i < na; ++i)
    {
      double f = out.tau[actuated[i]];
      for (int l : fb.touch[std::size_t(np + i)])
        f -= dot(l, actuated[i]);
      out.actuator[i] = f;
    }
    for (Eigen::Index i = 0; i < nr; ++i)
    {
      double f = out.tau[root[i]];
      for (int l : fb.touch[std::size_t(np + na + i)])
        f -= dot(l, root[i]);
      out.root[i] = f;
    }
    out.closure = lambda_;
    // the dense branch's checks: max |J| over the loops' paths (J is zero elsewhere)
    double jmax = 0.0;
    for (std::size_t l = 0; l < loops_.size(); ++l)
      for (const std::int64_t c : loop_cols_[l])
        jmax = std::max(jmax, max_abs(jac_.block(fb.loop_row[l], c, loops_[l].size, 1)));
    const double amax = std::max({max_abs(out.actuator), max_abs(lambda_), nr ? max_abs(out.root.head(nr)) : 0.0});
    if (!finite || !lambda_.allFinite() || amax * std::max(double(na + nr > 0), jmax) > 1e10 * std::max(max_abs(out.tau), 1e-300))
    {
      out.residual = std::numeric_limits<double>::infinity();
      return;
    }
    double residual = 0.0;
    for (Eigen::Index k = 0; k < np; ++k)
    {
      const Eigen::Index c = passive_[std::size_t(k)];
      double r = -out.tau[c];
      for (int l : fb.touch[std::size_t(k)])
        r += dot(l, c);
      residual = std::max(residual, std::abs(r));
    }
    out.residual = residual;
  }
} // namespace itd_pin_core
