// The nanobind module itd_pin.robots.itd2._kernels, the ITD II's own kernels (closed_form.hpp):
// bindings only. The Python side: itd_pin/robots/itd2/_fast.py and _pinocchio_fast.py. Arrays
// arrive as C-contiguous float64 (numpy converts, copying, what is not: zero-stride broadcasts
// included); results go into arrays the caller allocated, which must be C-contiguous float64
// (refused otherwise, never copied). Sizes are checked before anything is read (../checks.hpp:
// the errors reach Python as itd_pin.exceptions.InvalidInputError); the thread count is bounded.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../bindings.hpp"
#include "../core_entry.hpp"
#include "closed_form.hpp"

namespace nb = nanobind;
using namespace itd_pin_itd2;

namespace
{
  // The ITD's Pinocchio closed-loop inverse dynamics of one sample in one call from Python
  // (issue 24): its whole state from itd_known_states (the passive rates in closed form: the
  // 42-entry layout), then the generic core's solve through its C entry (../core_entry.hpp).
  struct ItdForces
  {
    ItdLayout layout;
    double z_ratio;
    std::vector<std::int64_t> actuated, root;
    itd_pin_entry::InverseDynamicsEntry entry;
    nb::object core; // keeps entry.core alive
    std::vector<double> q, v, a;
    std::int64_t n_out;
  };

  // the core's error again, as this module's copy of it (checks.hpp's marks)
  [[noreturn]] void rethrow(const std::string & what)
  {
    namespace chk = itd_pin_checks;
    if (!what.empty() && what[0] == chk::argument_mark)
    {
      const std::size_t end = what.find(chk::argument_mark, 1);
      if (end != std::string::npos)
        throw chk::ArgumentError(what.substr(1, end - 1), what.substr(end + 1));
    }
    if (!what.empty() && what[0] == chk::order_mark)
      throw chk::CallOrderError(what.substr(1));
    throw std::runtime_error(what);
  }
} // namespace

NB_MODULE(_kernels, m)
{
  m.doc() = "the ITD II's compiled kernels (closed form, known state); see itd_pin.robots.itd2._fast";
  m.attr("pinocchio_version") = ITD_PINOCCHIO_WHEEL_VERSION;
  m.attr("CLOSED_FORM_PARAMETER_SIZE") = kParameterSize;
  itd_pin_checks::register_translators();
  namespace chk = itd_pin_checks;

  using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
  using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
  using In3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
  using Out2 = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
  using Out3 = nb::ndarray<double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
  using In1Out = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
  using InN = nb::ndarray<const double, nb::c_contig, nb::device::cpu>; // any shape, C order
  using OutN = nb::ndarray<double, nb::c_contig, nb::device::cpu>;
  using IVecRef = Eigen::Ref<const Eigen::Matrix<std::int64_t, Eigen::Dynamic, 1>>;
  m.def(
    "closed_form_batch",
    [](In1 pack, InN tool_pose, InN tool_twist, InN tool_acc, InN base_pose, InN base_twist, InN base_acc,
       double singular_strut_z_ratio, double singular_pivot, OutN forces, OutN q, OutN status, int threads) {
      // n samples of (4, 4) poses, 6-vectors, (7, 6) forces, 6 positions, 3 status entries, in
      // any leading shape (one unbatched sample needs no batch axis)
      const std::int64_t n = std::int64_t(tool_pose.size() / 16);
      chk::size(std::int64_t(pack.shape(0)), kParameterSize, "pack");
      chk::size(std::int64_t(tool_pose.size()), 16 * n, "tool_pose");
      chk::size(std::int64_t(base_pose.size()), 16 * n, "base_pose");
      chk::size(std::int64_t(tool_twist.size()), 6 * n, "tool_twist");
      chk::size(std::int64_t(tool_acc.size()), 6 * n, "tool_acc");
      chk::size(std::int64_t(base_twist.size()), 6 * n, "base_twist");
      chk::size(std::int64_t(base_acc.size()), 6 * n, "base_acc");
      chk::size(std::int64_t(forces.size()), 42 * n, "forces");
      chk::size(std::int64_t(q.size()), 6 * n, "q");
      chk::size(std::int64_t(status.size()), 3 * n, "status");
      // no more threads than the machine runs at once (each is created and joined in the call)
      const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
      threads = std::clamp(threads, 1, cores);
      nb::gil_scoped_release release;
      return closed_form_batch(
        pack.data(), std::int64_t(n), tool_pose.data(), tool_twist.data(), tool_acc.data(), base_pose.data(),
        base_twist.data(), base_acc.data(), singular_strut_z_ratio, singular_pivot, forces.data(), q.data(),
        status.data(), threads);
    },
    nb::arg("pack"), nb::arg("tool_pose"), nb::arg("tool_twist"), nb::arg("tool_acc"), nb::arg("base_pose"),
    nb::arg("base_twist"), nb::arg("base_acc"), nb::arg("singular_strut_z_ratio"), nb::arg("singular_pivot"),
    nb::arg("forces").noconvert(), nb::arg("q").noconvert(), nb::arg("status").noconvert(), nb::arg("threads"));
  m.def(
    "closed_form_references_batch",
    [](In1 pack, In3 tool_pose, In2 tool_twist, In3 base_pose, In2 base_twist, double z_ratio, Out2 q, Out2 qd,
       Out3 mass, In1Out bound) {
      // n world states -> q, qd (n, 6), mass (n, 6, 6), bound (n,); returns the first failed sample
      const std::size_t n = tool_pose.shape(0);
      chk::size(std::int64_t(pack.shape(0)), kParameterSize, "pack");
      const auto need = [n](auto & a, std::size_t r, std::size_t c, const char * name) {
        if (!(a.shape(0) == n && a.shape(1) == r && (c == 0 || a.shape(2) == c)))
          chk::fail(name, "expected " + std::to_string(n) + " samples of shape (" + std::to_string(r)
                            + (c ? ", " + std::to_string(c) : std::string(",")) + ")");
      };
      need(tool_pose, 4, 4, "tool_pose");
      need(base_pose, 4, 4, "base_pose");
      need(tool_twist, 6, 0, "tool_twist");
      need(base_twist, 6, 0, "base_twist");
      need(q, 6, 0, "q");
      need(qd, 6, 0, "qd");
      need(mass, 6, 6, "mass");
      chk::size(std::int64_t(bound.shape(0)), std::int64_t(n), "bound");
      const double *p = pack.data(), *tp = tool_pose.data(), *tt = tool_twist.data(), *bp = base_pose.data(),
                   *bt = base_twist.data();
      double *qo = q.data(), *qdo = qd.data(), *m = mass.data(), *b = bound.data();
      nb::gil_scoped_release release;
      return closed_form_references_batch(p, std::int64_t(n), tp, tt, bp, bt, z_ratio, qo, qdo, m, b);
    },
    nb::arg("pack"), nb::arg("tool_pose"), nb::arg("tool_twist"), nb::arg("base_pose"), nb::arg("base_twist"),
    nb::arg("singular_strut_z_ratio"), nb::arg("q").noconvert(), nb::arg("qd").noconvert(),
    nb::arg("mass").noconvert(), nb::arg("bound").noconvert());
  nb::class_<ItdForces>(m, "ItdForces")
    .def(
      "__init__",
      [](ItdForces * self, nb::object core, const IVecRef & layout, In1 universal,
         double singular_strut_z_ratio, const IVecRef & actuated, const IVecRef & root) {
        // core: the itd_pin._core.ClosedLoopCore of the ITD's model; its c_entry() is taken
        // here, so the entry's core pointer is the object held below (never another core's,
        // which could be freed while this object lives)
        if (!nb::hasattr(core, "c_entry"))
          chk::fail("core", "expected an itd_pin._core.ClosedLoopCore");
        nb::object made = core.attr("c_entry")();
        if (!nb::isinstance<nb::capsule>(made))
          chk::fail("core", "expected an itd_pin._core.ClosedLoopCore");
        nb::capsule entry = nb::borrow<nb::capsule>(made);
        if (std::string(entry.name() ? entry.name() : "") != itd_pin_entry::kCapsuleName)
          chk::fail("core", "expected an itd_pin._core.ClosedLoopCore");
        const auto & e = *static_cast<const itd_pin_entry::InverseDynamicsEntry *>(entry.data());
        chk::size(layout.size(), 42, "layout");
        chk::size(std::int64_t(universal.shape(0)), 54, "universal");
        ItdLayout l;
        if (!make_layout(layout.data(), layout.size(), universal.data(), l) || l.nq != e.nq || l.nv != e.nv)
          chk::fail("layout", "indices out of the state's range, or another model's sizes");
        chk::indices(actuated, e.nv, "actuated_v");
        chk::indices(root, e.nv, "root_v");
        const std::int64_t n_out = actuated.size() + e.n_constraints + std::max<std::int64_t>(root.size(), 6) + e.nv + 1;
        new (self) ItdForces{
          l,
          singular_strut_z_ratio,
          std::vector<std::int64_t>(actuated.data(), actuated.data() + actuated.size()),
          std::vector<std::int64_t>(root.data(), root.data() + root.size()),
          e,
          core,
          std::vector<double>(std::size_t(e.nq)),
          std::vector<double>(std::size_t(e.nv)),
          std::vector<double>(std::size_t(e.nv)),
          n_out};
      },
      nb::arg("core"), nb::arg("layout"), nb::arg("universal"), nb::arg("singular_strut_z_ratio"),
      nb::arg("actuated_v"), nb::arg("root_v"))
    .def_ro("n_out", &ItdForces::n_out)
    .def(
      "forces_into",
      [](ItdForces & self, In1 pack, InN tool_pose, InN tool_twist, InN tool_acc, InN base_pose, InN base_twist,
         InN base_acc, double tol, In1Out out, In1Out status) {
        // one sample -> out [actuator, closure, root wrench, tau, residual] (the core's
        // inverse_dynamics_into); returns 0 solved, 1 the state failed (status: code, strut,
        // value; kStatusRates: leave it to the generic completion), 2 not solved to tol
        chk::size(std::int64_t(pack.shape(0)), kParameterSize, "pack");
        chk::size(std::int64_t(tool_pose.size()), 16, "tool_pose");
        chk::size(std::int64_t(base_pose.size()), 16, "base_pose");
        chk::size(std::int64_t(tool_twist.size()), 6, "tool_twist");
        chk::size(std::int64_t(tool_acc.size()), 6, "tool_acc");
        chk::size(std::int64_t(base_twist.size()), 6, "base_twist");
        chk::size(std::int64_t(base_acc.size()), 6, "base_acc");
        chk::size(std::int64_t(out.shape(0)), self.n_out, "out");
        chk::size(std::int64_t(status.shape(0)), 3, "status");
        if (itd_known_states(
              pack.data(), 1, tool_pose.data(), tool_twist.data(), tool_acc.data(), base_pose.data(),
              base_twist.data(), base_acc.data(), self.layout, self.z_ratio, self.q.data(),
              self.v.data(), self.a.data(), status.data())
            >= 0)
          return 1;
        char message[itd_pin_entry::kMessageSize] = "";
        const int rc = self.entry.inverse_dynamics_into(
          self.entry.core, self.q.data(), self.v.data(), self.a.data(), self.actuated.data(),
          std::int64_t(self.actuated.size()), self.root.data(), std::int64_t(self.root.size()), tol, out.data(),
          self.n_out, message);
        if (rc == itd_pin_entry::kError)
          rethrow(message);
        return rc == itd_pin_entry::kSolved ? 0 : 2;
      },
      nb::arg("pack"), nb::arg("tool_pose"), nb::arg("tool_twist"), nb::arg("tool_acc"), nb::arg("base_pose"),
      nb::arg("base_twist"), nb::arg("base_acc"), nb::arg("tol"), nb::arg("out").noconvert(),
      nb::arg("status").noconvert());
  m.def(
    "itd_known_states",
    [](In1 pack, In3 tool_pose, In2 tool_twist, In2 tool_acc, In3 base_pose, In2 base_twist, In2 base_acc,
       const IVecRef & layout, In1 universal, double singular_strut_z_ratio, Out2 Q, Out2 V, Out2 A, Out2 status) {
      // layout: nq, nv, base_q, tool_q, base_v, tool_v, slider_q (6), strut_q (6 x 2)[, slider_v (6),
      // strut_v (6 x 2): the passive rates in closed form]
      const std::size_t n = tool_pose.shape(0);
      chk::size(std::int64_t(pack.shape(0)), kParameterSize, "pack");
      if (layout.size() != 24 && layout.size() != 42)
        chk::fail("layout", "expected 24 or 42 entries, got " + std::to_string(layout.size()));
      chk::size(std::int64_t(universal.shape(0)), 54, "universal");
      ItdLayout l;
      if (!make_layout(layout.data(), layout.size(), universal.data(), l))
        chk::fail("layout", "indices out of the state's range");
      if (
        tool_pose.shape(1) != 4 || tool_pose.shape(2) != 4 || base_pose.shape(0) != n
        || base_pose.shape(1) != 4 || base_pose.shape(2) != 4 || tool_twist.shape(0) != n || tool_twist.shape(1) != 6
        || tool_acc.shape(0) != n || tool_acc.shape(1) != 6 || base_twist.shape(0) != n || base_twist.shape(1) != 6
        || base_acc.shape(0) != n || base_acc.shape(1) != 6 || Q.shape(0) != n || Q.shape(1) != std::size_t(l.nq)
        || V.shape(0) != n || V.shape(1) != std::size_t(l.nv) || A.shape(0) != n || A.shape(1) != std::size_t(l.nv)
        || status.shape(0) != n || status.shape(1) != 3)
        chk::fail("tool_pose", "the states and outputs must have the same number of samples and the layout's sizes");
      return itd_known_states(
        pack.data(), std::int64_t(n), tool_pose.data(), tool_twist.data(), tool_acc.data(), base_pose.data(),
        base_twist.data(), base_acc.data(), l, singular_strut_z_ratio, Q.data(), V.data(), A.data(), status.data());
    },
    nb::arg("pack"), nb::arg("tool_pose"), nb::arg("tool_twist"), nb::arg("tool_acc"), nb::arg("base_pose"),
    nb::arg("base_twist"), nb::arg("base_acc"), nb::arg("layout"), nb::arg("universal"),
    nb::arg("singular_strut_z_ratio"), nb::arg("q_out").noconvert(), nb::arg("v_out").noconvert(),
    nb::arg("a_out").noconvert(), nb::arg("status").noconvert());
}
