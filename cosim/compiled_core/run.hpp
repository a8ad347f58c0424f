// Runs of macro steps in one call, where every part of a step is the core's (cosim/core/compiled_run.py
// drives it): at each point k the sampled groups' transfers and steps, the observers' parts, then the
// continuous groups' transfers and steps, in the orchestrator's order, returning to Python only where
// Python is needed. A part is a C entry point of the core (PartFn) and the object it steps.
#pragma once

#include "py_rows.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <tuple>

namespace cosim
{
  /// A part's step at point k, time t, over h: -1 to go on, else a code that stops the run there.
  using PartFn = std::int64_t (*)(std::uintptr_t self, std::int64_t k, double t, double h);

  struct Part
  {
    PartFn step;
    std::uintptr_t self;
  };

  /// A 1-D contiguous numpy array of T, checked; kept alive by the holder.
  template<typename T>
  T * vector_of(py::array a, const char * name, py::ssize_t & size, std::vector<py::object> & keep, bool write)
  {
    if (!py::isinstance<py::array_t<T>>(a) || !a.dtype().is(py::dtype::of<T>()) || a.ndim() != 1
        || !(a.flags() & py::array::c_style) || (write && !a.writeable()))
      throw std::invalid_argument(std::string(name) + ": must be a contiguous 1-D array of its type");
    size = a.shape(0);
    keep.push_back(a);
    return const_cast<T *>(static_cast<const T *>(a.data()));
  }

  /// A group's inputs copied from the outputs they are connected to: inbuf[dst] = outbuf[src].
  class Copy
  {
  public:
    Copy(py::array inbuf, py::array outbuf, py::array dst, py::array src)
    {
      py::ssize_t n_in, n_out, n_dst, n_src;
      in_ = vector_of<double>(inbuf, "inbuf", n_in, keep_, true);
      out_ = vector_of<double>(outbuf, "outbuf", n_out, keep_, false);
      dst_ = vector_of<py::ssize_t>(dst, "dst", n_dst, keep_, false);
      src_ = vector_of<py::ssize_t>(src, "src", n_src, keep_, false);
      if (n_dst != n_src)
        throw std::invalid_argument("Copy: dst and src must have one length");
      for (py::ssize_t i = 0; i < n_dst; ++i)
        if (dst_[i] < 0 || dst_[i] >= n_in || src_[i] < 0 || src_[i] >= n_out)
          throw std::out_of_range("Copy: an index outside its buffer");
      m_ = n_dst;
    }

    void copy()
    {
      for (py::ssize_t i = 0; i < m_; ++i)
        in_[dst_[i]] = out_[src_[i]];
    }

    static std::int64_t part(std::uintptr_t self, std::int64_t, double, double)
    {
      reinterpret_cast<Copy *>(self)->copy();
      return -1;
    }

  private:
    std::vector<py::object> keep_;
    double * in_;
    const double * out_;
    const py::ssize_t *dst_, *src_;
    py::ssize_t m_ = 0;
  };

  /// A log's hand-off to its own process (cosim/core/log_process.py, LogProcess.snapshot_part): at every
  /// `every`-th point the buffer copied into the ring's free slot, the point noted, and a code where
  /// Python is to send the noted points (BUNCH of them) or free a slot (none left).
  class Snapshot
  {
  public:
    Snapshot(
      py::array buffer, py::array rows, py::array slot_state, py::array heads_k, py::array heads_t,
      py::array heads_slot, py::array n_heads, std::int64_t every)
      : every_(every)
    {
      py::ssize_t m, s, b1, b2, b3, one;
      buffer_ = vector_of<double>(buffer, "buffer", m, keep_, false);
      if (rows.ndim() != 2 || rows.shape(1) != m)
        throw std::invalid_argument("Snapshot: rows must be (slots, buffer size)");
      rows_ = vector_of<double>(rows.attr("reshape")(-1), "rows", s, keep_, true);
      keep_.push_back(rows);
      slots_ = rows.shape(0), m_ = m;
      slot_state_ = vector_of<std::int64_t>(slot_state, "slot_state", one, keep_, true);
      heads_k_ = vector_of<std::int64_t>(heads_k, "heads_k", b1, keep_, true);
      heads_t_ = vector_of<double>(heads_t, "heads_t", b2, keep_, true);
      heads_slot_ = vector_of<std::int64_t>(heads_slot, "heads_slot", b3, keep_, true);
      py::ssize_t n1;
      n_heads_ = vector_of<std::int64_t>(n_heads, "n_heads", n1, keep_, true);
      if (one != 2 || n1 != 1 || b1 != b2 || b2 != b3 || every < 1)
        throw std::invalid_argument("Snapshot: slot_state (2,), heads of one length, n_heads (1,), every >= 1");
      bunch_ = b1;
    }

    std::int64_t step(std::int64_t k, double t)
    {
      if (k % every_)
        return -1;
      const std::int64_t slot = slot_state_[0]; // free: Python waited for one after the last point took one
      std::copy(buffer_, buffer_ + m_, rows_ + slot * m_);
      const std::int64_t j = n_heads_[0];
      heads_k_[j] = k, heads_t_[j] = t, heads_slot_[j] = slot;
      n_heads_[0] = j + 1;
      slot_state_[0] = (slot + 1) % slots_;
      slot_state_[1] -= 1;
      return (j + 1 == bunch_ || slot_state_[1] == 0) ? 0 : -1;
    }

    static std::int64_t part(std::uintptr_t self, std::int64_t k, double t, double)
    {
      return reinterpret_cast<Snapshot *>(self)->step(k, t);
    }

  private:
    std::int64_t every_;
    std::vector<py::object> keep_;
    const double * buffer_;
    double * rows_;
    std::int64_t *slot_state_, *heads_k_, *heads_slot_, *n_heads_;
    double * heads_t_;
    py::ssize_t slots_ = 0, m_ = 0, bunch_ = 0;
  };

  /// Where Run::advance returned: a sampled group's part failed, the observers are to run in Python, a
  /// continuous group's part failed, or the run's last point is done.
  enum Where : std::int64_t { BEFORE = 0, OBSERVE = 1, AFTER = 2, DONE = 3 };

  class Run
  {
  public:
    Run(std::vector<Part> before, std::vector<Part> observe, std::vector<Part> after, double t0, double h)
      : before_(std::move(before)), observe_(std::move(observe)), after_(std::move(after)), t0_(t0), h_(h)
    {
      if (observe_.size() > 62)
        throw std::invalid_argument("Run: at most 62 observers' parts (a bit mask of them)");
    }

    /// Points k, k + 1, ... as the orchestrator's loop steps them; with resume, point k's continuous
    /// groups first (its observers ran in Python). Returns (k, where, index, code): BEFORE or AFTER with
    /// the failing part's index and code, OBSERVE with the mask of the observers that asked (at k_stop
    /// at the latest), or DONE at k = n_steps.
    std::tuple<std::int64_t, std::int64_t, std::int64_t, std::int64_t>
    advance(std::int64_t k, bool resume, std::int64_t k_stop, std::int64_t n_steps)
    {
      std::int64_t at, code;
      if (resume)
      {
        if (parts(after_, k, t0_ + k * h_, at, code))
          return {k, AFTER, at, code};
        k += 1;
      }
      while (k < n_steps)
      {
        const double t = t0_ + k * h_;
        if (parts(before_, k, t, at, code))
          return {k, BEFORE, at, code};
        std::int64_t asked = 0;
        for (std::size_t i = 0; i < observe_.size(); ++i)
          if (observe_[i].step(observe_[i].self, k, t, h_) >= 0)
            asked |= std::int64_t(1) << i;
        if (asked || k == k_stop)
          return {k, OBSERVE, 0, asked};
        if (parts(after_, k, t, at, code))
          return {k, AFTER, at, code};
        k += 1;
      }
      return {k, DONE, 0, 0};
    }

  private:
    /// Each of `ps` in order until one returns a code: true with its index and code.
    bool parts(const std::vector<Part> & ps, std::int64_t k, double t, std::int64_t & at, std::int64_t & code)
    {
      for (std::size_t i = 0; i < ps.size(); ++i)
      {
        const std::int64_t c = ps[i].step(ps[i].self, k, t, h_);
        if (c >= 0)
        {
          at = (std::int64_t)i, code = c;
          return true;
        }
      }
      return false;
    }

    std::vector<Part> before_, observe_, after_;
    double t0_, h_;
  };
} // namespace cosim
