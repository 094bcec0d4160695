// The nanobind module itd_pin._core, the generic closed-chain core (see itd_pin/compiled/ for
// the Python side): bindings only, the computations are ClosedLoopCore's (core.hpp).
// Arrays cross by reference where numpy's layout allows (contiguous float64 vectors and
// C-contiguous matrices, int64 index arrays), by copy otherwise (zero-stride broadcasts
// included: bindings.hpp's InMat); results are written into arrays the caller allocated (a
// numpy array made in C++ costs ~1 us, more than a solve), which must be C-contiguous float64
// (OutMat, refused otherwise). Each entry point checks its arguments (checks.hpp) before it
// reads or writes through them; the errors reach Python as the package's typed errors.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <nanobind/ndarray.h>

#include <stdexcept>

#include "bindings.hpp"
#include "core.hpp"
#include "core_entry.hpp"
#include "design_load.hpp"

namespace nb = nanobind;
using namespace itd_pin_core;
using itd_pin_checks::in;
using itd_pin_checks::InMat;
using itd_pin_checks::out;
using itd_pin_checks::OutMat;

NB_MODULE(_core, m)
{
  m.doc() = "itd-pin's compiled closed-chain core (C++ on Pinocchio's API); see itd_pin.compiled";
  m.attr("pinocchio_version") = ITD_PINOCCHIO_WHEEL_VERSION;
  itd_pin_checks::register_translators();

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
    .def(
      "c_entry",
      [](ClosedLoopCore & self) {
        // inverse_dynamics_into as a C function pointer (core_entry.hpp), for a robot's kernel
        // module; the capsule does not keep this object alive: its holder does
        using itd_pin_entry::InverseDynamicsEntry;
        auto * entry = new InverseDynamicsEntry(itd_pin_entry::make_entry(&self));
        return nb::capsule(entry, itd_pin_entry::kCapsuleName, [](void * p) noexcept {
          delete static_cast<InverseDynamicsEntry *>(p);
        });
      })
    .def("residual", [](ClosedLoopCore & self, const VecRef & q) { const ClosedLoopCore::Busy busy(self); return self.residual(q); }, nb::arg("q"))
    .def(
      "jacobian", [](ClosedLoopCore & self, const VecRef & q) { const ClosedLoopCore::Busy busy(self); return Mat(self.jacobian(q)); },
      nb::arg("q"))
    .def(
      "drift", [](ClosedLoopCore & self, const VecRef & q, const VecRef & v) { const ClosedLoopCore::Busy busy(self); return self.drift(q, v); },
      nb::arg("q"), nb::arg("v"))
    .def(
      "frame_poses_into",
      [](ClosedLoopCore & self, const InMat & Q, const IVecRef & frames,
         nb::ndarray<double, nb::ndim<4>, nb::c_contig, nb::device::cpu> poses) { const ClosedLoopCore::Busy busy(self);
        // poses: (k, n_frames, 4, 4), allocated by the caller
        if (poses.shape(0) != Q.shape(0) || poses.shape(1) != std::size_t(frames.size())
            || poses.shape(2) != 4 || poses.shape(3) != 4)
          itd_pin_checks::fail("out", "expected shape (len(q), len(frames), 4, 4)");
        double * data = poses.data();
        const auto q = in(Q);
        nb::gil_scoped_release release;
        self.frame_poses(q, frames, data);
      },
      nb::arg("q"), nb::arg("frames"), nb::arg("out").noconvert())
    .def(
      "inverse_dynamics",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & a,
         const IVecRef & actuated, const IVecRef & root) { const ClosedLoopCore::Busy busy(self);
        self.check_dynamics_args(q, v, a, actuated, root);
        IdResult r;
        self.inverse_dynamics(q, v, a, actuated, root, r);
        return std::make_tuple(r.actuator, r.closure, r.root, r.tau, r.residual);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("actuated"), nb::arg("root"))
    .def(
      "inverse_dynamics_into",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & a, const IVecRef & actuated,
         const IVecRef & root, double tol, VecOut out) { const ClosedLoopCore::Busy busy(self);
        return self.inverse_dynamics_into(q, v, a, actuated, root, tol, out);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("actuated"), nb::arg("root"), nb::arg("tol"), nb::arg("out"))
    .def(
      "inverse_dynamics_batch",
      [](ClosedLoopCore & self, const InMat & Q, const InMat & V, const InMat & A, const IVecRef & actuated,
         const IVecRef & root) { const ClosedLoopCore::Busy busy(self); return self.inverse_dynamics_batch(in(Q), in(V), in(A), actuated, root); },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("actuated"), nb::arg("root"))
    .def(
      "complete",
      [](ClosedLoopCore & self, const VecRef & q, Vec v, Vec a, const IVecRef & free) { const ClosedLoopCore::Busy busy(self);
        const int status = self.complete(q, v, a, free);
        return std::make_tuple(v, a, status);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("a"), nb::arg("free"))
    .def(
      "complete_and_solve_batch_into",
      [](ClosedLoopCore & self, const InMat & Q, const OutMat & V, const OutMat & A, const IVecRef & free,
         const IVecRef & actuated, const IVecRef & root, const OutMat & act, const OutMat & clo, const OutMat & rw,
         const OutMat & tau, VecOut res, double tol) { const ClosedLoopCore::Busy busy(self);
        return self.complete_and_solve_batch_into(
          in(Q), out(V), out(A), free, actuated, root, out(act), out(clo), out(rw), out(tau), res, tol);
      },
      nb::arg("q"), nb::arg("v").noconvert(), nb::arg("a").noconvert(), nb::arg("free"), nb::arg("actuated"),
      nb::arg("root"), nb::arg("actuator_out").noconvert(), nb::arg("closure_out").noconvert(),
      nb::arg("root_out").noconvert(), nb::arg("tau_out").noconvert(), nb::arg("residual_out"), nb::arg("tol"))
    .def(
      "project",
      [](ClosedLoopCore & self, Vec q, const IVecRef & free, double tol, int max_iter) { const ClosedLoopCore::Busy busy(self);
        self.check_indices(free, "free");
        itd_pin_checks::count(max_iter, 0, 100000, "max_iter");
        Vec res = self.residual(q); // checks q
        const bool ok = self.project(q, free, tol, max_iter, res);
        return std::make_tuple(q, res, ok);
      },
      nb::arg("q"), nb::arg("free"), nb::arg("tol"), nb::arg("max_iter"))
    .def(
      "project_sequence", // the design load's configurations (design_load.hpp)
      [](ClosedLoopCore & self, const VecRef & q_start, const InMat & held_values, const IVecRef & held_q,
         const IVecRef & free, const IVecRef & free_q, const InMat & weights, double tol, int max_iter,
         const OutMat & Q) { const ClosedLoopCore::Busy busy(self);
        return project_sequence(
          self, q_start, in(held_values), held_q, free, free_q, in(weights), tol, max_iter, out(Q));
      },
      nb::arg("q_start"), nb::arg("held_values"), nb::arg("held_q"), nb::arg("free"), nb::arg("free_q"),
      nb::arg("weights"), nb::arg("tol"), nb::arg("max_iter"), nb::arg("q_out").noconvert())
    .def(
      "init_plant",
      [](ClosedLoopCore & self, int root_joint, const IVecRef & actuated, const VecRef & viscous,
         const VecRef & coulomb, double smoothing, bool friction, double step, double projection_tol,
         double max_drift, double prox_accuracy, double prox_mu, int prox_max_iter, const VecRef & c, const InMat & a,
         const VecRef & b, double b_denominator) { const ClosedLoopCore::Busy busy(self);
        // the integrator as its tableau (c, a, b / b_denominator), checked in init_plant
        self.init_plant(
          root_joint, actuated, viscous, coulomb, smoothing, friction, step, projection_tol, max_drift,
          prox_accuracy, prox_mu, prox_max_iter, c, in(a), b, b_denominator);
      },
      nb::arg("root_joint"), nb::arg("actuated"), nb::arg("viscous"),
      nb::arg("coulomb"), nb::arg("smoothing"), nb::arg("friction"), nb::arg("step"), nb::arg("projection_tol"),
      nb::arg("max_drift"), nb::arg("prox_accuracy"), nb::arg("prox_mu"), nb::arg("prox_max_iter"), nb::arg("c"),
      nb::arg("a"), nb::arg("b"), nb::arg("b_denominator"))
    .def(
      "set_formulation",
      [](ClosedLoopCore & self, int formulation) { const ClosedLoopCore::Busy busy(self);
        self.set_formulation(formulation);
      },
      nb::arg("formulation"))
    .def_prop_ro("formulation", [](const ClosedLoopCore & self) { return self.formulation(); })
    .def_prop_ro("reduced_split", [](const ClosedLoopCore & self) { return self.reduced_split(); })
    .def_prop_ro("reduced_chain", [](const ClosedLoopCore & self) { return self.reduced_chain(); })
    .def_prop_ro("reduced_fixed_root", [](const ClosedLoopCore & self) { return self.reduced_fixed_root(); })
    .def_prop_ro("n_force_blocks", [](const ClosedLoopCore & self) { return self.n_force_blocks(); })
    .def(
      "acceleration",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & forces,
         const VecRef & root_acc) { const ClosedLoopCore::Busy busy(self);
        self.check_plant_args(q, v, forces);
        itd_pin_checks::size(root_acc.size(), 6, "root_acc");
        return Vec(self.acceleration(q, v, forces, root_acc));
      },
      nb::arg("q"), nb::arg("v"), nb::arg("forces"), nb::arg("root_acc"))
    .def(
      "steps_into",
      [](ClosedLoopCore & self, const VecRef & q, const VecRef & v, const VecRef & forces, const InMat & root_q,
         const InMat & root_v, const InMat & root_acc, int n, const OutMat & Q, const OutMat & V, VecOut res) { const ClosedLoopCore::Busy busy(self);
        // n steps; the states after each into the caller's (n, nq), (n, nv), (n,) arrays;
        // returns (status, steps completed, value); ClosedLoopCore::steps checks the arguments
        const auto rq = in(root_q), rv = in(root_v), ra = in(root_acc);
        auto qo = out(Q), vo = out(V);
        nb::gil_scoped_release release;
        return self.steps(q, v, forces, rq, rv, ra, n, qo, vo, res);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("forces"), nb::arg("root_q"), nb::arg("root_v"), nb::arg("root_acc"),
      nb::arg("n"), nb::arg("q_out").noconvert(), nb::arg("v_out").noconvert(), nb::arg("residual_out"))
    .def(
      "closed_loop_into",
      [](ClosedLoopCore & self, const VecRef & q0, const VecRef & v0, int k0, int k1, int n, int substeps,
         const InMat & mass, const InMat & q_d, const InMat & qd_d, const InMat & ff, double kp, double kd,
         const VecRef & clip, const IVecRef & act_q, const IVecRef & act_v, const InMat & root_q,
         const InMat & root_v, const InMat & root_acc, const OutMat & Q, const OutMat & V, VecOut res,
         const OutMat & F, const OutMat & FPD) { const ClosedLoopCore::Busy busy(self);
        // simulate()'s closed loop over samples k0 .. k1 - 1 (ClosedLoopCore::closed_loop, plant.cpp,
        // which checks the arguments)
        const auto m = in(mass), qd = in(q_d), qdd = in(qd_d), f = in(ff);
        const auto rq = in(root_q), rv = in(root_v), ra = in(root_acc);
        auto qo = out(Q), vo = out(V), fo = out(F), fpo = out(FPD);
        nb::gil_scoped_release release;
        return self.closed_loop(
          q0, v0, k0, k1, n, substeps, m, qd, qdd, f, kp, kd, clip, act_q, act_v, rq, rv, ra, qo, vo, res, fo, fpo);
      },
      nb::arg("q"), nb::arg("v"), nb::arg("k0"), nb::arg("k1"), nb::arg("n"), nb::arg("substeps"),
      nb::arg("mass"), nb::arg("q_d"), nb::arg("qd_d"), nb::arg("ff"), nb::arg("kp"), nb::arg("kd"),
      nb::arg("clip"), nb::arg("act_q"), nb::arg("act_v"), nb::arg("root_q"), nb::arg("root_v"),
      nb::arg("root_acc"), nb::arg("q_out").noconvert(), nb::arg("v_out").noconvert(), nb::arg("residual_out"),
      nb::arg("force_out").noconvert(), nb::arg("force_pd_out").noconvert());

  m.def(
    "log3_into",
    [](nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu> rotations,
       nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu> logs) {
      // rotations (n, 3, 3) -> out (n, 3), pin::log3 of each (the caller allocates out)
      const std::size_t n = rotations.shape(0);
      if (rotations.shape(1) != 3 || rotations.shape(2) != 3)
        itd_pin_checks::fail("rotations", "expected shape (n, 3, 3)");
      if (logs.shape(0) != n || logs.shape(1) != 3)
        itd_pin_checks::fail("out", "expected shape (len(rotations), 3)");
      const double * r = rotations.data();
      double * o = logs.data();
      nb::gil_scoped_release release;
      log3_batch(r, std::int64_t(n), o);
    },
    nb::arg("rotations"), nb::arg("out").noconvert());
}
