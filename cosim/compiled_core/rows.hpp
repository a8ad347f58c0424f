// The rows of the co-simulation's exchange buffers a batch of the core reads and writes in place: a
// float64 (n, k) numpy array of any whole-element strides, row i the variables of member i.
#pragma once

#include <pybind11/numpy.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace cosim
{
  /// A float64 matrix of numpy's (rows, columns) with strides in elements: an exchange buffer's rows.
  struct Rows
  {
    py::array array; // kept: the buffer lives as long as this batch reads it
    double * data = nullptr;
    py::ssize_t rows = 0, cols = 0, s0 = 0, s1 = 0;
    double & operator()(py::ssize_t i, py::ssize_t j) const { return data[i * s0 + j * s1]; }
  };

  /// a's rows, checked: float64, n rows of at least min_cols columns, whole-element strides, writeable
  /// unless only read (the inputs).
  inline Rows rows_of(py::array a, py::ssize_t n, py::ssize_t min_cols, const char * name, bool read_only = false)
  {
    if (!py::isinstance<py::array_t<double>>(a) || a.dtype().kind() != 'f' || a.itemsize() != 8)
      throw std::invalid_argument(std::string(name) + ": must be a float64 array");
    if (a.ndim() != 2 || a.shape(0) != n || a.shape(1) < min_cols)
      throw std::invalid_argument(
        std::string(name) + ": must be (" + std::to_string(n) + ", >= " + std::to_string(min_cols) + ")");
    if (!read_only && !a.writeable())
      throw std::invalid_argument(std::string(name) + ": is read-only");
    const py::ssize_t d = sizeof(double);
    if (a.strides(0) % d != 0 || a.strides(1) % d != 0)
      throw std::invalid_argument(std::string(name) + ": strides must be whole float64 elements");
    Rows r;
    r.array = a;
    r.data = const_cast<double *>(static_cast<const double *>(a.data())); // written only where writeable
    r.rows = a.shape(0), r.cols = a.shape(1), r.s0 = a.strides(0) / d, r.s1 = a.strides(1) / d;
    return r;
  }

  /// Each of `at` (a variable's first column) with its width inside rows of `cols` columns, else refused.
  inline void check_starts(const std::vector<py::ssize_t> & at, const int * widths, py::ssize_t cols, const char * what)
  {
    for (std::size_t i = 0; i < at.size(); ++i)
      if (at[i] < 0 || at[i] + widths[i] > cols)
        throw std::invalid_argument(std::string("bind: an ") + what + " column is outside the rows");
  }

} // namespace cosim
