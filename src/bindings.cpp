// The nanobind module itd_pin._core, the generic closed-chain core (see itd_pin/compiled.py for
// the Python side): bindings only, the computations are ClosedLoopCore's (core.hpp).
// Arrays cross by reference where numpy's layout allows (contiguous float64 vectors and
// C-contiguous matrices, int64 index arrays), by copy otherwise; results are written into
// arrays the caller allocated (a numpy array made in C++ costs ~1 us, more than a solve).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <nanobind/ndarray.h>

#include <stdexcept>

#include "core.hpp"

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
      "inverse_dynamics_into", &ClosedLoopCore::inverse_dynamics_into, nb::arg("q"), nb::arg("v"), nb::arg("a"),
      nb::arg("actuated"), nb::arg("root"), nb::arg("tol"), nb::arg("out"))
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
        const int status = self.complete(q, v, a, free);
        return std::make_tuple(v, a, status);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("free"))
    .def(
      "complete_and_solve_batch_into", &ClosedLoopCore::complete_and_solve_batch_into, nb::arg("q"), nb::arg("v"),
      nb::arg("a"), nb::arg("free"), nb::arg("actuated"), nb::arg("root"), nb::arg("actuator_out"),
      nb::arg("closure_out"), nb::arg("root_out"), nb::arg("tau_out"), nb::arg("residual_out"), nb::arg("tol"))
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
      nb::arg("n"), nb::arg("q_out"), nb::arg("v_out"), nb::arg("residual_out"))
    .def(
      "closed_loop_into",
      [](ClosedLoopCore & self, const VecRef & q0, const VecRef & v0, int k0, int k1, int n, int substeps,
         const RowMatRef & mass, const RowMatRef & q_d, const RowMatRef & qd_d, const RowMatRef & ff, double kp,
         double kd, const VecRef & clip, const IVecRef & act_q, const IVecRef & act_v, const RowMatRef & root_q,
         const RowMatRef & root_v, const RowMatRef & root_acc, RowMatOut Q, RowMatOut V, VecOut res, RowMatOut F,
         RowMatOut FPD) {
        // simulate()'s closed loop over samples k0 .. k1 - 1 (ClosedLoopCore::closed_loop, plant.cpp)
        nb::gil_scoped_release release;
        return self.closed_loop(
          q0, v0, k0, k1, n, substeps, mass, q_d, qd_d, ff, kp, kd, clip, act_q, act_v, root_q, root_v, root_acc,
          Q, V, res, F, FPD);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("k0"), nb::arg("k1"), nb::arg("n"), nb::arg("substeps"),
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
}
