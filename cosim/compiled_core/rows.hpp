// The rows of the co-simulation's exchange buffers a batch of the core reads and writes in place: a
// float64 (n, k) numpy array of any whole-element strides, row i the variables of member i.
#pragma once

#include <pybind11/numpy.h>

#include <array>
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


  /// A batch's rows of the exchange buffers, bound: its inputs (read only) and outputs (n rows each,
  /// any strides) and the column where each of its NI input and NO output variables starts, checked
  /// against the variables' widths.
  template<std::size_t NI, std::size_t NO>
  struct BoundRows
  {
    Rows in, out;
    std::array<py::ssize_t, NI> in_at{};
    std::array<py::ssize_t, NO> out_at{};
    bool bound = false;

    void bind(
      py::array inputs, py::array outputs, const std::vector<py::ssize_t> & in_starts,
      const std::vector<py::ssize_t> & out_starts, py::ssize_t n, const std::array<int, NI> & in_widths,
      const std::array<int, NO> & out_widths, py::ssize_t min_in = 1, py::ssize_t min_out = 1)
    {
      if (in_starts.size() != NI || out_starts.size() != NO)
        throw std::invalid_argument(
          "bind: " + std::to_string(NI) + " input and " + std::to_string(NO) + " output columns");
      in = rows_of(inputs, n, min_in, "inputs", true);
      out = rows_of(outputs, n, min_out, "outputs");
      check_starts(in_starts, in_widths.data(), in.cols, "input");
      check_starts(out_starts, out_widths.data(), out.cols, "output");
      std::copy(in_starts.begin(), in_starts.end(), in_at.begin());
      std::copy(out_starts.begin(), out_starts.end(), out_at.begin());
      bound = true;
    }

    /// Input variable v's entry k of row i, and the same of an output.
    double & input(py::ssize_t i, std::size_t v, int k = 0) const { return in(i, in_at[v] + k); }
    double & output(py::ssize_t i, std::size_t v, int k = 0) const { return out(i, out_at[v] + k); }
  };
} // namespace cosim
