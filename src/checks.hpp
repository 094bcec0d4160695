// The compiled core's boundary checks, one helper per kind (itd_pin._core and the ITD's
// itd_pin.robots.itd2._kernels): every bound entry point checks its arguments with these before
// it reads or writes through them. A failure throws ArgumentError (the argument's name and what
// is wrong; Python sees itd_pin.exceptions.InvalidInputError) or CallOrderError (an entry point
// called before the one that sets it up; Python sees itd_pin.compiled.CompiledCoreError); the
// modules register the translation (bindings.hpp).
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace itd_pin_checks
{
  // The errors' what() carries a mark and, for ArgumentError, the argument's name, so that the
  // translation (bindings.hpp) recognises them by their standard base class: each module holds
  // its own copy of these classes (hidden visibility), and a type test across the two modules'
  // copies does not match.
  constexpr char argument_mark = '\x1f', order_mark = '\x1e';

  // a bad argument: its name (the Python API's) and what is wrong with it
  struct ArgumentError : std::invalid_argument
  {
    ArgumentError(const std::string & name, const std::string & what)
    : std::invalid_argument(std::string(1, argument_mark) + name + argument_mark + what)
    {
    }
  };

  // an entry point called before the one that sets up what it uses, or while another runs
  struct CallOrderError : std::logic_error
  {
    explicit CallOrderError(const std::string & what)
    : std::logic_error(std::string(1, order_mark) + what)
    {
    }
  };

  [[noreturn]] inline void fail(const char * name, const std::string & what)
  {
    throw ArgumentError(name, what);
  }

  // a vector (or an array's total size) of exactly n entries
  inline void size(std::int64_t got, std::int64_t n, const char * name)
  {
    if (got != n)
      fail(name, "expected " + std::to_string(n) + " entries, got " + std::to_string(got));
  }

  // a matrix of `cols` columns and `rows` rows (rows < 0: any number)
  inline void shape(std::int64_t got_rows, std::int64_t got_cols, std::int64_t rows, std::int64_t cols, const char * name)
  {
    if ((rows >= 0 && got_rows != rows) || got_cols != cols)
      fail(
        name, "expected shape (" + (rows >= 0 ? std::to_string(rows) : std::string("N")) + ", "
                + std::to_string(cols) + "), got (" + std::to_string(got_rows) + ", " + std::to_string(got_cols)
                + ")");
  }

  // at least `rows` rows
  inline void min_rows(std::int64_t got, std::int64_t rows, const char * name)
  {
    if (got < rows)
      fail(name, "expected at least " + std::to_string(rows) + " rows, got " + std::to_string(got));
  }

  // every index in [0, bound)
  template<typename Indices>
  inline void indices(const Indices & idx, std::int64_t bound, const char * name)
  {
    for (std::int64_t i = 0; i < std::int64_t(idx.size()); ++i)
      if (idx[i] < 0 || idx[i] >= bound)
        fail(
          name, "index " + std::to_string(std::int64_t(idx[i])) + " out of range [0, " + std::to_string(bound) + ")");
  }

  // a count in [lo, hi]
  inline void count(std::int64_t got, std::int64_t lo, std::int64_t hi, const char * name)
  {
    if (got < lo || got > hi)
      fail(
        name, "expected " + std::to_string(lo) + " to " + std::to_string(hi) + ", got " + std::to_string(got));
  }

  // every entry finite
  template<typename Array>
  inline void finite(const Array & x, const char * name)
  {
    if (!x.allFinite())
      fail(name, "NaN or inf entries");
  }

  inline void finite_scalar(double x, const char * name)
  {
    if (!std::isfinite(x))
      fail(name, "must be finite");
  }
} // namespace itd_pin_checks
