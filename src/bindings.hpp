// What both nanobind modules (itd_pin._core, itd_pin.robots.itd2._kernels) share at the boundary:
// the translation of the checks' errors (checks.hpp) into the package's typed errors, and the
// array types that cross by reference. Arrays given to a module arrive as C-contiguous float64
// (anything else, a zero-stride broadcast or a transposed view included, is copied by numpy
// first); arrays it writes into must already be C-contiguous float64 (no silent copy that the
// caller would not see: anything else is refused with a TypeError).
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>

#include "checks.hpp"

namespace itd_pin_checks
{
  namespace nb = nanobind;

  using InMat = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
  using OutMat = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // an input matrix as Eigen sees it (no copy: the array is C-contiguous)
  inline Eigen::Map<const RowMatrix> in(const InMat & a)
  {
    return {a.data(), Eigen::Index(a.shape(0)), Eigen::Index(a.shape(1))};
  }

  // an output matrix as Eigen sees it, written in place
  inline Eigen::Map<RowMatrix> out(const OutMat & a)
  {
    return {a.data(), Eigen::Index(a.shape(0)), Eigen::Index(a.shape(1))};
  }

  // ArgumentError -> itd_pin.exceptions.InvalidInputError(argument, message);
  // CallOrderError -> itd_pin.compiled.CompiledCoreError(message); any other exception goes on
  // to nanobind's own translation. The classes are looked up when raised (the modules import
  // before the package's Python modules that hold them are done).
  // raise module.name(*texts) as the Python error (fallback(text) where that fails); plain C API
  // calls, so that it needs no type caster of the module that registered it
  inline void raise_as(
    const char * module, const char * name, const std::string & first, const std::string * second,
    PyObject * fallback, const std::string & text)
  {
    try
    {
      nb::object cls = nb::module_::import_(module).attr(name);
      nb::object a = nb::steal(PyUnicode_FromStringAndSize(first.data(), Py_ssize_t(first.size())));
      nb::object b = second ? nb::steal(PyUnicode_FromStringAndSize(second->data(), Py_ssize_t(second->size())))
                            : nb::object();
      nb::object args;
      if (a.is_valid() && (!second || b.is_valid()))
        args = nb::steal(second ? PyTuple_Pack(2, a.ptr(), b.ptr()) : PyTuple_Pack(1, a.ptr()));
      nb::object err = args.is_valid() ? nb::steal(PyObject_CallObject(cls.ptr(), args.ptr())) : nb::object();
      if (err.is_valid())
      {
        PyErr_SetObject(cls.ptr(), err.ptr());
        return;
      }
      PyErr_Clear();
    }
    catch (...)
    {
    }
    PyErr_SetString(fallback, text.c_str());
  }

  inline void register_translators()
  {
    nb::register_exception_translator(
      [](const std::exception_ptr & p, void *)
      {
        try
        {
          std::rethrow_exception(p);
        }
        catch (const std::logic_error & e)
        {
          const std::string what = e.what();
          if (what.size() > 1 && what[0] == argument_mark)
          {
            const std::size_t end = what.find(argument_mark, 1);
            const std::string argument = what.substr(1, end - 1);
            const std::string message = end == std::string::npos ? std::string() : what.substr(end + 1);
            raise_as("itd_pin.exceptions", "InvalidInputError", argument, &message, PyExc_ValueError, argument + ": " + message);
          }
          else if (what.size() > 1 && what[0] == order_mark)
            raise_as("itd_pin.compiled", "CompiledCoreError", what.substr(1), nullptr, PyExc_RuntimeError, what.substr(1));
          else
            throw;
        }
      });
  }
} // namespace itd_pin_checks
