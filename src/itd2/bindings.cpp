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
#include <thread>

#include "../bindings.hpp"
#include "closed_form.hpp"

namespace nb = nanobind;
using namespace itd_pin_itd2;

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
  m.def(
    "itd_known_states",
    [](In1 pack, In3 tool_pose, In2 tool_twist, In2 tool_acc, In3 base_pose, In2 base_twist, In2 base_acc,
       const IVecRef & layout, In1 universal, double singular_strut_z_ratio, Out2 Q, Out2 V, Out2 A, Out2 status) {
      // layout: nq, nv, base_q, tool_q, base_v, tool_v, slider_q (6), strut_q (6 x 2)
      const std::size_t n = tool_pose.shape(0);
      chk::size(std::int64_t(pack.shape(0)), kParameterSize, "pack");
      chk::size(layout.size(), 24, "layout");
      chk::size(std::int64_t(universal.shape(0)), 54, "universal");
      ItdLayout l;
      if (!make_layout(layout.data(), universal.data(), l))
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
