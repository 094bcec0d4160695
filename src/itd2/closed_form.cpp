// The ITD II's closed-form inverse dynamics, sample by sample: eqs. (1)-(19) of "Disturbance
// Feed Forward Control of a Handheld Parallel Robot" (ICINCO 2007); docs/MODEL.md derives
// them. The same arithmetic, in the same order, as the NumPy reference
// (itd_pin/robots/itd2/kinematics.py, itd_pin/robots/itd2/dynamics.py); plain scalar loops,
// no allocation per sample, -O3 without fast-math (results within 1e-14 of the reference:
// tests/robots/itd2/test_fast.py). Part of the ITD's own module, itd_pin.robots.itd2._kernels.
#include "closed_form.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <system_error>
#include <thread>
#include <vector>

namespace itd_pin_itd2
{
  namespace
  {
    inline void cross(
      double a0, double a1, double a2, double b0, double b1, double b2, double & c0, double & c1, double & c2)
    {
      c0 = a1 * b2 - a2 * b1;
      c1 = a2 * b0 - a0 * b2;
      c2 = a0 * b1 - a1 * b0;
    }

    // Solve a (6 x 6, row-major) x = b (6 x 3, row-major) in place: Gaussian elimination with
    // partial pivoting; false when a pivot falls below singular_pivot x the largest entry.
    bool solve6(double * a, double * b, double singular_pivot)
    {
      constexpr int n = 6, k = 3;
      double scale = 0.0;
      for (int r = 0; r < n * n; ++r)
        scale = std::max(scale, std::abs(a[r]));
      for (int col = 0; col < n; ++col)
      {
        int piv = col;
        double best = std::abs(a[col * n + col]);
        for (int r = col + 1; r < n; ++r)
          if (std::abs(a[r * n + col]) > best)
          {
            best = std::abs(a[r * n + col]);
            piv = r;
          }
        if (best <= singular_pivot * scale) // numerically singular (cond ~ 1 / singular_pivot)
          return false;
        if (piv != col)
        {
          for (int c = 0; c < n; ++c)
            std::swap(a[col * n + c], a[piv * n + c]);
          for (int c = 0; c < k; ++c)
            std::swap(b[col * k + c], b[piv * k + c]);
        }
        const double inv = 1.0 / a[col * n + col];
        for (int r = col + 1; r < n; ++r)
        {
          const double f = a[r * n + col] * inv;
          if (f != 0.0)
          {
            for (int c = col; c < n; ++c)
              a[r * n + c] -= f * a[col * n + c];
            for (int c = 0; c < k; ++c)
              b[r * k + c] -= f * b[col * k + c];
          }
        }
      }
      for (int col = n - 1; col >= 0; --col)
      {
        const double inv = 1.0 / a[col * n + col];
        for (int c = 0; c < k; ++c)
        {
          double s = b[col * k + c];
          for (int r = col + 1; r < n; ++r)
            s -= a[col * n + r] * b[r * k + c];
          b[col * k + c] = s * inv;
        }
      }
      return true;
    }

    struct Params
    {
      const double *guides, *z0, *tool_joints, *lengths, *mode;
      double tool_mass;
      const double *tool_com, *tool_inertia, *slider_mass, *slider_com, *strut_mass, *gravity;
      const double *stroke_min, *stroke_max;
      bool check;

      explicit Params(const double * p)
      : guides(p), z0(p + 12), tool_joints(p + 18), lengths(p + 36), mode(p + 42), tool_mass(p[48]),
        tool_com(p + 49), tool_inertia(p + 52), slider_mass(p + 61), slider_com(p + 67), strut_mass(p + 85),
        gravity(p + 91), stroke_min(p + 94), stroke_max(p + 100), check(p[106] != 0.0)
      {
      }
    };

    // tool_in_base's rotation rot (3 x 3) and origin r_tool (base axes) from world poses (4 x 4)
    void relative_pose(const double * tool_pose, const double * base_pose, double * rot, double * r_tool)
    {
      auto rb = [&](int r, int c) { return base_pose[4 * r + c]; };
      for (int a = 0; a < 3; ++a)
      {
        r_tool[a] = 0.0;
        for (int b = 0; b < 3; ++b)
        {
          r_tool[a] += rb(b, a) * (tool_pose[4 * b + 3] - base_pose[4 * b + 3]);
          double s = 0.0;
          for (int c = 0; c < 3; ++c)
            s += rb(c, a) * tool_pose[4 * c + b];
          rot[3 * a + b] = s;
        }
      }
    }

    // a world 6-vector x (linear, angular) in base axes
    void to_base(const double * base_pose, const double * x, double * lin, double * ang)
    {
      auto rb = [&](int r, int c) { return base_pose[4 * r + c]; };
      for (int a = 0; a < 3; ++a)
      {
        lin[a] = rb(0, a) * x[0] + rb(1, a) * x[1] + rb(2, a) * x[2];
        ang[a] = rb(0, a) * x[3] + rb(1, a) * x[4] + rb(2, a) * x[5];
      }
    }

    // The tool's own centre of mass ct, first moment mc = m ct and inertia io about its origin
    // (R I R^T + m (|c|^2 1 - c c^T)), base axes, for the tool_in_base rotation rot (3 x 3).
    void tool_own_inertia(const Params & P, const double * rot, double * ct, double * mc, double * io)
    {
      for (int a = 0; a < 3; ++a)
      {
        ct[a] = rot[3 * a] * P.tool_com[0] + rot[3 * a + 1] * P.tool_com[1] + rot[3 * a + 2] * P.tool_com[2];
        mc[a] = P.tool_mass * ct[a];
      }
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
        {
          double s = 0.0;
          for (int c = 0; c < 3; ++c)
            for (int d = 0; d < 3; ++d)
              s += rot[3 * a + c] * P.tool_inertia[3 * c + d] * rot[3 * b + d];
          io[3 * a + b] = s;
        }
      const double cc = ct[0] * ct[0] + ct[1] * ct[1] + ct[2] * ct[2];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          io[3 * a + b] += P.tool_mass * ((a == b ? cc : 0.0) - ct[a] * ct[b]);
    }

    // One sample; out (7 x 6), qout (6), info (3).
    void sample(
      const Params & P, const double * tool_pose, const double * tool_twist, const double * tool_acc,
      const double * base_pose, const double * base_twist, const double * base_acc, double z_ratio,
      double singular_pivot, double * out, double * qout, double * info)
    {
      auto rb = [&](int r, int c) { return base_pose[4 * r + c]; };
      double rot[9], r_tool[3], vt[3], wt[3], at[3], alt[3], vb[3], wb[3], ab[3], alb[3], gb[3];
      double jt[36], mc[3], ct[3], rho[3], com[3], io[9], rhs[18];
      // ---- relative pose and {B'} quantities (base axes)
      relative_pose(tool_pose, base_pose, rot, r_tool);
      to_base(base_pose, tool_twist, vt, wt);
      to_base(base_pose, tool_acc, at, alt);
      to_base(base_pose, base_twist, vb, wb);
      to_base(base_pose, base_acc, ab, alb);
      for (int a = 0; a < 3; ++a)
        gb[a] = rb(0, a) * P.gravity[0] + rb(1, a) * P.gravity[1] + rb(2, a) * P.gravity[2];
      double m_total = P.tool_mass;
      // tool's own centre of mass and inertia, rotated into base axes
      tool_own_inertia(P, rot, ct, mc, io);

      for (int i = 0; i < 42; ++i)
        out[i] = 0.0;
      double c0, c1, c2, d0, d1, d2, w0, w1, w2;
      for (int i = 0; i < 6; ++i)
      {
        // ---- pose, eqs. (1)-(5)
        const double * tj = P.tool_joints + 3 * i;
        for (int a = 0; a < 3; ++a)
          rho[a] = rot[3 * a] * tj[0] + rot[3 * a + 1] * tj[1] + rot[3 * a + 2] * tj[2];
        const double rt0 = r_tool[0] + rho[0], rt1 = r_tool[1] + rho[1], rt2 = r_tool[2] + rho[2];
        const double rx = P.guides[2 * i] - rt0; // eqs. (1)-(2)
        const double ry = P.guides[2 * i + 1] - rt1;
        const double rz2 = P.lengths[i] * P.lengths[i] - rx * rx - ry * ry;
        if (rz2 < 0.0)
        {
          info[0] = kStatusUnreachable;
          info[1] = i;
          info[2] = std::sqrt(rx * rx + ry * ry) - P.lengths[i];
          return;
        }
        const double rz = P.mode[i] * std::sqrt(rz2); // eq. (3)
        if (std::abs(rz) < z_ratio * P.lengths[i])
        {
          info[0] = kStatusSingular;
          info[1] = i;
          info[2] = std::abs(rz);
          return;
        }
        const double rs0 = P.guides[2 * i], rs1 = P.guides[2 * i + 1], rs2 = rt2 + rz; // eq. (4)
        qout[i] = rs2 - P.z0[i];                                                        // eq. (5)
        if (P.check && (qout[i] < P.stroke_min[i] || qout[i] > P.stroke_max[i]))
        {
          info[0] = kStatusStroke;
          info[1] = i;
          info[2] = qout[i];
          return;
        }
        // ---- velocity, eqs. (6)-(7)
        cross(wt[0], wt[1], wt[2], rho[0], rho[1], rho[2], c0, c1, c2);
        const double vt0 = vt[0] + c0, vt1 = vt[1] + c1, vt2 = vt[2] + c2;
        cross(wb[0], wb[1], wb[2], rs0, rs1, rs2, c0, c1, c2);
        const double vb0 = vb[0] + c0, vb1 = vb[1] + c1, vb2 = vb[2] + c2;
        const double vx = vb0 - vt0;
        const double vy = vb1 - vt1;
        const double vz = -(rx * vx + ry * vy) / rz; // eq. (6)
        const double qd = vz + vt2 - vb2;             // eq. (7)
        const double v2 = vx * vx + vy * vy + vz * vz;
        // ---- acceleration parts, eqs. (8)-(16), as r_st . x / r_z
        cross(alb[0], alb[1], alb[2], rs0, rs1, rs2, c0, c1, c2);
        const double bi0 = ab[0] + c0, bi1 = ab[1] + c1, bi2 = ab[2] + c2; // eq. (8)
        cross(wb[0], wb[1], wb[2], rs0, rs1, rs2, w0, w1, w2);
        double bc0, bc1, bc2;
        cross(wb[0], wb[1], wb[2], w0, w1, w2, bc0, bc1, bc2); // eq. (9)
        const double co0 = 2.0 * wb[1] * qd, co1 = -2.0 * wb[0] * qd; // eqs. (10)-(11)
        cross(alt[0], alt[1], alt[2], rho[0], rho[1], rho[2], c0, c1, c2);
        const double ti0 = at[0] + c0, ti1 = at[1] + c1, ti2 = at[2] + c2;
        cross(wt[0], wt[1], wt[2], rho[0], rho[1], rho[2], w0, w1, w2);
        double tc0, tc1, tc2;
        cross(wt[0], wt[1], wt[2], w0, w1, w2, tc0, tc1, tc2);
        const double q_in = -(rx * (bi0 - ti0) + ry * (bi1 - ti1) + rz * (bi2 - ti2)) / rz;
        const double q_ce = -(rx * (bc0 - tc0) + ry * (bc1 - tc1) + rz * (bc2 - tc2)) / rz;
        const double q_co = -(rx * co0 + ry * co1) / rz;
        const double q_no = -v2 / rz; // eq. (15) folded into (14)
        // ---- slider, eqs. (17) and (19)
        const double oc0 = P.slider_com[3 * i], oc1 = P.slider_com[3 * i + 1], oc2 = P.slider_com[3 * i + 2];
        const double e2 = alb[0] * oc1 - alb[1] * oc0; // (alpha_B x r_scg)_z
        cross(wb[0], wb[1], wb[2], oc0, oc1, oc2, w0, w1, w2);
        const double f2 = wb[0] * w1 - wb[1] * w0; // (omega_B x (omega_B x r_scg))_z
        const double ms = P.slider_mass[i];
        const double mh = 0.5 * P.strut_mass[i];
        const double j_in = q_in + bi2;
        const double j_ce = q_ce + bc2;
        out[6 + i] = ms * (j_in + e2) + mh * j_in;
        out[12 + i] = ms * (j_ce + f2) + mh * j_ce;
        out[18 + i] = (ms + mh) * q_co;
        out[24 + i] = (ms + mh) * q_no;
        out[30 + i] = -(ms + mh) * gb[2];
        // ---- tool-side strut half and the Jacobian row, eq. (18)
        m_total += mh;
        mc[0] += mh * rho[0];
        mc[1] += mh * rho[1];
        mc[2] += mh * rho[2];
        const double rr = rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2];
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b)
            io[3 * a + b] += mh * ((a == b ? rr : 0.0) - rho[a] * rho[b]);
        double g0, g1, g2;
        cross(rho[0], rho[1], rho[2], rx, ry, rz, g0, g1, g2);
        jt[i] = rx / rz; // J^T, row-major: jt[r * 6 + i]
        jt[6 + i] = ry / rz;
        jt[12 + i] = 1.0;
        jt[18 + i] = g0 / rz;
        jt[24 + i] = g1 / rz;
        jt[30 + i] = g2 / rz;
      }

      // ---- tool wrenches: inertial, centripetal, gravity (rhs columns 0, 1, 2)
      for (int a = 0; a < 3; ++a)
        com[a] = mc[a] / m_total;
      cross(alt[0], alt[1], alt[2], mc[0], mc[1], mc[2], c0, c1, c2);
      cross(mc[0], mc[1], mc[2], at[0], at[1], at[2], d0, d1, d2);
      for (int a = 0; a < 3; ++a)
      {
        rhs[3 * a] = m_total * at[a];
        rhs[3 * (3 + a)] = io[3 * a] * alt[0] + io[3 * a + 1] * alt[1] + io[3 * a + 2] * alt[2];
      }
      rhs[0] += c0;
      rhs[3] += c1;
      rhs[6] += c2;
      rhs[9] += d0;
      rhs[12] += d1;
      rhs[15] += d2;
      cross(wt[0], wt[1], wt[2], com[0], com[1], com[2], w0, w1, w2);
      cross(wt[0], wt[1], wt[2], w0, w1, w2, c0, c1, c2);
      const double i0 = io[0] * wt[0] + io[1] * wt[1] + io[2] * wt[2];
      const double i1 = io[3] * wt[0] + io[4] * wt[1] + io[5] * wt[2];
      const double i2 = io[6] * wt[0] + io[7] * wt[1] + io[8] * wt[2];
      cross(wt[0], wt[1], wt[2], i0, i1, i2, d0, d1, d2);
      rhs[1] = m_total * c0;
      rhs[4] = m_total * c1;
      rhs[7] = m_total * c2;
      rhs[10] = d0;
      rhs[13] = d1;
      rhs[16] = d2;
      cross(com[0], com[1], com[2], gb[0], gb[1], gb[2], c0, c1, c2);
      rhs[2] = -m_total * gb[0];
      rhs[5] = -m_total * gb[1];
      rhs[8] = -m_total * gb[2];
      rhs[11] = -m_total * c0;
      rhs[14] = -m_total * c1;
      rhs[17] = -m_total * c2;
      if (!solve6(jt, rhs, singular_pivot))
      {
        info[0] = kStatusJacobian;
        return;
      }
      for (int i = 0; i < 6; ++i)
      {
        out[i] = rhs[3 * i];
        out[12 + i] += rhs[3 * i + 1];
        out[30 + i] += rhs[3 * i + 2];
        out[36 + i] = out[i] + out[6 + i] + out[12 + i] + out[18 + i] + out[24 + i] + out[30 + i];
      }
      info[0] = kStatusOk;
    }

    void range(
      const Params & P, std::int64_t begin, std::int64_t end, const double * tool_pose, const double * tool_twist,
      const double * tool_acc, const double * base_pose, const double * base_twist, const double * base_acc,
      double z_ratio, double singular_pivot, double * forces, double * q, double * status)
    {
      for (std::int64_t k = begin; k < end; ++k)
      {
        status[3 * k] = status[3 * k + 1] = status[3 * k + 2] = 0.0;
        sample(
          P, tool_pose + 16 * k, tool_twist + 6 * k, tool_acc + 6 * k, base_pose + 16 * k, base_twist + 6 * k,
          base_acc + 6 * k, z_ratio, singular_pivot, forces + 42 * k, q + 6 * k, status + 3 * k);
      }
    }
  } // namespace

  // ---- a controller's references: q (eqs. 1-5), qd (eqs. 6-7) and the PD servo's
  // M_q = J^-T M_T J^-1 + diag(m_s + m / 2) (the lumped model) per sample; the NumPy
  // reference: kinematics.slider_rates, dynamics.actuator_mass_matrix_closed_form
  std::int64_t closed_form_references_batch(
    const double * pack, std::int64_t n, const double * tool_pose, const double * tool_twist,
    const double * base_pose, const double * base_twist, double z_ratio, double * q, double * qd,
    double * mass, double * bound)
  {
    const Params P(pack);
    std::int64_t failed = -1;
    for (std::int64_t k = 0; k < n; ++k)
    {
      const double *tp = tool_pose + 16 * k, *bp = base_pose + 16 * k;
      const double *tt = tool_twist + 6 * k, *bt = base_twist + 6 * k;
      double * M = mass + 36 * k;
      double rot[9], r_tool[3], vt[3], wt[3], vb[3], wb[3], ct[3], mc[3], io[9], rho[3];
      double J[36], lu[36], inv[36], S[36], X[36], diag[6];
      // relative pose and {B'} twists (base axes), as _to_base_frame
      relative_pose(tp, bp, rot, r_tool);
      to_base(bp, tt, vt, wt);
      to_base(bp, bt, vb, wb);
      // tool inertia about its origin with the struts' tool-side halves (tool_inertia)
      double m_total = P.tool_mass;
      tool_own_inertia(P, rot, ct, mc, io);
      bool ok = true;
      double c0, c1, c2;
      for (int i = 0; i < 6 && ok; ++i)
      {
        // pose, eqs. (1)-(5)
        const double * tj = P.tool_joints + 3 * i;
        for (int a = 0; a < 3; ++a)
          rho[a] = rot[3 * a] * tj[0] + rot[3 * a + 1] * tj[1] + rot[3 * a + 2] * tj[2];
        const double rt0 = r_tool[0] + rho[0], rt1 = r_tool[1] + rho[1], rt2 = r_tool[2] + rho[2];
        const double rx = P.guides[2 * i] - rt0;
        const double ry = P.guides[2 * i + 1] - rt1;
        const double rz2 = P.lengths[i] * P.lengths[i] - rx * rx - ry * ry;
        const double rz = P.mode[i] * std::sqrt(std::max(rz2, 0.0));
        ok = rz2 >= 0.0 && !(std::abs(rz) < z_ratio * P.lengths[i]);
        const double rs0 = P.guides[2 * i], rs1 = P.guides[2 * i + 1], rs2 = rt2 + rz;
        q[6 * k + i] = rs2 - P.z0[i];
        // velocity, eqs. (6)-(7)
        cross(wt[0], wt[1], wt[2], rho[0], rho[1], rho[2], c0, c1, c2);
        const double vt0 = vt[0] + c0, vt1 = vt[1] + c1, vt2 = vt[2] + c2;
        cross(wb[0], wb[1], wb[2], rs0, rs1, rs2, c0, c1, c2);
        const double vb0 = vb[0] + c0, vb1 = vb[1] + c1, vb2 = vb[2] + c2;
        const double vx = vb0 - vt0, vy = vb1 - vt1;
        const double vz = -(rx * vx + ry * vy) / rz;
        qd[6 * k + i] = vz + vt2 - vb2;
        // the Jacobian row [r_st, rho x r_st] / r_st,z and the tool-side strut half
        double g0, g1, g2;
        cross(rho[0], rho[1], rho[2], rx, ry, rz, g0, g1, g2);
        const double row[6] = {rx / rz, ry / rz, 1.0, g0 / rz, g1 / rz, g2 / rz};
        for (int c = 0; c < 6; ++c)
          J[6 * i + c] = row[c];
        const double mh = 0.5 * P.strut_mass[i];
        m_total += mh;
        for (int a = 0; a < 3; ++a)
          mc[a] += mh * rho[a];
        const double rr = rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2];
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b)
            io[3 * a + b] += mh * ((a == b ? rr : 0.0) - rho[a] * rho[b]);
        diag[i] = P.slider_mass[i] + mh;
      }
      // J^-1 by Gaussian elimination with partial pivoting (identity right-hand sides)
      for (int r = 0; r < 36; ++r)
      {
        lu[r] = J[r];
        inv[r] = (r % 7 == 0) ? 1.0 : 0.0;
      }
      for (int col = 0; col < 6 && ok; ++col)
      {
        int piv = col;
        for (int r = col + 1; r < 6; ++r)
          if (std::abs(lu[6 * r + col]) > std::abs(lu[6 * piv + col]))
            piv = r;
        ok = lu[6 * piv + col] != 0.0;
        if (!ok)
          break;
        if (piv != col)
          for (int c = 0; c < 6; ++c)
          {
            std::swap(lu[6 * col + c], lu[6 * piv + c]);
            std::swap(inv[6 * col + c], inv[6 * piv + c]);
          }
        for (int r = col + 1; r < 6; ++r)
        {
          const double f = lu[6 * r + col] / lu[6 * col + col];
          if (f != 0.0)
            for (int c = 0; c < 6; ++c)
            {
              lu[6 * r + c] -= f * lu[6 * col + c];
              inv[6 * r + c] -= f * inv[6 * col + c];
            }
        }
      }
      for (int col = 5; col >= 0 && ok; --col)
        for (int c = 0; c < 6; ++c)
        {
          double s = inv[6 * col + c];
          for (int r = col + 1; r < 6; ++r)
            s -= lu[6 * col + r] * inv[6 * r + c];
          inv[6 * col + c] = s / lu[6 * col + col];
        }
      // the Frobenius bound |J|_F |J^-1|_F >= cond_2(J): the caller's conditioning check
      double nj = 0.0, ni = 0.0;
      for (int r = 0; r < 36; ++r)
      {
        nj += J[r] * J[r];
        ni += inv[r] * inv[r];
      }
      bound[k] = ok ? std::sqrt(nj) * std::sqrt(ni) : std::numeric_limits<double>::quiet_NaN();
      if (!ok)
      {
        if (failed < 0)
          failed = k;
        continue;
      }
      // the spatial inertia [[m 1, -[m c]x], [[m c]x, I_o]] (linear, then angular)
      for (int r = 0; r < 36; ++r)
        S[r] = 0.0;
      for (int a = 0; a < 3; ++a)
      {
        S[6 * a + a] = m_total;
        for (int b = 0; b < 3; ++b)
          S[6 * (3 + a) + 3 + b] = io[3 * a + b];
      }
      const double sk[9] = {0.0, -mc[2], mc[1], mc[2], 0.0, -mc[0], -mc[1], mc[0], 0.0};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
        {
          S[6 * a + 3 + b] = -sk[3 * a + b];
          S[6 * (3 + a) + b] = sk[3 * a + b];
        }
      // M = J^-T S J^-1 + diag
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 6; ++c)
        {
          double s = 0.0;
          for (int j = 0; j < 6; ++j)
            s += S[6 * r + j] * inv[6 * j + c];
          X[6 * r + c] = s;
        }
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 6; ++c)
        {
          double s = 0.0;
          for (int j = 0; j < 6; ++j)
            s += inv[6 * j + r] * X[6 * j + c];
          M[6 * r + c] = s + (r == c ? diag[r] : 0.0);
        }
    }
    return failed;
  }

  std::int64_t closed_form_batch(
    const double * pack, std::int64_t n, const double * tool_pose, const double * tool_twist,
    const double * tool_acc, const double * base_pose, const double * base_twist, const double * base_acc,
    double z_ratio, double singular_pivot, double * forces, double * q, double * status, int threads)
  {
    const Params P(pack);
    const auto first_failure = [n, status]() -> std::int64_t {
      for (std::int64_t k = 0; k < n; ++k)
        if (status[3 * k] != 0.0)
          return k;
      return -1;
    };
    threads = int(std::max<std::int64_t>(1, std::min<std::int64_t>(threads, n)));
    if (threads == 1)
    {
      range(
        P, 0, n, tool_pose, tool_twist, tool_acc, base_pose, base_twist, base_acc, z_ratio, singular_pivot,
        forces, q, status);
      return first_failure();
    }
    // the samples in chunks handed out one at a time: a thread that the machine's other
    // work delays takes fewer chunks instead of holding the others up
    const std::int64_t chunk = std::max<std::int64_t>(256, n / (16 * threads));
    std::atomic<std::int64_t> next{0};
    const auto work = [&]() {
      for (std::int64_t begin = next.fetch_add(chunk); begin < n; begin = next.fetch_add(chunk))
        range(
          P, begin, std::min(n, begin + chunk), tool_pose, tool_twist, tool_acc, base_pose, base_twist, base_acc,
          z_ratio, singular_pivot, forces, q, status);
    };
    std::vector<std::thread> pool;
    pool.reserve(std::size_t(threads - 1));
    try
    {
      for (int t = 1; t < threads; ++t)
        pool.emplace_back(work);
    }
    catch (const std::system_error &)
    {
      // the system refused a thread (a limit on threads or memory): the chunks are shared,
      // so those already started and this one do all the work
    }
    work();
    for (auto & th : pool)
      th.join();
    return first_failure();
  }
} // namespace itd_pin_itd2
