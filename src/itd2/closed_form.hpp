// The ITD II's kernels, the module itd_pin.robots.itd2._kernels (bindings.cpp here; the
// generic core itd_pin._core knows nothing of them): the closed-form inverse dynamics, eqs.
// (1)-(19) of the paper (closed_form.cpp, no Pinocchio), and the known state of the ITD's
// Pinocchio model (itd_state.cpp). The readable NumPy reference:
// itd_pin/robots/itd2/kinematics.py and itd_pin/robots/itd2/dynamics.py; the Python entry
// points: itd_pin/robots/itd2/_fast.py and _pinocchio_fast.py.
#pragma once

#include <cstdint>

namespace itd_pin_itd2
{
  // Floats per sample of each array (C order): poses 16 (4 x 4), twists and accelerations 6
  // (linear, angular; world axes), forces 42 (7 rows: the six components of
  // FORCE_COMPONENTS, then their sum, x 6 actuators), positions 6, status 3.
  constexpr int kParameterSize = 107; // itd_pin.robots.itd2._fast.pack_parameters
  constexpr int kStatusOk = 0, kStatusUnreachable = 1, kStatusSingular = 2, kStatusJacobian = 3,
                kStatusStroke = 4, kStatusRates = 5;

  // Forces and slider positions for n samples; status[3 k] != 0 names the failure of sample
  // k (code, strut, value). Returns the first failed sample, -1 if none. threads <= 1: this
  // thread; otherwise `threads` std::threads (this one included) take chunks of samples in
  // turn, created and joined in this call (no pool survives it: safe across fork()).
  std::int64_t closed_form_batch(
    const double * pack, std::int64_t n, const double * tool_pose, const double * tool_twist,
    const double * tool_acc, const double * base_pose, const double * base_twist, const double * base_acc,
    double singular_strut_z_ratio, double singular_pivot, double * forces, double * q, double * status,
    int threads);

  // A controller's references of n samples of tool and base poses (n x 16) and twists (n x 6,
  // world): q, qd (n x 6: eqs. 1-7) and the PD servo's actuator mass matrix M_q (lumped model,
  // n x 36), and the Frobenius bound |J|_F |J^-1|_F of each actuator Jacobian (n): NaN where
  // a strut cannot reach or lies across its guide (z_ratio) or J is exactly singular. Returns
  // the first such sample, -1 if none.
  std::int64_t closed_form_references_batch(
    const double * pack, std::int64_t n, const double * tool_pose, const double * tool_twist,
    const double * base_pose, const double * base_twist, double z_ratio, double * q, double * qd,
    double * mass, double * bound);

  // Where the ITD's coordinates sit in its Pinocchio model (Robot.indices).
  struct ItdLayout
  {
    int nq, nv, base_q, tool_q, base_v, tool_v; // free flyers: first q / v index
    int slider_q[6];
    int strut_q[12];       // per strut: first, second universal-joint angle
    double universal[54];  // per strut: U_i (3 x 3, row-major), the universal joint's axes
    bool rates;            // the passive rates too (slider_v, strut_v given)
    int slider_v[6];
    int strut_v[12];
  };

  // The layout from its 24 integers (nq, nv, base_q, tool_q, base_v, tool_v, slider_q (6),
  // strut_q (6 x 2)), or 42 (those, then slider_v (6), strut_v (6 x 2): the passive rates are
  // completed too), and the 54 floats of the universal joints' axes; false where an index
  // does not fit in nq or nv, or the count is neither (itd_state.cpp).
  bool make_layout(const std::int64_t * values, std::int64_t count, const double * universal, ItdLayout & layout);

  // The known state of n samples into Q (n, nq), V and A (n, nv) (itd_state.cpp): the
  // configuration from the closed form, the base's and tool's rates; the passive rates zero,
  // or, with layout.rates, the sliders' and universal joints' rates and accelerations in
  // closed form (each strut's closure differentiated once and twice: what the generic core's
  // completion solves for, without its solve); a strut whose universal joint is near its
  // gimbal lock (kStatusRates: |cos t2| < 1e-3) is left to that completion.
  // Returns -1, or the first sample that failed (status as closed_form_batch's).
  int itd_known_states(
    const double * pack, std::int64_t n, const double * tool_pose, const double * tool_twist,
    const double * tool_acc, const double * base_pose, const double * base_twist, const double * base_acc,
    const ItdLayout & layout, double singular_strut_z_ratio, double * Q, double * V, double * A,
    double * status);
} // namespace itd_pin_itd2
