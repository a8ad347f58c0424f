// The run monitor's statistics at one communication point (docs/control-law.md §8: the funnel ratio
// against the enforced bounds, breaches, |delta| against lambda1 rho(T), input bounds, neighbour
// distances, link-down and saturated time, collisions, thrust margins, the attitude loops' largest
// error and tilt-limited time), updated in place in the
// monitor's arrays from the controllers', plants' and network's output rows. What
// cosim.platoon.running.monitor's Monitor.observe does at every point; its events stay Python's.
#pragma once

#include "py_rows.hpp"

namespace cosim
{
  /// A contiguous numpy array of T with the given shape, checked; the array kept alive by the holder.
  template<typename T>
  T * typed(py::dict d, const char * key, std::vector<py::ssize_t> shape, std::vector<py::object> & keep)
  {
    if (!d.contains(key))
      throw std::invalid_argument(std::string("monitor: no array ") + key);
    py::array a = py::reinterpret_borrow<py::array>(d[key]);
    if (!py::isinstance<py::array_t<T>>(a) || !a.dtype().is(py::dtype::of<T>()))
      throw std::invalid_argument(std::string("monitor: ") + key + " has the wrong dtype");
    if (a.ndim() != (py::ssize_t)shape.size() || !(a.flags() & py::array::c_style) || !a.writeable())
      throw std::invalid_argument(std::string("monitor: ") + key + " must be a writeable C-contiguous array");
    for (std::size_t i = 0; i < shape.size(); ++i)
      if (a.shape(i) != shape[i])
        throw std::invalid_argument(std::string("monitor: ") + key + " has the wrong shape");
    keep.push_back(a);
    return static_cast<T *>(a.mutable_data());
  }

  class MonitorStats
  {
  public:
    /// n UAVs, macro step h, the safety distance [m]; `arrays` the monitor's statistics (their names
    /// are Monitor's attributes'), the point's progress (2,), counts (4,) and asks (4,).
    MonitorStats(py::ssize_t n, double h, double safety, py::dict arrays) : n_(n), h_(h), safety_(safety)
    {
      auto f6 = [&](const char * k) { return typed<double>(arrays, k, {n, 6}, keep_); };
      auto f1 = [&](const char * k) { return typed<double>(arrays, k, {n}, keep_); };
      auto b6 = [&](const char * k) { return typed<bool>(arrays, k, {n, 6}, keep_); };
      auto b1 = [&](const char * k) { return typed<bool>(arrays, k, {n}, keep_); };
      max_ratio_ = f6("max_ratio"), last_outside_ = f6("last_outside"), max_tau_ = f6("max_tau");
      max_tau_G_ = f6("max_tau_G"), delta_end_ = f6("delta_end");
      breach_steps_ = typed<std::int64_t>(arrays, "breach_steps", {n, 6}, keep_);
      breach_events_ = typed<std::int64_t>(arrays, "breach_events", {n, 6}, keep_);
      min_dist_ = f1("min_dist"), max_dist_ = f1("max_dist"), link_down_ = f1("link_down_time");
      sat_time_ = f1("saturated_time"), min_margin_ = f1("min_margin");
      max_att_error_ = f1("max_att_error"), tilt_time_ = f1("tilt_limited_time");
      collisions_ = typed<std::int64_t>(arrays, "collisions", {n}, keep_);
      breach_prev_ = b6("breach_prev"), rising_ = b6("rising"), active_ = b6("active");
      up_prev_ = b1("up_prev"), coll_prev_ = b1("coll_prev"), up_changed_ = b1("up_changed"), coll_new_ = b1("coll_new");
      H_ = typed<double>(arrays, "H", {6}, keep_), bound_T_ = typed<double>(arrays, "bound_T", {6}, keep_);
      progress_ = typed<double>(arrays, "progress", {2}, keep_);
      counts_ = typed<std::int64_t>(arrays, "counts", {4}, keep_);
      asks_ = typed<double>(arrays, "asks", {4}, keep_);
    }

    /// The rows a point reads (any strides, read only): the controllers' delta, s, breach, tau and the
    /// true model's G (n, >= 6), the network's distances and links, the plants' saturation and thrust
    /// margins (n, >= 1).
    void bind(
      py::array delta, py::array s, py::array breach, py::array tau, py::array G, py::array dist, py::array up,
      py::array sat, py::array margin)
    {
      delta_ = rows_of(delta, n_, 6, "delta", true), s_ = rows_of(s, n_, 6, "s", true);
      breach_ = rows_of(breach, n_, 6, "breach", true), tau_ = rows_of(tau, n_, 6, "tau", true);
      G_ = rows_of(G, n_, 6, "G", true), dist_ = rows_of(dist, n_, 1, "dist", true);
      up_ = rows_of(up, n_, 1, "up", true), sat_ = rows_of(sat, n_, 1, "sat", true);
      margin_ = rows_of(margin, n_, 1, "margin", true);
      bound_ = true;
    }

    /// The attitude loops' rows (m, >= 1), any strides, read only: their error Psi and whether the tilt
    /// was limited; uav[i] the 0-based UAV of loop i.
    void bind_attitude(py::array error, py::array tilt, std::vector<py::ssize_t> uav)
    {
      const auto m = (py::ssize_t)uav.size();
      for (auto i : uav)
        if (i < 0 || i >= n_)
          throw std::invalid_argument("bind_attitude: a UAV index outside the platoon");
      att_error_ = rows_of(error, m, 1, "attitude_error", true), tilt_ = rows_of(tilt, m, 1, "tilt_limited", true);
      att_uav_ = std::move(uav);
    }

    /// One point's statistics at t, in place; counts = (rising breaches, link changes, new collisions,
    /// whether any |delta| is outside lambda1 rho(T)). Axes not active (roll and pitch under the
    /// cascade) are left out. NaN compares as the statistics' numpy forms do (a NaN ratio or |tau| is
    /// kept, as np.fmax would not).
    void accumulate(double t)
    {
      if (!bound_)
        throw std::logic_error("MonitorStats: bind its rows first");
      accumulate_core(t);
    }

    /// The monitor's observe as a part of a compiled run of steps at point k: the statistics, the point
    /// counted, and 0 where the monitor's Python has more to do (an event, the point at T, a fault's
    /// mark, convergence: asks = k_T, the next mark's time, whether converged, t0), else -1.
    std::int64_t part_step(std::int64_t k, double t)
    {
      accumulate_core(t);
      progress_[0] += 1;
      progress_[1] = t;
      const bool converges = asks_[2] == 0.0 && t >= asks_[3] && !counts_[3];
      const bool ask = counts_[0] || counts_[1] || counts_[2] || (double)k == asks_[0] || t >= asks_[1] || converges;
      return ask ? 0 : -1;
    }

  private:
    static void take_max(double & m, double x) { m = (x > m || x != x) ? x : m; }

    void accumulate_core(double t)
    {
      std::int64_t n_rising = 0, n_up = 0, n_coll = 0;
      bool outside_any = false;
      for (py::ssize_t i = 0; i < n_; ++i)
      {
        for (int j = 0; j < 6; ++j)
        {
          const py::ssize_t ij = 6 * i + j;
          if (!active_[ij])
            continue;
          const double r = s_(i, j), m = -r / H_[j];
          take_max(max_ratio_[ij], (r > m || r != r) ? r : m); // the funnel ratio max(s, -s / H)
          const bool b = breach_(i, j) > 0.5;
          if (b)
            breach_steps_[ij] += 1;
          rising_[ij] = b && !breach_prev_[ij];
          if (rising_[ij])
            breach_events_[ij] += 1, n_rising += 1;
          breach_prev_[ij] = b;
          const double d = delta_(i, j);
          delta_end_[ij] = d;
          if (std::abs(d) >= bound_T_[j])
            last_outside_[ij] = t, outside_any = true;
          take_max(max_tau_[ij], std::abs(tau_(i, j)));
          take_max(max_tau_G_[ij], std::abs(tau_(i, j) - G_(i, j)));
        }
        const double dd = dist_(i, 0);
        if (dd < min_dist_[i] || dd != dd)
          min_dist_[i] = dd;
        if (dd > max_dist_[i] || dd != dd)
          max_dist_[i] = dd;
        const bool u = up_(i, 0) > 0.5;
        if (!u)
          link_down_[i] += h_;
        if (sat_(i, 0) > 0.5)
          sat_time_[i] += h_;
        up_changed_[i] = u != up_prev_[i];
        if (up_changed_[i])
          n_up += 1;
        up_prev_[i] = u;
        const bool c = i > 0 && dd < safety_; // UAV 1's distance is to the reference point, not a vehicle
        coll_new_[i] = c && !coll_prev_[i];
        if (coll_new_[i])
          collisions_[i] += 1, n_coll += 1;
        coll_prev_[i] = c;
        const double mm = margin_(i, 0); // np.fmin: the first point replaces the initial NaN, a NaN margin none
        if (min_margin_[i] != min_margin_[i] || mm < min_margin_[i])
          min_margin_[i] = mm;
      }
      for (std::size_t a = 0; a < att_uav_.size(); ++a)
      {
        const py::ssize_t i = att_uav_[a];
        const double e = att_error_((py::ssize_t)a, 0);
        max_att_error_[i] = e <= max_att_error_[i] ? max_att_error_[i] : e; // the first point replaces the NaN
        if (tilt_((py::ssize_t)a, 0) > 0.5)
          tilt_time_[i] += h_;
      }
      counts_[0] = n_rising, counts_[1] = n_up, counts_[2] = n_coll, counts_[3] = outside_any ? 1 : 0;
    }

    py::ssize_t n_;
    double h_, safety_;
    std::vector<py::object> keep_;
    double *max_ratio_, *last_outside_, *max_tau_, *max_tau_G_, *delta_end_, *min_dist_, *max_dist_, *link_down_;
    double *sat_time_, *min_margin_, *max_att_error_, *tilt_time_, *H_, *bound_T_, *progress_, *asks_;
    std::int64_t *breach_steps_, *breach_events_, *collisions_, *counts_;
    bool *breach_prev_, *rising_, *active_, *up_prev_, *coll_prev_, *up_changed_, *coll_new_;
    Rows delta_, s_, breach_, tau_, G_, dist_, up_, sat_, margin_, att_error_, tilt_;
    std::vector<py::ssize_t> att_uav_;
    bool bound_ = false;
  };
} // namespace cosim
