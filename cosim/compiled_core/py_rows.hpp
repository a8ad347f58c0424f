// Rows (rows.hpp) of numpy arrays: what the Python module's bindings hand the batches.
#pragma once

#include "rows.hpp"

#include <pybind11/numpy.h>

namespace py = pybind11;

namespace cosim
{
  /// a's rows: a float64 matrix of whole-element strides, writeable unless only read (the inputs); the
  /// rows keep a reference to the array. Its shape is the batch's to check (BoundRows::bind).
  inline Rows array_rows(py::array a, const char * name, bool read_only = false)
  {
    if (!py::isinstance<py::array_t<double>>(a) || a.dtype().kind() != 'f' || a.itemsize() != 8)
      throw std::invalid_argument(std::string(name) + ": must be a float64 array");
    if (a.ndim() != 2)
      throw std::invalid_argument(std::string(name) + ": must be a 2-d array");
    if (!read_only && !a.writeable())
      throw std::invalid_argument(std::string(name) + ": is read-only");
    const Index d = sizeof(double);
    if (a.strides(0) % d != 0 || a.strides(1) % d != 0)
      throw std::invalid_argument(std::string(name) + ": strides must be whole float64 elements");
    Rows r;
    // the array's reference, dropped with the GIL held (a batch is freed by Python's collector)
    r.keep = std::shared_ptr<const void>(new py::object(a), [](const void * p) {
      py::gil_scoped_acquire gil;
      delete static_cast<const py::object *>(p);
    });
    r.data = const_cast<double *>(static_cast<const double *>(a.data())); // written only where writeable
    r.rows = a.shape(0), r.cols = a.shape(1), r.s0 = a.strides(0) / d, r.s1 = a.strides(1) / d;
    return r;
  }

  /// a's rows, checked as array_rows does and to be n rows of at least min_cols columns.
  inline Rows rows_of(py::array a, Index n, Index min_cols, const char * name, bool read_only = false)
  {
    return checked_rows(array_rows(a, name, read_only), n, min_cols, name);
  }
} // namespace cosim
