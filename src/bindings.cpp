// The nanobind module itd_pin._core (see itd_pin/compiled.py for the Python side).
// Arrays cross by reference where numpy's layout allows (contiguous float64 vectors and
// C-contiguous matrices, int64 index arrays), by copy otherwise; results are written into
// arrays the caller allocated (a numpy array made in C++ costs ~1 us, more than a solve).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <nanobind/ndarray.h>

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "core.hpp"
#include "closed_form.hpp"

namespace nb = nanobind;
using namespace itd_pin_core;

NB_MODULE(_core, m)
{
  m.doc() = "itd-pin's compiled closed-chain core (C++ on Pinocchio's API); see itd_pin.compiled";
  m.attr("pinocchio_version") = ITD_PINOCCHIO_WHEEL_VERSION;

  nb::class_<ClosedLoopCore>(m, "ClosedLoopCore")
    .def(
      nb::init<
        const std::string &, const std::vector<int> &, const std::vector<int> &,
        const std::vector<Eigen::Matrix4d> &, const std::vector<int> &, const std::vector<Eigen::Matrix4d> &>(),
      nb::arg("model_string"), nb::arg("sizes"), nb::arg("joints1"), nb::arg("placements1"),
      nb::arg("joints2"), nb::arg("placements2"))
    .def(
      "__init__",
      [](ClosedLoopCore * self, nb::bytes model_binary, const std::vector<int> & sizes,
         const std::vector<int> & joints1, const std::vector<Eigen::Matrix4d> & placements1,
         const std::vector<int> & joints2, const std::vector<Eigen::Matrix4d> & placements2) {
        // the model as the bytes of its binary archive (pin.Model.saveToBinary)
        new (self) ClosedLoopCore(
          std::string(model_binary.c_str(), model_binary.size()), sizes, joints1, placements1, joints2,
          placements2, true);
      },
      nb::arg("model_binary"), nb::arg("sizes"), nb::arg("joints1"), nb::arg("placements1"),
      nb::arg("joints2"), nb::arg("placements2"))
    .def_prop_ro("nq", &ClosedLoopCore::nq)
    .def_prop_ro("nv", &ClosedLoopCore::nv)
    .def_prop_ro("n_constraints", &ClosedLoopCore::n_constraints)
    .def_prop_ro("n_loops", &ClosedLoopCore::n_loops)
    .def("residual", [](ClosedLoopCore & self, const VecRef & q) { return self.residual(q); }, nb::arg("q"))
    .def(
      "jacobian", [](ClosedLoopCore & self, const VecRef & q) { return Mat(self.jacobian(q)); },
      nb::arg("q"))
    .def(
      "drift", [](ClosedLoopCore & self, const VecRef & q, const VecRef & v) { return self.drift(q, v); },
      nb::arg("q"), nb::arg("v"))
    .def(
      "frame_poses_into",
      [](ClosedLoopCore & self, const RowMatRef & Q, const IVecRef & frames,
         nb::ndarray<double, nb::ndim<4>, nb::c_contig, nb::device::cpu> out) {
        // out: (k, n_frames, 4, 4), allocated by the caller
        if (out.shape(0) != std::size_t(Q.rows()) || out.shape(1) != std::size_t(frames.size())
            || out.shape(2) != 4 || out.shape(3) != 4)
          throw std::invalid_argument("out: expected shape (k, n_frames, 4, 4)");
        double * data = out.data();
        nb::gil_scoped_release release;
        self.frame_poses(Q, frames, data);
      },
      nb::arg("q"), nb::arg("frames"), nb::arg("out"))
    .def(
      "inverse_dynamics",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & a,
         const IVecRef & actuated, const IVecRef & root) {
        IdResult r;
        self.inverse_dynamics(q, v, a, actuated, root, r);
        return std::make_tuple(r.actuator, r.closure, r.root, r.tau, r.residual);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("actuated"), nb::arg("root"))
    .def(
      "inverse_dynamics_into",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & a,
         const IVecRef & actuated, const IVecRef & root, double tol, VecOut out) {
        // out: [actuator (n_a), closure (n_c), root wrench (n_r or 6), tau (nv), residual]; the
        // caller allocates it (a numpy array made here would cost more than the solve)
        self.check_vector(q, self.nq(), "q");
        self.check_vector(v, self.nv(), "v");
        self.check_vector(a, self.nv(), "a");
        self.check_indices(actuated, "actuated_v");
        self.check_indices(root, "root_v");
        const Eigen::Index na = actuated.size(), nc = self.n_constraints(), nr = root.size() ? root.size() : 6;
        if (out.size() != na + nc + nr + self.nv() + 1)
          throw std::invalid_argument("out");
        IdResult & r = self.scratch();
        self.inverse_dynamics(q, v, a, actuated, root, r);
        out.head(na) = r.actuator;
        out.segment(na, nc) = r.closure;
        out.segment(na + nc, nr) = r.root;
        out.segment(na + nc + nr, self.nv()) = r.tau;
        out[out.size() - 1] = r.residual;
        return r.residual <= tol * std::max(1.0, r.tau.cwiseAbs().maxCoeff());
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("actuated"), nb::arg("root"), nb::arg("tol"),
      nb::arg("out"))
    .def(
      "inverse_dynamics_batch",
      [](ClosedLoopCore & self, const RowMatRef & Q, const RowMatRef & V, const RowMatRef & A,
         const IVecRef & actuated, const IVecRef & root) {
        return self.inverse_dynamics_batch(Q, V, A, actuated, root);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("actuated"), nb::arg("root"))
    .def(
      "complete",
      [](ClosedLoopCore & self, const VecRef & q, Vec v, Vec a, const IVecRef & free) {
        self.jacobian(q);
        if (!self.complete_velocity_inplace(v, free))
          return std::make_tuple(v, a, 1);
        if (!self.complete_acceleration_inplace(q, v, a, free))
          return std::make_tuple(v, a, 2);
        return std::make_tuple(v, a, 0);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("free"))
    .def(
      "complete_and_solve",
      [](ClosedLoopCore & self, const VecRef & q, Vec v, Vec a, const IVecRef & free,
         const IVecRef & actuated, const IVecRef & root) {
        IdResult r;
        const int status = self.complete_and_solve(v, a, q, free, actuated, root, r);
        return std::make_tuple(status, v, a, r.actuator, r.closure, r.root, r.tau, r.residual);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("free"), nb::arg("actuated"), nb::arg("root"))
    .def(
      "complete_and_solve_batch",
      [](ClosedLoopCore & self, const RowMatRef & Q, RowMat V, RowMat A, const IVecRef & free,
         const IVecRef & actuated, const IVecRef & root) {
        const Eigen::Index n = Q.rows();
        RowMat act(n, actuated.size()), clo(n, self.n_constraints()), rw(n, root.size() ? root.size() : 6),
          tau(n, self.nv());
        Vec res(n);
        IVec status(n);
        IdResult r;
        Vec v, a;
        for (Eigen::Index k = 0; k < n; ++k)
        {
          v = V.row(k).transpose();
          a = A.row(k).transpose();
          status[k] = self.complete_and_solve(v, a, Q.row(k).transpose(), free, actuated, root, r);
          if (status[k] != 0)
          {
            res[k] = std::numeric_limits<double>::quiet_NaN();
            continue;
          }
          V.row(k) = v.transpose();
          A.row(k) = a.transpose();
          act.row(k) = r.actuator.transpose();
          clo.row(k) = r.closure.transpose();
          rw.row(k) = r.root.transpose();
          tau.row(k) = r.tau.transpose();
          res[k] = r.residual;
        }
        return std::make_tuple(status, V, A, act, clo, rw, tau, res);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("free"), nb::arg("actuated"), nb::arg("root"))
    .def(
      "complete_and_solve_batch_into",
      [](ClosedLoopCore & self, const RowMatRef & Q, RowMatOut V, RowMatOut A, const IVecRef & free,
         const IVecRef & actuated, const IVecRef & root, RowMatOut act, RowMatOut clo, RowMatOut rw,
         RowMatOut tau, VecOut res, double tol) {
        // V, A: the known entries in, completed out; the results into the caller's arrays;
        // returns (first singular state, first state whose force system is not solved to
        // tol x max(1, |tau|)), -1 for none (the caller raises the Python path's errors)
        const Eigen::Index n = Q.rows(), nr = root.size() ? root.size() : 6;
        self.check_indices(free, "free");
        self.check_indices(actuated, "actuated_v");
        self.check_indices(root, "root_v");
        if (
          Q.cols() != self.nq() || V.rows() != n || V.cols() != self.nv() || A.rows() != n || A.cols() != self.nv()
          || act.rows() != n || act.cols() != actuated.size() || clo.rows() != n || clo.cols() != self.n_constraints()
          || rw.rows() != n || rw.cols() != nr || tau.rows() != n || tau.cols() != self.nv() || res.size() != n)
          throw std::invalid_argument("complete_and_solve_batch_into: inconsistent shapes");
        IdResult & r = self.scratch();
        Vec v, a;
        for (Eigen::Index k = 0; k < n; ++k)
        {
          v = V.row(k).transpose();
          a = A.row(k).transpose();
          if (self.complete_and_solve(v, a, Q.row(k).transpose(), free, actuated, root, r) != 0)
            return std::make_tuple(int(k), -1);
          V.row(k) = v.transpose();
          A.row(k) = a.transpose();
          act.row(k) = r.actuator.transpose();
          clo.row(k) = r.closure.transpose();
          rw.row(k) = r.root.transpose();
          tau.row(k) = r.tau.transpose();
          res[k] = r.residual;
          if (!(r.residual <= tol * std::max(1.0, r.tau.cwiseAbs().maxCoeff())))
            return std::make_tuple(-1, int(k));
        }
        return std::make_tuple(-1, -1);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("free"), nb::arg("actuated"), nb::arg("root"),
      nb::arg("actuator_out"), nb::arg("closure_out"), nb::arg("root_out"), nb::arg("tau_out"),
      nb::arg("residual_out"), nb::arg("tol"))
    .def(
      "project",
      [](ClosedLoopCore & self, Vec q, const IVecRef & free, double tol, int max_iter) {
        Vec res = self.residual(q);
        const bool ok = self.project(q, free, tol, max_iter, res);
        return std::make_tuple(q, res, ok);
      },
      nb::arg("q"), nb::arg("free"), nb::arg("tol"), nb::arg("max_iter"))
    .def(
      "init_plant",
      [](ClosedLoopCore & self, int root_joint, const IVecRef & actuated, const VecRef & viscous,
         const VecRef & coulomb, double smoothing, bool friction, double step, double projection_tol,
         double max_drift, double prox_accuracy, double prox_mu, int prox_max_iter, int stages) {
        if (stages != 3 && stages != 4)
          throw std::invalid_argument("stages must be 3 (Kutta's RK3) or 4 (RK4)");
        self.init_plant(
          root_joint, actuated, viscous, coulomb, smoothing, friction, step, projection_tol, max_drift,
          prox_accuracy, prox_mu, prox_max_iter, stages);
      },
      nb::arg("root_joint"), nb::arg("actuated"), nb::arg("viscous"), nb::arg("coulomb"), nb::arg("smoothing"),
      nb::arg("friction"), nb::arg("step"), nb::arg("projection_tol"), nb::arg("max_drift"),
      nb::arg("prox_accuracy"), nb::arg("prox_mu"), nb::arg("prox_max_iter"), nb::arg("stages") = 4)
    .def(
      "acceleration",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & forces,
         const VecRef & root_acc) { return Vec(self.acceleration(q, v, forces, root_acc)); },
      nb::arg("q"), nb::arg("v"), nb::arg("forces"), nb::arg("root_acc"))
    .def(
      "steps_into",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & forces,
         const RowMatRef & root_q, const RowMatRef & root_v, const RowMatRef & root_acc, int n,
         RowMatOut Q, RowMatOut V, VecOut res) {
        // n steps; the states after each into the caller's (n, nq), (n, nv), (n,) arrays;
        // returns (status, steps completed, value)
        if (Q.rows() < n || V.rows() < n || res.size() < n || Q.cols() != self.nq() || V.cols() != self.nv())
          throw std::invalid_argument("out");
        nb::gil_scoped_release release;
        return self.steps(q, v, forces, root_q, root_v, root_acc, n, Q, V, res);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("forces"), nb::arg("root_q"), nb::arg("root_v"), nb::arg("root_acc"),
      nb::arg("n"), nb::arg("q_out"), nb::arg("v_out"), nb::arg("residual_out"));

  // ------------------------------------- the closed loop of simulate() over a block of samples
  // Samples k0 .. k1 - 1 of itd_pin.simulation.loop's closed loop on the compiled plant
  // (loop._loop_compiled; loop._loop_stepwise is the reference): at sample k the actuators'
  // true positions and velocities (q[act_q], v[act_v]: ideal encoders), the PD force
  // F_PD = M_k (kp (q_d,k - q_a) + kd (qd_d,k - v_a)) (each row summed in column order),
  // F = clip(F_PD + F_FF,k) at +-clip (inf: none); then, below sample n, `substeps` plant
  // steps with F held. Rows: mass (N n_a, n_a) (M_k stacked), q_d, qd_d, ff, F, FPD (N, n_a);
  // the run's half-step grid (2 n substeps + 1 rows); Q, V (n substeps, nq / nv), res
  // (n substeps). Returns (status, sample, steps done in it, value); status 0: all done.
  m.def(
    "closed_loop_into",
    [](ClosedLoopCore & self, const VecRef & q0, const VecRef & v0, int k0, int k1, int n, int substeps,
       const RowMatRef & mass, const RowMatRef & q_d, const RowMatRef & qd_d, const RowMatRef & ff, double kp,
       double kd, const VecRef & clip, const IVecRef & act_q, const IVecRef & act_v, const RowMatRef & root_q,
       const RowMatRef & root_v, const RowMatRef & root_acc, RowMatOut Q, RowMatOut V, VecOut res, RowMatOut F,
       RowMatOut FPD) -> std::tuple<int, int, int, double> {
      const Eigen::Index na = act_q.size();
      const Eigen::Index s = substeps;
      if (s < 1 || n < 0 || k0 < 0 || k1 < k0 || k1 > n + 1)
        throw std::invalid_argument("samples");
      if (act_v.size() != na || clip.size() != na || mass.cols() != na || q_d.cols() != na
          || qd_d.cols() != na || ff.cols() != na || F.cols() != na || FPD.cols() != na)
        throw std::invalid_argument("actuators");
      if (mass.rows() < k1 * na || q_d.rows() < k1 || qd_d.rows() < k1 || ff.rows() < k1 || F.rows() < k1
          || FPD.rows() < k1)
        throw std::invalid_argument("plan rows");
      if (Q.rows() < n * s || V.rows() < n * s || res.size() < n * s || Q.cols() != self.nq()
          || V.cols() != self.nv() || root_q.rows() < 2 * n * s + 1 || root_v.rows() < 2 * n * s + 1
          || root_acc.rows() < 2 * n * s + 1 || q0.size() != self.nq() || v0.size() != self.nv())
        throw std::invalid_argument("state rows");
      for (Eigen::Index i = 0; i < na; ++i)
        if (act_q[i] < 0 || act_q[i] >= self.nq() || act_v[i] < 0 || act_v[i] >= self.nv())
          throw std::invalid_argument("actuator index");
      nb::gil_scoped_release release;
      Vec q = q0, v = v0, x(na), f(na);
      for (int k = k0; k < k1; ++k)
      {
        for (Eigen::Index i = 0; i < na; ++i)
          x[i] = kp * (q_d(k, i) - q[act_q[i]]) + kd * (qd_d(k, i) - v[act_v[i]]);
        for (Eigen::Index i = 0; i < na; ++i)
        {
          double sum = 0.0;
          for (Eigen::Index j = 0; j < na; ++j)
            sum += mass(k * na + i, j) * x[j];
          FPD(k, i) = sum;
          // numpy's minimum(maximum(f, -clip), clip), NaN kept
          f[i] = std::min(std::max(sum + ff(k, i), -clip[i]), clip[i]);
          F(k, i) = f[i];
        }
        if (k >= n)
          break;
        const auto [status, done, value] = self.steps(
          q, v, f, root_q.middleRows(2 * s * k, 2 * s + 1), root_v.middleRows(2 * s * k, 2 * s + 1),
          root_acc.middleRows(2 * s * k, 2 * s + 1), int(s), Q.middleRows(k * s, s), V.middleRows(k * s, s),
          res.segment(k * s, s));
        if (status)
          return {status, k, done, value};
        q = Q.row(k * s + s - 1).transpose();
        v = V.row(k * s + s - 1).transpose();
      }
      return {0, k1, 0, 0.0};
    },
    nb::arg("core"), nb::arg("q"), nb::arg("v"), nb::arg("k0"), nb::arg("k1"), nb::arg("n"), nb::arg("substeps"),
    nb::arg("mass"), nb::arg("q_d"), nb::arg("qd_d"), nb::arg("ff"), nb::arg("kp"), nb::arg("kd"),
    nb::arg("clip"), nb::arg("act_q"), nb::arg("act_v"), nb::arg("root_q"), nb::arg("root_v"),
    nb::arg("root_acc"), nb::arg("q_out"), nb::arg("v_out"), nb::arg("residual_out"), nb::arg("force_out"),
    nb::arg("force_pd_out"));

  m.def(
    "log3_into",
    [](nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu> rotations,
       nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu> out) {
      // rotations (n, 3, 3) -> out (n, 3), pin::log3 of each (the caller allocates out)
      const std::size_t n = rotations.shape(0);
      if (rotations.shape(1) != 3 || rotations.shape(2) != 3 || out.shape(0) != n || out.shape(1) != 3)
        throw std::invalid_argument("log3_into: expected rotations (n, 3, 3) and out (n, 3)");
      const double * r = rotations.data();
      double * o = out.data();
      nb::gil_scoped_release release;
      log3_batch(r, std::int64_t(n), o);
    },
    nb::arg("rotations"), nb::arg("out"));

  // ---------------------------------------------------- the ITD's closed form (robot-specific)
  using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
  using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
  using In3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
  using Out2 = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
  using Out3 = nb::ndarray<double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
  using In1Out = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
  m.attr("CLOSED_FORM_PARAMETER_SIZE") = kParameterSize;
  using InN = nb::ndarray<const double, nb::c_contig, nb::device::cpu>; // any shape, C order
  using OutN = nb::ndarray<double, nb::c_contig, nb::device::cpu>;
  m.def(
    "closed_form_batch",
    [](In1 pack, InN tool_pose, InN tool_twist, InN tool_acc, InN base_pose, InN base_twist, InN base_acc,
       double singular_strut_z_ratio, double singular_pivot, OutN forces, OutN q, OutN status, int threads) {
      // n samples of (4, 4) poses, 6-vectors, (7, 6) forces, 6 positions, 3 status entries, in
      // any leading shape (one unbatched sample needs no batch axis)
      const std::size_t n = tool_pose.size() / 16;
      if (pack.shape(0) != std::size_t(kParameterSize))
        throw std::invalid_argument("pack: wrong size");
      if (
        tool_pose.size() != 16 * n || base_pose.size() != 16 * n || tool_twist.size() != 6 * n
        || tool_acc.size() != 6 * n || base_twist.size() != 6 * n || base_acc.size() != 6 * n
        || forces.size() != 42 * n || q.size() != 6 * n || status.size() != 3 * n)
        throw std::invalid_argument("closed_form_batch: inconsistent sizes");
      nb::gil_scoped_release release;
      return closed_form_batch(
        pack.data(), std::int64_t(n), tool_pose.data(), tool_twist.data(), tool_acc.data(), base_pose.data(),
        base_twist.data(), base_acc.data(), singular_strut_z_ratio, singular_pivot, forces.data(), q.data(),
        status.data(), threads);
    },
    nb::arg("pack"), nb::arg("tool_pose"), nb::arg("tool_twist"), nb::arg("tool_acc"), nb::arg("base_pose"),
    nb::arg("base_twist"), nb::arg("base_acc"), nb::arg("singular_strut_z_ratio"), nb::arg("singular_pivot"),
    nb::arg("forces"), nb::arg("q"), nb::arg("status"), nb::arg("threads"));
  m.def(
    "closed_form_references_batch",
    [](In1 pack, In3 tool_pose, In2 tool_twist, In3 base_pose, In2 base_twist, double z_ratio, Out2 q, Out2 qd,
       Out3 mass, In1Out bound) {
      // n world states -> q, qd (n, 6), mass (n, 6, 6), bound (n,); returns the first failed sample
      const std::size_t n = tool_pose.shape(0);
      if (pack.shape(0) != std::size_t(kParameterSize))
        throw std::invalid_argument("pack: wrong size");
      const auto is = [n](auto & a, std::size_t r, std::size_t c) {
        return a.shape(0) == n && a.shape(1) == r && (c == 0 || a.shape(2) == c);
      };
      if (
        !is(tool_pose, 4, 4) || !is(base_pose, 4, 4) || !is(tool_twist, 6, 0) || !is(base_twist, 6, 0)
        || !is(q, 6, 0) || !is(qd, 6, 0) || !is(mass, 6, 6) || bound.shape(0) != n)
        throw std::invalid_argument("closed_form_references_batch: inconsistent shapes");
      const double *p = pack.data(), *tp = tool_pose.data(), *tt = tool_twist.data(), *bp = base_pose.data(),
                   *bt = base_twist.data();
      double *qo = q.data(), *qdo = qd.data(), *m = mass.data(), *b = bound.data();
      nb::gil_scoped_release release;
      return closed_form_references_batch(p, std::int64_t(n), tp, tt, bp, bt, z_ratio, qo, qdo, m, b);
    },
    nb::arg("pack"), nb::arg("tool_pose"), nb::arg("tool_twist"), nb::arg("base_pose"), nb::arg("base_twist"),
    nb::arg("singular_strut_z_ratio"), nb::arg("q"), nb::arg("qd"), nb::arg("mass"), nb::arg("bound"));
  m.def(
    "itd_known_states",
    [](In1 pack, In3 tool_pose, In2 tool_twist, In2 tool_acc, In3 base_pose, In2 base_twist, In2 base_acc,
       const Eigen::Ref<const IVec> & layout, In1 universal, double singular_strut_z_ratio, Out2 Q, Out2 V,
       Out2 A, Out2 status) {
      // layout: nq, nv, base_q, tool_q, base_v, tool_v, slider_q (6), strut_q (6 x 2)
      const std::size_t n = tool_pose.shape(0);
      if (pack.shape(0) != std::size_t(kParameterSize) || layout.size() != 24 || universal.shape(0) != 54)
        throw std::invalid_argument("itd_known_states: wrong parameter sizes");
      ItdLayout l;
      l.nq = int(layout[0]);
      l.nv = int(layout[1]);
      l.base_q = int(layout[2]);
      l.tool_q = int(layout[3]);
      l.base_v = int(layout[4]);
      l.tool_v = int(layout[5]);
      for (int i = 0; i < 6; ++i)
        l.slider_q[i] = int(layout[6 + i]);
      for (int i = 0; i < 12; ++i)
        l.strut_q[i] = int(layout[12 + i]);
      std::copy(universal.data(), universal.data() + 54, l.universal);
      const auto in_range = [](int i, int size, int width) { return i >= 0 && i + width <= size; };
      bool ok = in_range(l.base_q, l.nq, 7) && in_range(l.tool_q, l.nq, 7) && in_range(l.base_v, l.nv, 6)
                && in_range(l.tool_v, l.nv, 6);
      for (int i = 0; i < 6; ++i)
        ok &= in_range(l.slider_q[i], l.nq, 1);
      for (int i = 0; i < 12; ++i)
        ok &= in_range(l.strut_q[i], l.nq, 1);
      if (
        !ok || tool_pose.shape(1) != 4 || tool_pose.shape(2) != 4 || base_pose.shape(0) != n
        || base_pose.shape(1) != 4 || base_pose.shape(2) != 4 || tool_twist.shape(0) != n || tool_twist.shape(1) != 6
        || tool_acc.shape(0) != n || tool_acc.shape(1) != 6 || base_twist.shape(0) != n || base_twist.shape(1) != 6
        || base_acc.shape(0) != n || base_acc.shape(1) != 6 || Q.shape(0) != n || Q.shape(1) != std::size_t(l.nq)
        || V.shape(0) != n || V.shape(1) != std::size_t(l.nv) || A.shape(0) != n || A.shape(1) != std::size_t(l.nv)
        || status.shape(0) != n || status.shape(1) != 3)
        throw std::invalid_argument("itd_known_states: inconsistent shapes or layout");
      return itd_known_states(
        pack.data(), std::int64_t(n), tool_pose.data(), tool_twist.data(), tool_acc.data(), base_pose.data(),
        base_twist.data(), base_acc.data(), l, singular_strut_z_ratio, Q.data(), V.data(), A.data(), status.data());
    },
    nb::arg("pack"), nb::arg("tool_pose"), nb::arg("tool_twist"), nb::arg("tool_acc"), nb::arg("base_pose"),
    nb::arg("base_twist"), nb::arg("base_acc"), nb::arg("layout"), nb::arg("universal"),
    nb::arg("singular_strut_z_ratio"), nb::arg("q_out"), nb::arg("v_out"), nb::arg("a_out"), nb::arg("status"));
}
