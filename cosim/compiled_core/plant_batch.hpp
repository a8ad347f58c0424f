// The plants of one model stepped together (docs/control-law.md §1, paper eq. 3): each body's held
// inputs read from its input row, the paper's disturbance at the RK4 stage times, RK4 with ABA
// (models.hpp), the checks after a step (the Euler singularity, a non-finite state) and the outputs
// written into its output row of the exchange buffers. tests/oracle/plant.py (pin.aba through the
// bindings, numpy) is what the tests hold it to.
//
// The state is kept in Pinocchio's joint order (q = eta[PERM]), (6, n) column-major: column j is body j.
#pragma once

#include "allocation.hpp"
#include "cascade.hpp" // body_jacobian
#include "models.hpp"
#include "rows.hpp"

#include <optional>

namespace cosim
{
  /// eta index <-> Pinocchio q index (its own inverse): [x, y, z, phi, theta, psi] <-> [x, y, z, psi, theta, phi]
  constexpr int Q_OF_ETA[6] = {0, 1, 2, 5, 4, 3};

  /// The paper's Section 5 disturbance tau_dist(t) of unit amplitude, eta order (the operator between
  /// sin(t) and cos(0.2 t), lost in the paper's text, taken as a minus: docs/control-law.md §1 [choice]).
  inline void disturbance_base(double t, double * d)
  {
    d[0] = std::sin(t) - std::cos(0.2 * t) + std::cos(5.0 * t);
    d[1] = std::cos(1.2 * t) + std::sin(t);
    d[2] = std::sin(0.9 * t) + std::cos(0.5 * t);
    d[3] = std::cos(0.3 * t) + std::sin(t);
    d[4] = std::sin(3.0 * t) + std::cos(6.0 * t);
    d[5] = std::cos(5.0 * t) + std::sin(0.9 * t);
  }

  /// The unit disturbance at t in Pinocchio's order into row (6,).
  inline void disturbance_q(double t, double * row)
  {
    double d[6];
    disturbance_base(t, d);
    for (int r = 0; r < 6; ++r)
      row[r] = d[Q_OF_ETA[r]];
  }

  /// An actuator fault of one body: over [start, stop) the force on eta axis `axis` is scaled (-1: none).
  struct Fault
  {
    int axis = -1;
    double scale = 1.0, start = 0.0, stop = 0.0;
    bool active(double t) const { return axis >= 0 && start <= t && t < stop; }
  };

  enum class PlantIn { TAU, TAU_EXT };
  constexpr std::size_t N_PLANT_IN = 2;
  enum class PlantOut { ETA, ETA_DOT, ETA_DDOT, TAU_DIST, TAU_APPLIED, SATURATED, POSITION, QUATERNION, THRUST_MARGIN };
  constexpr std::size_t N_PLANT_OUT = 9;

  /// A body's rotors: its allocation matrix A (6, m), the thrust limits [0, f_max] and the weights of
  /// the allocation's residual (an under-actuated vehicle's: it keeps thrust before torque) or none.
  struct Rotors
  {
    allocation::Mat A;
    allocation::Vec f_max;
    std::optional<allocation::Vec6> weights;
    Eigen::MatrixXd A_pinv; // A's pseudo-inverse, made once
  };

  class PlantBatch
  {
  public:
    /// n bodies of model 0 of `models`: per body (6, n) column-major in Pinocchio order the drag D_lin,
    /// D_quad and the disturbance's amplitude S; the same amplitude (n, 6) row-major in eta order for
    /// the published tau_dist; the initial state q0, v0 (6, n); sin(singularity margin).
    PlantBatch(
      Models & models, Index n, int substeps, std::vector<double> D_lin, std::vector<double> D_quad,
      std::vector<double> S, std::vector<double> scale_eta, std::vector<Fault> faults, std::vector<double> q0,
      std::vector<double> v0, double sin_margin)
      : models_(&models), n_(n), substeps_(substeps), D_lin_(std::move(D_lin)), D_quad_(std::move(D_quad)),
        S_(std::move(S)), scale_eta_(std::move(scale_eta)), faults_(std::move(faults)), sin_margin_(sin_margin)
    {
      const std::size_t k = 6 * (std::size_t)n;
      if (n < 1 || substeps < 1 || D_lin_.size() != k || D_quad_.size() != k || S_.size() != k
          || scale_eta_.size() != k || q0.size() != k || v0.size() != k || faults_.size() != (std::size_t)n)
        throw std::invalid_argument("PlantBatch: n >= 1 bodies, substeps >= 1, (6, n) coefficients and state");
      if (models.size() < 1)
        throw std::invalid_argument("PlantBatch: no model");
      q_ = std::move(q0), v_ = std::move(v0);
      rotors_.resize(n);
      a_.assign(k, 0.0), tau_q_.assign(k, 0.0), extra_q_.assign(k, 0.0);
      q_prev_.assign(k, 0.0), v_prev_.assign(k, 0.0), q_new_.assign(k, 0.0), v_new_.assign(k, 0.0);
      base_.assign(6 * (3 * substeps + 1), 0.0), base_now_.assign(6, 0.0);
    }

    Index size() const { return n_; }

    /// The rows it reads (tau, tau_ext) and writes (eta, eta_dot, eta_ddot, tau_dist, tau_applied,
    /// saturated, position, quaternion), any strides; in_at, out_at where each variable starts.
    void bind(Rows inputs, Rows outputs, std::vector<Index> in_at, std::vector<Index> out_at)
    {
      rows_.bind(inputs, outputs, in_at, out_at, n_, {6, 6}, {6, 6, 6, 6, 6, 1, 3, 4, 1});
    }

    /// Body j flies through rotors: A (6, m) column-major, f_max (m,), weights (6,) or empty (none).
    void set_rotors(Index j, std::vector<double> A, std::vector<double> f_max, std::vector<double> weights)
    {
      const auto m = (Eigen::Index)f_max.size();
      if (j < 0 || j >= n_ || m < 1 || A.size() != 6 * f_max.size() || !(weights.empty() || weights.size() == 6))
        throw std::invalid_argument("set_rotors: a body of the batch, A (6, m) with m >= 1 thrust limits, 0 or 6 weights");
      Rotors r{Eigen::Map<const allocation::Mat>(A.data(), 6, m), Eigen::Map<const allocation::Vec>(f_max.data(), m), {}, {}};
      r.A_pinv = allocation::pseudo_inverse(r.A);
      if (!weights.empty())
        r.weights = Eigen::Map<const allocation::Vec6>(weights.data());
      rotors_[j] = std::move(r);
    }

    /// The held inputs from the rows: tau (its faulty axis scaled where a fault is active at t), through
    /// the body's rotors where it has them, into tau_applied and tau_q; tau_ext into extra_q.
    void hold(double t)
    {
      check_bound();
      for (Index j = 0; j < n_; ++j)
      {
        double tau[6];
        for (int r = 0; r < 6; ++r)
          tau[r] = in(j, PlantIn::TAU, r);
        if (faults_[j].active(t))
          tau[faults_[j].axis] = tau[faults_[j].axis] * faults_[j].scale;
        out(j, PlantOut::SATURATED) = 0.0;
        out(j, PlantOut::THRUST_MARGIN) = 1.0; // generalized actuation: no rotor limit
        if (rotors_[j])
          through_rotors(j, *rotors_[j], tau);
        for (int r = 0; r < 6; ++r)
        {
          out(j, PlantOut::TAU_APPLIED, r) = tau[r];
          tau_q_[6 * j + r] = tau[Q_OF_ETA[r]];
          extra_q_[6 * j + r] = in(j, PlantIn::TAU_EXT, Q_OF_ETA[r]);
        }
      }
    }

    /// The accelerations at t for the current state under the held inputs (update_acceleration), and
    /// the unit disturbance at t the outputs publish.
    void accelerate(double t)
    {
      disturbance_q(t, base_now_.data());
      models_->accel_core(
        n_, q_.data(), v_.data(), tau_q_.data(), extra_q_.data(), D_lin_.data(), D_quad_.data(), S_.data(),
        base_now_.data(), a_.data());
    }

    /// RK4 over [t, t + h] under the held inputs: -1, or the first body near the Euler singularity
    /// (|cos theta| < sin margin: its index), else the first with a non-finite state (n + its index).
    /// The state reached becomes the batch's either way; the one before stays in q_prev, v_prev.
    std::int64_t advance(double t, double h)
    {
      const int sub = substeps_;
      const double dt = h / sub;
      for (int k = 0; k < sub; ++k)
      {
        const double tk = t + k * dt;
        disturbance_q(tk, &base_[6 * (3 * k)]);
        disturbance_q(tk + 0.5 * dt, &base_[6 * (3 * k + 1)]);
        disturbance_q(tk + dt, &base_[6 * (3 * k + 2)]);
      }
      disturbance_q(t + h, &base_[6 * (3 * sub)]);
      models_->rk4_core(
        n_, q_.data(), v_.data(), tau_q_.data(), extra_q_.data(), D_lin_.data(), D_quad_.data(), S_.data(),
        base_.data(), 6, 1, h, sub, q_new_.data(), v_new_.data(), a_.data());
      // copies, not swaps: Python holds views of q_ and v_
      q_prev_ = q_, v_prev_ = v_;
      std::copy(q_new_.begin(), q_new_.end(), q_.begin()), std::copy(v_new_.begin(), v_new_.end(), v_.begin());
      std::copy(&base_[6 * (3 * sub)], &base_[6 * (3 * sub)] + 6, base_now_.begin());
      std::int64_t singular = -1, bad = -1;
      for (Index j = 0; j < n_; ++j)
      {
        const double * q = &q_[6 * j];
        if (singular < 0 && std::abs(std::cos(q[4])) < sin_margin_)
          singular = j;
        if (bad < 0)
          for (int r = 0; r < 6; ++r)
            if (!(std::isfinite(q[r]) && std::isfinite(v_[6 * j + r]) && std::isfinite(a_[6 * j + r])))
            {
              bad = j;
              break;
            }
      }
      return singular >= 0 ? singular : bad >= 0 ? n_ + bad : -1;
    }

    /// The outputs from the state: eta, eta', eta'' (eta order), tau_dist = scale base + tau_ext, the
    /// position and the attitude quaternion [x, y, z, w] of the ZYX angles.
    void publish()
    {
      check_bound();
      for (Index j = 0; j < n_; ++j)
      {
        const double * q = &q_[6 * j];
        double eta[6];
        for (int r = 0; r < 6; ++r)
        {
          const int p = Q_OF_ETA[r];
          eta[r] = q[p];
          out(j, PlantOut::ETA, r) = q[p];
          out(j, PlantOut::ETA_DOT, r) = v_[6 * j + p];
          out(j, PlantOut::ETA_DDOT, r) = a_[6 * j + p];
          out(j, PlantOut::TAU_DIST, r) = scale_eta_[6 * j + r] * base_now_[p] + extra_q_[6 * j + p];
        }
        for (int r = 0; r < 3; ++r)
          out(j, PlantOut::POSITION, r) = q[r];
        const double hf = 0.5 * eta[3], ht = 0.5 * eta[4], hp = 0.5 * eta[5];
        const double cf = std::cos(hf), sf = std::sin(hf), ct = std::cos(ht), st = std::sin(ht);
        const double cp = std::cos(hp), sp = std::sin(hp);
        out(j, PlantOut::QUATERNION, 0) = sf * ct * cp - cf * st * sp;
        out(j, PlantOut::QUATERNION, 1) = cf * st * cp + sf * ct * sp;
        out(j, PlantOut::QUATERNION, 2) = cf * ct * sp - sf * st * cp;
        out(j, PlantOut::QUATERNION, 3) = cf * ct * cp + sf * st * sp;
      }
    }

    /// One macro step from the rows: hold, advance, and the outputs where nothing failed; advance's code.
    std::int64_t step(double t, double h)
    {
      hold(t);
      const std::int64_t code = advance(t, h);
      if (code < 0)
        publish();
      return code;
    }

    /// step without the checks of bind (what the C entry calls: bound by its caller).
    std::int64_t step_core(double t, double h) { return step(t, h); }

    // the arrays Python reads and writes in place (module.cpp makes (6, n) views of them)
    std::vector<double> & q() { return q_; }
    std::vector<double> & v() { return v_; }
    std::vector<double> & a() { return a_; }
    std::vector<double> & tau_q() { return tau_q_; }
    std::vector<double> & extra_q() { return extra_q_; }
    std::vector<double> & q_prev() { return q_prev_; }
    std::vector<double> & v_prev() { return v_prev_; }
    std::vector<double> & base_now() { return base_now_; }

  private:
    /// tau (6,) replaced by what the rotors realise of it: the body wrench J_b^-T tau allocated within
    /// the thrust limits, J_b^T of the wrench achieved. Saturated: a rotor at its limit left the wrench
    /// unreproduced (a wrench off the rotors' span with every rotor inside its limits, a multirotor's
    /// thrust computed on the attitude of the step before, is no saturation: tau_applied says what was
    /// realised).
    void through_rotors(Index j, const Rotors & rotors, double * tau)
    {
      double eta[6];
      for (int r = 0; r < 6; ++r)
        eta[r] = q_[6 * j + Q_OF_ETA[r]];
      const cascade::Mat6 J_b = cascade::body_jacobian(eta);
      const allocation::Vec6 w = J_b.transpose().partialPivLu().solve(Eigen::Map<const allocation::Vec6>(tau));
      const allocation::Vec lo = allocation::Vec::Zero(rotors.f_max.size());
      const allocation::Allocation a =
        allocation::allocate(rotors.A, w, lo, rotors.f_max, rotors.weights ? &*rotors.weights : nullptr, 1e-8, &rotors.A_pinv);
      const allocation::Vec6 applied = J_b.transpose() * a.wrench;
      for (int r = 0; r < 6; ++r)
        tau[r] = applied[r];
      out(j, PlantOut::THRUST_MARGIN) = (1.0 - a.thrusts.cwiseQuotient(rotors.f_max).array()).minCoeff();
      out(j, PlantOut::SATURATED) = !a.feasible && a.any_saturated() ? 1.0 : 0.0;
    }

    void check_bound() const
    {
      if (!rows_.bound)
        throw std::logic_error("PlantBatch: bind its rows first");
    }
    double & in(Index j, PlantIn v, int r) { return rows_.input(j, static_cast<std::size_t>(v), r); }
    double & out(Index j, PlantOut v, int r = 0) { return rows_.output(j, static_cast<std::size_t>(v), r); }

    Models * models_;
    Index n_;
    int substeps_;
    std::vector<double> D_lin_, D_quad_, S_, scale_eta_;
    std::vector<Fault> faults_;
    std::vector<std::optional<Rotors>> rotors_;
    double sin_margin_;
    std::vector<double> q_, v_, a_, tau_q_, extra_q_, q_prev_, v_prev_, q_new_, v_new_, base_, base_now_;
    BoundRows<N_PLANT_IN, N_PLANT_OUT> rows_;
  };
} // namespace cosim
