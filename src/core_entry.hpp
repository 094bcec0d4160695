// A C entry into the generic core for a robot's own extension module (the ITD's
// itd_pin.robots.itd2._kernels): ClosedLoopCore::inverse_dynamics_into behind a plain function
// pointer, handed over in a capsule (ClosedLoopCore.c_entry() in Python), so that a robot's
// kernel that builds the whole state (q, v, a) can solve it in the same call from Python (one
// crossing instead of two: issue 24). Only C types cross: each module has its own copy of the
// C++ classes (hidden visibility), so no exception or Eigen type may pass between them; an
// error comes back as a code and its what() text (checks.hpp's marks included), which the
// caller throws again as its own copy of the error.
#pragma once

#include <cstdint>

namespace itd_pin_entry
{
  constexpr const char * kCapsuleName = "itd_pin._core.inverse_dynamics_into";
  constexpr int kSolved = 0, kNotSolved = 1, kError = 2; // kNotSolved: residual above tol
  constexpr std::int64_t kMessageSize = 512;

  struct InverseDynamicsEntry
  {
    void * core; // the ClosedLoopCore; alive while the Python object that made the capsule is
    // inverse_dynamics_into(q (nq), v (nv), a (nv), actuated, root, tol, out) with out of
    // n_actuated + n_constraints + max(n_root, 6) + nv + 1 entries; message (kMessageSize)
    // receives the error's what() on kError
    int (*inverse_dynamics_into)(
      void * core, const double * q, const double * v, const double * a, const std::int64_t * actuated,
      std::int64_t n_actuated, const std::int64_t * root, std::int64_t n_root, double tol, double * out,
      std::int64_t n_out, char * message);
    int nq, nv, n_constraints;
  };

  // the entry for one core (closed_loop.cpp)
  InverseDynamicsEntry make_entry(void * core);
} // namespace itd_pin_entry
