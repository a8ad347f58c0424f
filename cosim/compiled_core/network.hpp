// The platoon's range-limited predecessor links (paper Section 2, Assumption 2) with latency: every
// point's sample (the reference's and each UAV's eta, eta', eta'' and valid flag) goes into a ring of
// latency + 1 slots; each UAV receives the sample `latency` steps old of its predecessor where the
// distance between the two, measured at sending, is within the range and the sample was not lost (UAV 1
// follows the reference itself: no range or loss applies to it), and holds the last one it received
// otherwise. Reads its input rows and writes its output rows of the exchange buffers in place.
#pragma once

#include "rows.hpp"

#include <cmath>
#include <cstdint>

namespace cosim
{
  class Network
  {
  public:
    /// n UAVs, `latency` steps of delay, the communication range kappa_c [m].
    Network(Index n, Index latency, double range) : n_(n), slots_(latency + 1), range_(range)
    {
      if (n < 1 || latency < 0)
        throw std::invalid_argument("Network: n >= 1 UAVs, latency >= 0");
      snaps_.assign(slots_ * (n + 1) * 18, 0.0), valids_.assign(slots_ * (n + 1), 0.0);
    }

    /// states (n + 1, >= 18): eta, eta', eta'' of the reference (row 0) and each UAV; valid (n + 1, >= 1);
    /// out (n, >= 21): per UAV its predecessor's eta, eta', eta'' as received, link_up, distance, pred_valid.
    void bind(Rows states, Rows valid, Rows out)
    {
      states_ = checked_rows(std::move(states), n_ + 1, 18, "states");
      valid_ = checked_rows(std::move(valid), n_ + 1, 1, "valid");
      out_ = checked_rows(std::move(out), n_, 21, "out");
      bound_ = true;
    }

    /// Every slot the current sample (as if it had always been sent), then the outputs from it.
    void initialize()
    {
      check_bound();
      for (Index s = 0; s < slots_; ++s)
        write_slot(s);
      w_ = 0;
      deliver(nullptr, 0);
    }

    /// One step: this point's sample into the next slot, then the outputs. lost (n,) where a sample is
    /// lost this step (nullptr: none), forced the UAV whose link is forced down (0: none).
    void step(const bool * lost, Index forced)
    {
      w_ = (w_ + 1) % slots_;
      write_slot(w_);
      deliver(lost, forced);
    }

    /// step, checked to be bound: lost (n,) or nullptr.
    void step_checked(const bool * lost, Index forced)
    {
      check_bound();
      step(lost, forced);
    }

    Index size() const { return n_; }

    /// step with no loss and no link forced down (what the C entry calls: bound by its caller).
    std::int64_t step_core()
    {
      step(nullptr, 0);
      return -1;
    }

  private:
    void check_bound() const
    {
      if (!bound_)
        throw std::logic_error("Network: bind its rows first");
    }

    double * snap(Index slot) { return &snaps_[slot * (n_ + 1) * 18]; }

    void write_slot(Index s)
    {
      double * dst = snap(s);
      for (Index i = 0; i <= n_; ++i)
      {
        valids_[s * (n_ + 1) + i] = valid_(i, 0);
        for (int j = 0; j < 18; ++j)
          dst[18 * i + j] = states_(i, j);
      }
    }

    static double distance(const double * a, const double * b)
    {
      const double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
      return std::sqrt(dx * dx + dy * dy + dz * dz);
    }

    /// The true distance at t from the sample just written, and the delivery of the one in the slot
    /// after it (written `latency` steps before; this one when latency = 0).
    void deliver(const bool * lost, Index forced)
    {
      const double * now = snap(w_);
      const Index d = (w_ + 1) % slots_;
      const double * sent = snap(d);
      const double * valid = &valids_[d * (n_ + 1)];
      for (Index i = 0; i < n_; ++i)
      {
        out_(i, 19) = distance(now + 18 * i, now + 18 * (i + 1));
        bool up = distance(sent + 18 * i, sent + 18 * (i + 1)) <= range_ && !(lost && lost[i]); // at sending
        if (i == 0)
          up = true;
        if (i == forced - 1)
          up = false;
        if (up) // row i of the sample is UAV i + 1's predecessor; its flag travels with it
        {
          for (int j = 0; j < 18; ++j)
            out_(i, j) = sent[18 * i + j];
          out_(i, 20) = valid[i];
        }
        out_(i, 18) = up ? 1.0 : 0.0;
      }
    }

    Index n_, slots_;
    double range_;
    std::vector<double> snaps_, valids_; // (slots, n + 1, 18), (slots, n + 1)
    Index w_ = 0;                  // the slot written last
    Rows states_, valid_, out_;
    bool bound_ = false;
  };
} // namespace cosim
