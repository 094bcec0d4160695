// The nanobind module itd_pin.robots.itd2._kernels, the ITD II's own kernels (closed_form.hpp):
// bindings only. The Python side: itd_pin/robots/itd2/_fast.py and _pinocchio_fast.py. Arrays
// arrive as C-contiguous float64 (numpy converts, copying, what is not); results go into arrays
// the caller allocated.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cstdint>
#include <stdexcept>

#include "closed_form.hpp"

namespace nb = nanobind;
using namespace itd_pin_itd2;

NB_MODULE(_kernels, m)
{
  m.doc() = "the ITD II's compiled kernels (closed form, known state); see itd_pin.robots.itd2._fast";
  m.attr("pinocchio_version") = ITD_PINOCCHIO_WHEEL_VERSION;
  m.attr("CLOSED_FORM_PARAMETER_SIZE") = kParameterSize;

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
       const IVecRef & layout, In1 universal, double singular_strut_z_ratio, Out2 Q, Out2 V, Out2 A, Out2 status) {
      // layout: nq, nv, base_q, tool_q, base_v, tool_v, slider_q (6), strut_q (6 x 2)
      const std::size_t n = tool_pose.shape(0);
      if (pack.shape(0) != std::size_t(kParameterSize) || layout.size() != 24 || universal.shape(0) != 54)
        throw std::invalid_argument("itd_known_states: wrong parameter sizes");
      ItdLayout l;
      const bool ok = make_layout(layout.data(), universal.data(), l);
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
