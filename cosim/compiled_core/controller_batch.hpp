// The controllers of one law stepped together: every UAV's step of the paper's law (law.hpp) over its
// nominal M, C eta', G (models.hpp), reading its input row and writing its output row of the
// co-simulation's exchange buffers in place. What cosim.platoon.components.controller's group and
// single controller call, once a macro step (docs/control-law.md names the function of each equation).
#pragma once

#include "law.hpp"
#include "models.hpp"
#include "rows.hpp"

#include <array>

namespace cosim
{
  /// The law's resolved numbers (controllers.law.Law, controllers.gains.ResolvedGains): choices as
  /// flags, per-axis values (6,), the RBF layout and the gain schedule.
  struct Coefficients
  {
    bool ppc = true;      // error_map == "ppc"
    bool relative = true; // lumped_error == "relative"
    bool observer = true; // compensation == "observer"
    bool standard = true; // adaptive_law == "standard"
    std::array<double, 6> lambda1{}, H{}, rho_0{}, rho_inf{}, l{}, mu{}, K_s{}, K_eps{}, K_kap{}, Lambda{}, m_ratio{};
    double sigma_w = 0.0, phi = 1.0, clamp_margin = 0.0;
    std::vector<double> centres; // (m, 6) row-major
    std::vector<double> widths;  // (m,)
    // Gamma(t) (eqs. 23/25)
    bool constant = false, capped = false;
    double k_const = 1.0, k_tau = 1.0, T = 1.0, Gamma_max = INFINITY;
  };

  /// Where each variable starts in a row: the inputs in the declaration's order (eta, pred_eta, eta_dot,
  /// pred_eta_dot, eta_ddot, pred_eta_ddot, link_up, valid, pred_valid), the outputs in
  /// controllers.kernel's order (tau, delta, s, zeta, lower, upper, eps, tau_hat, breach, w_hat_norm,
  /// held, gamma, G).
  enum In { ETA, PRED_ETA, ETA_DOT, PRED_ETA_DOT, ETA_DDOT, PRED_ETA_DDOT, LINK_UP, VALID, PRED_VALID, N_IN };
  enum class Out { TAU, DELTA, S, ZETA, LOWER, UPPER, EPS, TAU_HAT, BREACH, W_HAT_NORM, HELD, GAMMA, G };
  constexpr std::size_t N_OUT = 13;

  class ControllerBatch
  {
  public:
    /// n UAVs of one law: offsets (n, 6) row-major kappa_{i,i-1}; axes (6,) the axes the law controls
    /// (on the others it sees own and predecessor state at 0); the models of the n UAVs (at least n).
    ControllerBatch(Coefficients c, std::vector<double> offset, std::array<bool, 6> axes, double h, Models & models)
      : c_(std::move(c)), offset_(std::move(offset)), axes_(axes), h_(h), models_(&models)
    {
      n_ = (Index)(offset_.size() / 6);
      m_ = c_.widths.size();
      if ((Index)offset_.size() != 6 * n_ || c_.centres.size() != 6 * m_ || m_ == 0)
        throw std::invalid_argument("ControllerBatch: offset (n, 6), centres (m, 6), widths (m,), m >= 1");
      if (models.size() < n_)
        throw std::invalid_argument("ControllerBatch: fewer models than UAVs");
      kappa_.assign(6 * n_, 0.0), W_hat_.assign(6 * m_ * n_, 0.0), held_.assign(18 * n_, 0.0);
      kappa_set_.assign(n_, 0), held_set_.assign(n_, 0);
      own_.assign(18 * n_, 0.0), pred_.assign(18 * n_, 0.0);
      M_.assign(36 * n_, 0.0), C_.assign(6 * n_, 0.0), G_.assign(6 * n_, 0.0);
      up_.assign(n_, 0), ok_.assign(n_, 0), S_.assign(m_, 0.0);
    }

    Index size() const { return n_; }
    std::size_t rbf_count() const { return m_; }

    /// The rows it reads and writes: inputs (n, >= 39), outputs (n, >= 63), any strides; in_at and
    /// out_at the column where each variable starts (In, Out order).
    void bind(Rows inputs, Rows outputs, std::vector<Index> in_at, std::vector<Index> out_at)
    {
      rows_.bind(
        inputs, outputs, in_at, out_at, n_, {6, 6, 6, 6, 6, 6, 1, 1, 1}, {6, 6, 6, 6, 6, 6, 6, 6, 6, 1, 1, 1, 6}, 39, 63);
    }

    /// The state as at the start (nothing received, kappa unset, W_hat = 0).
    void reset()
    {
      std::fill(kappa_.begin(), kappa_.end(), 0.0), std::fill(W_hat_.begin(), W_hat_.end(), 0.0);
      std::fill(held_.begin(), held_.end(), 0.0);
      std::fill(kappa_set_.begin(), kappa_set_.end(), 0), std::fill(held_set_.begin(), held_set_.end(), 0);
    }

    /// One macro step of every UAV at time t (the command held over [t, t + h)); with advance the law's
    /// state (kappa, W_hat, the held sample) moves on by explicit Euler, else it is evaluated only (an
    /// initialization pass). Returns the first UAV whose command is not finite, -1 if none.
    std::int64_t step(double t, bool advance)
    {
      if (!rows_.bound)
        throw std::logic_error("ControllerBatch.step before bind");
      return step_core(t, advance);
    }

    /// step without the check (what the C entry calls: bound by construction of its caller).
    std::int64_t step_core(double t, bool advance)
    {
      read_inputs();
      models_->terms_core(n_, own_.data(), 18, 6, 1, M_.data(), 36, 6, 1, C_.data(), 6, 1, G_.data(), 6, 1);
      const double Gamma = law::gamma(t, c_.constant, c_.capped, c_.k_const, c_.k_tau, c_.T, c_.Gamma_max);
      return law_step(t, Gamma, advance);
    }

    // the law's state, read by the tests: kappa (n, 6), W_hat (n, m, 6), held (n, 3, 6) row-major; flags (n,)
    const std::vector<double> & kappa() const { return kappa_; }
    const std::vector<double> & W_hat() const { return W_hat_; }
    const std::vector<double> & held() const { return held_; }
    const std::vector<char> & kappa_set() const { return kappa_set_; }
    const std::vector<char> & held_set() const { return held_set_; }

  private:
    /// own and predecessor (eta, eta', eta'') from the rows, 0 on the axes the law does not control;
    /// the flags link_up > 0.5, valid > 0.5 and pred_valid > 0.5.
    void read_inputs()
    {
      static constexpr In OWN[3] = {ETA, ETA_DOT, ETA_DDOT}, PRED[3] = {PRED_ETA, PRED_ETA_DOT, PRED_ETA_DDOT};
      for (Index i = 0; i < n_; ++i)
      {
        for (int q = 0; q < 3; ++q)
          for (int k = 0; k < 6; ++k)
          {
            own_[18 * i + 6 * q + k] = axes_[k] ? rows_.input(i, OWN[q], k) : 0.0;
            pred_[18 * i + 6 * q + k] = axes_[k] ? rows_.input(i, PRED[q], k) : 0.0;
          }
        up_[i] = rows_.input(i, LINK_UP) > 0.5;
        ok_[i] = rows_.input(i, VALID) > 0.5 && rows_.input(i, PRED_VALID) > 0.5;
      }
    }

    double & out(Index i, Out o, int k = 0) { return rows_.output(i, static_cast<std::size_t>(o), k); }

    /// The law for every UAV (docs/control-law.md §§2-7) from own_, pred_, up_, ok_ and the terms.
    std::int64_t law_step(double t, double Gamma, bool advance)
    {
      using namespace law;
      const Coefficients & c = c_;
      // the funnel at t (eqs. 6, 7) is every UAV's
      double rho_t[6], rho_dot[6], lower[6], upper[6];
      for (int k = 0; k < 6; ++k)
      {
        law::rho(t, c.rho_0[k], c.rho_inf[k], c.l[k], rho_t[k], rho_dot[k]);
        bounds(rho_t[k], c.lambda1[k], c.H[k], lower[k], upper[k]);
      }
      std::int64_t bad = -1;
      double hs[18], delta[6], delta_dot[6], eps[6], nu[6], Lk[6], a_ref[6], tau[6], tau_hat_[6], kappa[6];
      double M_nu[6], Z_hat[6], r[6], eps_dot[6], Minv_r[6], chol[36];
      double * S = S_.data();
      for (Index i = 0; i < n_; ++i)
      {
        const double * own = &own_[18 * i];
        const double * M = &M_[36 * i];
        const double * C = &C_[6 * i];
        const double * G = &G_[6 * i];
        // the predecessor sample: fresh when the link is up (or nothing was received yet), else held
        const bool fresh = up_[i] || !held_set_[i];
        for (int j = 0; j < 18; ++j)
          hs[j] = fresh ? pred_[18 * i + j] : held_[18 * i + j];
        for (int k = 0; k < 6; ++k)
        {
          // platoon errors (eqs. 5-9)
          delta[k] = spacing_error_axis(k, own[k], hs[k], offset_[6 * i + k]);
          delta_dot[k] = rate_error(own[6 + k], hs[6 + k]);
          // prescribed performance (eq. 10)
          const double s = normalized_error(delta[k], rho_t[k], c.lambda1[k]);
          bool breach;
          double zeta_;
          if (c.ppc)
          {
            const double s_c = clamp(s, c.H[k], c.clamp_margin, breach);
            const double s_dot = normalized_error_rate(delta[k], delta_dot[k], rho_t[k], rho_dot[k], c.lambda1[k]);
            zeta_ = zeta(s_c, c.H[k]);
            Lk[k] = L(s_c, s_dot, c.H[k]);
          }
          else // the linear map of ref. [20]: zeta = delta, L = delta'
          {
            clamp(s, c.H[k], 0.0, breach);
            zeta_ = delta[k];
            Lk[k] = delta_dot[k];
          }
          // lumped error (eq. 11)
          if (c.relative)
            eps[k] = lumped_error(delta_dot[k], c.mu[k], zeta_), a_ref[k] = hs[12 + k];
          else
            eps[k] = lumped_error(own[6 + k], c.mu[k], zeta_), a_ref[k] = 0.0;
          nu[k] = feed_forward(c.mu[k], Lk[k], a_ref[k]);
          out(i, Out::DELTA, k) = delta[k], out(i, Out::S, k) = s, out(i, Out::ZETA, k) = zeta_;
          out(i, Out::UPPER, k) = upper[k], out(i, Out::LOWER, k) = lower[k], out(i, Out::EPS, k) = eps[k];
          out(i, Out::BREACH, k) = breach ? 1.0 : 0.0;
        }
        matvec(M, nu, M_nu);
        // RBF estimate of the drag (eqs. 13-16)
        activations(own + 6, c.centres.data(), c.widths.data(), m_, S);
        double * W = &W_hat_[6 * m_ * i];
        estimate(W, S, m_, Z_hat);
        for (int k = 0; k < 6; ++k)
        {
          if (c.observer)
          {
            kappa[k] = kappa_set_[i] ? kappa_[6 * i + k] : kappa_initial(c.K_kap[k], eps[k]);
            tau_hat_[k] = law::tau_hat(kappa[k], c.K_kap[k], eps[k]);                                 // eq. 19
            tau[k] = tau_observer(Gamma, c.K_eps[k], eps[k], M_nu[k], C[k], Z_hat[k], tau_hat_[k], G[k]); // 23/25
          }
          else
          {
            tau_hat_[k] = 0.0;
            tau[k] = tau_sliding(Gamma, c.K_eps[k], eps[k], M_nu[k], C[k], Z_hat[k], G[k], c.K_s[k], c.phi);
          }
          // inputs not from their sources (a master that exchanged nothing yet): the nominal gravity
          // term, and the state kept, so that no made-up error reaches the funnel, observer or weights
          const double command = ok_[i] ? tau[k] : G[k];
          out(i, Out::TAU, k) = command, out(i, Out::TAU_HAT, k) = tau_hat_[k], out(i, Out::G, k) = G[k];
          if (bad < 0 && !std::isfinite(command))
            bad = i;
        }
        out(i, Out::W_HAT_NORM) = frobenius(W, m_);
        out(i, Out::HELD) = up_[i] ? 0.0 : 1.0;
        out(i, Out::GAMMA) = Gamma;
        if (advance && ok_[i])
          advance_state(i, own, M, C, G, eps, Lk, a_ref, tau, tau_hat_, kappa, M_nu, Z_hat, hs, r, eps_dot, Minv_r, chol);
      }
      return bad;
    }

    /// The state's explicit Euler step: W_hat (eqs. 24/26), kappa (eqs. 19/22), the held sample.
    void advance_state(
      Index i, const double * own, const double * M, const double * C, const double * G, const double * eps,
      const double * Lk, const double * a_ref, const double * tau, const double * tau_hat_, const double * kappa,
      const double * M_nu, const double * Z_hat, const double * hs, double * r, double * eps_dot, double * Minv_r,
      double * chol)
    {
      using namespace law;
      const Coefficients & c = c_;
      const double h = h_;
      const double * S = S_.data();
      double * W = &W_hat_[6 * m_ * i];
      if (c.standard)
      {
        for (std::size_t j = 0; j < m_; ++j)
          for (int k = 0; k < 6; ++k)
            W[6 * j + k] = W[6 * j + k] + h * W_hat_dot_standard(S[j], eps[k], W[6 * j + k], c.Lambda[k], c.sigma_w);
      }
      else
      {
        for (int k = 0; k < 6; ++k)
          eps_dot[k] = lumped_error_rate(own[12 + k], a_ref[k], c.mu[k], Lk[k]);
        matvec(M, eps_dot, r); // r = eps + M eps'
        for (int k = 0; k < 6; ++k)
          r[k] = eps[k] + r[k];
        for (std::size_t j = 0; j < m_; ++j)
          for (int k = 0; k < 6; ++k)
            W[6 * j + k] = W[6 * j + k] + h * W_hat_dot_paper(S[j], r[k], c.Lambda[k]);
      }
      if (c.observer)
      {
        for (int k = 0; k < 6; ++k)
          r[k] = residual(tau[k], C[k], Z_hat[k], G[k], tau_hat_[k], M_nu[k]);
        if (all_finite(r, 6) && all_finite(M, 36))
          spd_solve(M, r, chol, Minv_r);
        else
          for (int k = 0; k < 6; ++k)
            Minv_r[k] = NAN;
        for (int k = 0; k < 6; ++k)
          kappa_[6 * i + k] = kappa[k] + h * kappa_rate(c.m_ratio[k] * eps[k], c.K_kap[k], Minv_r[k]);
        kappa_set_[i] = 1;
      }
      std::copy(hs, hs + 18, &held_[18 * i]);
      held_set_[i] = 1;
    }

    Coefficients c_;
    std::vector<double> offset_;
    std::array<bool, 6> axes_;
    double h_;
    Models * models_;
    Index n_ = 0;
    std::size_t m_ = 0;
    // the law's state: kappa (n, 6), W_hat (n, m, 6), the held sample (n, 3, 6) and whether each is set
    std::vector<double> kappa_, W_hat_, held_;
    std::vector<char> kappa_set_, held_set_;
    // each step's scratch: own and predecessor (n, 3, 6), the terms, the flags, the activations
    std::vector<double> own_, pred_, M_, C_, G_, S_;
    std::vector<char> up_, ok_;
    BoundRows<N_IN, N_OUT> rows_;
  };
} // namespace cosim
