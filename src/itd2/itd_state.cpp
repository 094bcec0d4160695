// The ITD II's known state for its Pinocchio model, sample by sample (robot-specific): the
// configuration from the closed form and the base's and tool's velocities and accelerations
// as free-flyer joint rates; the generic core then completes the passive rates from the
// closures (ClosedLoopCore::complete_and_solve_batch_into, src/closed_loop.cpp), or, with the
// 42-entry layout, they come here in closed form too (strut_rates) and the core only solves
// (ClosedLoopCore::inverse_dynamics_into). The Python reference:
// itd_pin/robots/itd2/_pinocchio_fast.py (FastClosedLoopID.known_state and .state).
#include <algorithm>
#include <cmath>

#include "closed_form.hpp"

#include "pinocchio/spatial.hpp"

namespace itd_pin_itd2
{
  namespace pin = pinocchio;

  namespace
  {
    using Vector6 = Eigen::Matrix<double, 6, 1>;

    pin::SE3 se3(const double * m) // a row-major 4 x 4 homogeneous matrix
    {
      Eigen::Matrix3d r;
      r << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
      return pin::SE3(r, Eigen::Vector3d(m[3], m[7], m[11]));
    }

    // Body twist (local frame) and spatial acceleration of a world-axes twist and classical
    // acceleration (itd_pin.state.local_motion; docs/CONVENTIONS.md).
    void local_motion(
      const pin::SE3 & pose, const double * twist, const double * acc, pin::Motion & nu, pin::Motion & a)
    {
      const Eigen::Matrix3d rt = pose.rotation().transpose();
      nu = pin::Motion(rt * Eigen::Vector3d(twist), rt * Eigen::Vector3d(twist + 3));
      const Eigen::Vector3d lin = rt * Eigen::Vector3d(acc), ang = rt * Eigen::Vector3d(acc + 3);
      a = pin::Motion(lin - nu.angular().cross(nu.linear()), ang); // classical = spatial + w x v
    }

    // Strut i's closure p_tool = s_i + L d (base axes: s_i the slider's joint, at z0 + q along
    // the base's z; d = U R_x(t1) R_y(t2) e_z the strut's direction) differentiated: with the
    // tool joint's velocity u (base axes), u = qdot e_z + L w x d, w = t1dot a1 + t2dot a2
    // (a1 = U e_x, a2 = U R_x(t1) e_y, a1 x a2 = e3 = U R_x(t1) e_z). Dotted with d (d is
    // normal to w x d): qdot = d.u / d_z; with a2 and a1 (normal to a1 x d and a2 x d):
    // t1dot = -(u'.a2) / (L d.e3), t2dot = (u'.a1) / (L d.e3), u' = u - qdot e_z. Returns
    // (qdot, t1dot, t2dot) for the right-hand side u.
    Eigen::Vector3d strut_rates(
      const Eigen::Vector3d & u, const Eigen::Vector3d & d, const Eigen::Vector3d & a1, const Eigen::Vector3d & a2,
      double length, double d_e3)
    {
      const double qdot = d.dot(u) / d[2];
      Eigen::Vector3d w = u;
      w[2] -= qdot;
      return Eigen::Vector3d(qdot, -w.dot(a2) / (length * d_e3), w.dot(a1) / (length * d_e3));
    }

    void xyzquat(const pin::SE3 & m, double * out)
    {
      const Eigen::Quaterniond quat(m.rotation());
      out[0] = m.translation()[0];
      out[1] = m.translation()[1];
      out[2] = m.translation()[2];
      out[3] = quat.x();
      out[4] = quat.y();
      out[5] = quat.z();
      out[6] = quat.w();
    }
  } // namespace

  bool make_layout(const std::int64_t * values, std::int64_t count, const double * universal, ItdLayout & l)
  {
    if (count != 24 && count != 42)
      return false;
    l.nq = int(values[0]);
    l.nv = int(values[1]);
    l.base_q = int(values[2]);
    l.tool_q = int(values[3]);
    l.base_v = int(values[4]);
    l.tool_v = int(values[5]);
    for (int i = 0; i < 6; ++i)
      l.slider_q[i] = int(values[6 + i]);
    for (int i = 0; i < 12; ++i)
      l.strut_q[i] = int(values[12 + i]);
    l.rates = count == 42;
    for (int i = 0; i < 6; ++i)
      l.slider_v[i] = l.rates ? int(values[24 + i]) : 0;
    for (int i = 0; i < 12; ++i)
      l.strut_v[i] = l.rates ? int(values[30 + i]) : 0;
    std::copy(universal, universal + 54, l.universal);
    const auto in_range = [](int i, int size, int width) { return i >= 0 && i + width <= size; };
    bool ok = in_range(l.base_q, l.nq, 7) && in_range(l.tool_q, l.nq, 7) && in_range(l.base_v, l.nv, 6)
              && in_range(l.tool_v, l.nv, 6);
    for (int i = 0; i < 6; ++i)
      ok &= in_range(l.slider_q[i], l.nq, 1) && in_range(l.slider_v[i], l.nv, 1);
    for (int i = 0; i < 12; ++i)
      ok &= in_range(l.strut_q[i], l.nq, 1) && in_range(l.strut_v[i], l.nv, 1);
    return ok;
  }

  int itd_known_states(
    const double * pack, std::int64_t n, const double * tool_pose, const double * tool_twist,
    const double * tool_acc, const double * base_pose, const double * base_twist, const double * base_acc,
    const ItdLayout & layout, double singular_strut_z_ratio, double * Q, double * V, double * A,
    double * status)
  {
    const double *guides = pack, *z0 = pack + 12, *tool_joints = pack + 18, *lengths = pack + 36,
                 *mode = pack + 42, *stroke_min = pack + 94, *stroke_max = pack + 100;
    const bool check = pack[106] != 0.0;
    for (std::int64_t k = 0; k < n; ++k)
    {
      double * q = Q + k * layout.nq;
      double * v = V + k * layout.nv;
      double * a = A + k * layout.nv;
      double * info = status + 3 * k;
      info[0] = info[1] = info[2] = 0.0;
      std::fill(v, v + layout.nv, 0.0);
      std::fill(a, a + layout.nv, 0.0);
      const pin::SE3 base = se3(base_pose + 16 * k), tool = se3(tool_pose + 16 * k);
      const pin::SE3 tool_in_base = base.actInv(tool);
      xyzquat(base, q + layout.base_q);
      xyzquat(tool_in_base, q + layout.tool_q);
      // known rates: the base's, and the tool's relative to the base (body twists)
      pin::Motion nu_b, acc_b, nu_t, acc_t;
      local_motion(base, base_twist + 6 * k, base_acc + 6 * k, nu_b, acc_b);
      local_motion(tool, tool_twist + 6 * k, tool_acc + 6 * k, nu_t, acc_t);
      const pin::Motion v_joint = nu_t - tool_in_base.actInv(nu_b); // tool twist = X nu_base + v_J
      const pin::Motion a_joint = acc_t - tool_in_base.actInv(acc_b) - nu_t.cross(v_joint);
      Eigen::Map<Vector6>(v + layout.base_v) = nu_b.toVector();
      Eigen::Map<Vector6>(a + layout.base_v) = acc_b.toVector();
      Eigen::Map<Vector6>(v + layout.tool_v) = v_joint.toVector();
      Eigen::Map<Vector6>(a + layout.tool_v) = a_joint.toVector();
      // sliders and universal joints from the closed form, eqs. (1)-(5)
      const Eigen::Matrix3d & rot = tool_in_base.rotation();
      const Eigen::Vector3d & r_tool = tool_in_base.translation();
      for (int i = 0; i < 6; ++i)
      {
        const Eigen::Vector3d rho = rot * Eigen::Vector3d(tool_joints + 3 * i);
        const Eigen::Vector3d r_t = r_tool + rho;
        const double rx = guides[2 * i] - r_t[0], ry = guides[2 * i + 1] - r_t[1]; // eqs. (1)-(2)
        const double rz2 = lengths[i] * lengths[i] - (rx * rx + ry * ry);
        if (rz2 < 0.0)
        {
          info[0] = kStatusUnreachable;
          info[1] = i;
          info[2] = std::sqrt(rx * rx + ry * ry) - lengths[i];
          return int(k);
        }
        const double rz = mode[i] * std::sqrt(rz2); // eq. (3)
        if (std::abs(rz) < singular_strut_z_ratio * lengths[i])
        {
          info[0] = kStatusSingular;
          info[1] = i;
          info[2] = std::abs(rz);
          return int(k);
        }
        const double qi = (r_t[2] + rz) - z0[i]; // eqs. (4)-(5)
        if (check && (qi < stroke_min[i] || qi > stroke_max[i]))
        {
          info[0] = kStatusStroke;
          info[1] = i;
          info[2] = qi;
          return int(k);
        }
        q[layout.slider_q[i]] = qi;
        // strut direction (slider joint -> tool joint) in the universal joint's frame U_i:
        // U_i (sin t2, -sin t1 cos t2, cos t1 cos t2) (closed_form.strut_universal_angles)
        const Eigen::Vector3d d = -Eigen::Vector3d(rx, ry, rz) / lengths[i];
        const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> u(layout.universal + 9 * i);
        const Eigen::Vector3d dl = u.transpose() * d;
        const double t1 = std::atan2(-dl[1], dl[2]);
        q[layout.strut_q[2 * i + 1]] = std::asin(std::clamp(dl[0], -1.0, 1.0));
        q[layout.strut_q[2 * i]] = t1;
        if (!layout.rates)
          continue;
        // the passive rates in closed form (strut_rates): the tool joint's velocity and
        // classical acceleration relative to the base, base axes
        const double c1 = std::cos(t1), s1 = std::sin(t1);
        const Eigen::Vector3d a1 = u.col(0), a2 = u * Eigen::Vector3d(0.0, c1, s1), e3 = u * Eigen::Vector3d(0.0, -s1, c1);
        const double d_e3 = d.dot(e3); // cos t2
        if (!(std::abs(d_e3) >= 1e-3))
        {
          info[0] = kStatusRates; // near the gimbal lock: the generic completion decides
          info[1] = i;
          info[2] = d_e3;
          return int(k);
        }
        const Eigen::Vector3d tj(tool_joints + 3 * i), vl = v_joint.linear(), w = v_joint.angular();
        const Eigen::Vector3d vel_local = vl + w.cross(tj);
        const Eigen::Vector3d vel = rot * vel_local;
        const Eigen::Vector3d acc = rot * (a_joint.linear() + a_joint.angular().cross(tj) + w.cross(vel_local));
        const Eigen::Vector3d x = strut_rates(vel, d, a1, a2, lengths[i], d_e3);
        const Eigen::Vector3d om = x[1] * a1 + x[2] * a2; // the strut's angular velocity, base axes
        // u'' = qddot e_z + L (wdot x d + w x (w x d)), wdot = t1ddot a1 + t2ddot a2 + t1dot t2dot e3
        const Eigen::Vector3d rhs = acc - lengths[i] * (x[1] * x[2] * e3.cross(d) + om.cross(om.cross(d)));
        const Eigen::Vector3d y = strut_rates(rhs, d, a1, a2, lengths[i], d_e3);
        v[layout.slider_v[i]] = x[0];
        v[layout.strut_v[2 * i]] = x[1];
        v[layout.strut_v[2 * i + 1]] = x[2];
        a[layout.slider_v[i]] = y[0];
        a[layout.strut_v[2 * i]] = y[1];
        a[layout.strut_v[2 * i + 1]] = y[2];
      }
    }
    return -1;
  }
} // namespace itd_pin_itd2
