// The rows of the co-simulation's exchange buffers a batch of the core reads and writes in place: a
// float64 (n, k) matrix of any whole-element strides, row i the variables of member i. Plain C++: the
// Python module makes them of numpy arrays (py_rows.hpp), an FMU of its own variables' arrays.
#pragma once

#include <array>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace cosim
{
  /// The core's index type (numpy's Py_ssize_t is the same type on every platform the core builds on).
  using Index = std::ptrdiff_t;

  /// A float64 matrix of (rows, columns) with strides in elements: an exchange buffer's rows.
  struct Rows
  {
    std::shared_ptr<const void> keep; // what holds the memory, kept as long as a batch reads it (or none)
    double * data = nullptr;
    Index rows = 0, cols = 0, s0 = 0, s1 = 0;
    double & operator()(Index i, Index j) const { return data[i * s0 + j * s1]; }
  };

  /// Contiguous row-major rows over memory the caller keeps alive.
  inline Rows contiguous_rows(double * data, Index rows, Index cols)
  {
    Rows r;
    r.data = data, r.rows = rows, r.cols = cols, r.s0 = cols, r.s1 = 1;
    return r;
  }

  /// r, checked: n rows of at least min_cols columns.
  inline Rows checked_rows(Rows r, Index n, Index min_cols, const char * name)
  {
    if (r.data == nullptr || r.rows != n || r.cols < min_cols)
      throw std::invalid_argument(
        std::string(name) + ": must be (" + std::to_string(n) + ", >= " + std::to_string(min_cols) + ")");
    return r;
  }

  /// Each of `at` (a variable's first column) with its width inside rows of `cols` columns, else refused.
  inline void check_starts(const std::vector<Index> & at, const int * widths, Index cols, const char * what)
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
    std::array<Index, NI> in_at{};
    std::array<Index, NO> out_at{};
    bool bound = false;

    void bind(
      Rows inputs, Rows outputs, const std::vector<Index> & in_starts, const std::vector<Index> & out_starts, Index n,
      const std::array<int, NI> & in_widths, const std::array<int, NO> & out_widths, Index min_in = 1,
      Index min_out = 1)
    {
      if (in_starts.size() != NI || out_starts.size() != NO)
        throw std::invalid_argument(
          "bind: " + std::to_string(NI) + " input and " + std::to_string(NO) + " output columns");
      in = checked_rows(std::move(inputs), n, min_in, "inputs");
      out = checked_rows(std::move(outputs), n, min_out, "outputs");
      check_starts(in_starts, in_widths.data(), in.cols, "input");
      check_starts(out_starts, out_widths.data(), out.cols, "output");
      std::copy(in_starts.begin(), in_starts.end(), in_at.begin());
      std::copy(out_starts.begin(), out_starts.end(), out_at.begin());
      bound = true;
    }

    /// Input variable v's entry k of row i, and the same of an output.
    double & input(Index i, std::size_t v, int k = 0) const { return in(i, in_at[v] + k); }
    double & output(Index i, std::size_t v, int k = 0) const { return out(i, out_at[v] + k); }
  };
} // namespace cosim
