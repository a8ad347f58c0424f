// The paper's control law, each equation once (docs/control-law.md §§2-7, paper eqs. 5-26): pure
// functions of numbers, element-wise per axis where the paper's matrices are diagonal. The batch step
// (controller_batch.hpp) composes them for every UAV of a batch; tests/oracle/law.py is the plain
// numpy transcription the tests hold them to.
//
// Each sum runs in a fixed order (from the first term on), so a UAV stepped alone and in a batch give
// the same bits; the build turns off fused multiply-add (setup.py: -ffp-contract=off).
#pragma once

#include <cmath>
#include <cstddef>

namespace cosim::law
{
  constexpr double PI = 3.141592653589793;

  // ---- platoon errors (§2, eqs. 5-9) ------------------------------------------------------------

  /// numpy's float remainder (np.mod): the sign of the divisor.
  inline double np_mod(double a, double b)
  {
    double m = std::fmod(a, b);
    if (m != 0.0)
    {
      if ((b < 0.0) != (m < 0.0))
        m += b;
    }
    else
      m = std::copysign(0.0, b);
    return m;
  }

  /// An angle wrapped to (-pi, pi].
  inline double wrap_angle(double a) { return PI - np_mod(PI - a, 2.0 * PI); }

  /// delta_k = eta_k - eta_pred_k - kappa_k (eq. 5), axis k; the angles (k >= 3) wrapped.
  inline double spacing_error_axis(int k, double eta, double eta_pred, double offset)
  {
    const double d = eta - eta_pred - offset;
    return k >= 3 ? wrap_angle(d) : d;
  }

  /// delta' = eta' - eta_pred' (and delta'' from the accelerations).
  inline double rate_error(double eta_dot, double eta_pred_dot) { return eta_dot - eta_pred_dot; }

  // ---- prescribed performance (§3, eqs. 6, 7, 10) -----------------------------------------------

  /// rho(t) = (rho_0 - rho_inf) exp(-l t) + rho_inf and rho'(t) (eq. 6).
  inline void rho(double t, double rho_0, double rho_inf, double l, double & rho_t, double & rho_dot)
  {
    const double decay = (rho_0 - rho_inf) * std::exp(-l * t);
    rho_t = decay + rho_inf;
    rho_dot = -l * decay;
  }

  /// The funnel zeta enforces (eq. 7): lower = -H lambda1 rho, upper = lambda1 rho.
  inline void bounds(double rho_t, double lambda1, double H, double & lower, double & upper)
  {
    upper = lambda1 * rho_t;
    lower = -H * upper;
  }

  /// s = delta / (lambda1 rho) (eq. 10).
  inline double normalized_error(double delta, double rho_t, double lambda1) { return delta / (lambda1 * rho_t); }

  /// s' = (delta' rho - delta rho') / (lambda1 rho^2).
  inline double normalized_error_rate(double delta, double delta_dot, double rho_t, double rho_dot, double lambda1)
  {
    return (delta_dot * rho_t - delta * rho_dot) / (lambda1 * rho_t * rho_t);
  }

  /// s clamped into [-H + e, 1 - e] so that zeta stays finite; breach where s had left (-H + e, 1 - e)
  /// or is NaN (fmin and fmax drop a NaN: it maps to the upper bound, flagged). e = 0: the linear map's test.
  inline double clamp(double s, double H, double e, bool & breach)
  {
    const double lo = -H + e, hi = 1.0 - e;
    breach = !((s > lo) && (s < hi));
    return std::fmax(std::fmin(s, hi), lo);
  }

  /// zeta = ln((H + s) / (H (1 - s))) (eq. 10), finite on -H < s < 1.
  inline double zeta(double s, double H) { return std::log((H + s) / (H * (1.0 - s))); }

  /// dzeta/ds = (1 + H) / ((H + s)(1 - s)).
  inline double dzeta_ds(double s, double H) { return (1.0 + H) / ((H + s) * (1.0 - s)); }

  /// L = zeta' = dzeta/ds s'.
  inline double L(double s, double s_dot, double H) { return dzeta_ds(s, H) * s_dot; }

  // ---- lumped error (§4, eq. 11) ------------------------------------------------------------------

  /// eps = v + mu zeta (eq. 11): v = delta' (relative) or eta' (absolute, as printed).
  inline double lumped_error(double v, double mu, double zeta_) { return v + mu * zeta_; }

  /// nu = mu L - a_ref, with eps' = eta'' + nu: the law cancels M nu.
  inline double feed_forward(double mu, double L_, double a_ref) { return mu * L_ - a_ref; }

  /// eps' = eta'' - a_ref + mu L (what the printed adaptive law, eq. 24, needs).
  inline double lumped_error_rate(double eta_ddot, double a_ref, double mu, double L_)
  {
    return eta_ddot - a_ref + mu * L_;
  }

  // ---- RBF network (§5, eqs. 13-16) ---------------------------------------------------------------

  /// S_j(X) = exp(-||X - c_j||^2 / (2 b_j^2)) (eq. 13) for X (6,), centres (m, 6) row-major, widths (m,).
  inline void activations(const double * X, const double * centres, const double * widths, std::size_t m, double * S)
  {
    for (std::size_t j = 0; j < m; ++j)
    {
      const double * c = centres + 6 * j;
      double d = X[0] - c[0];
      double acc = d * d;
      for (int k = 1; k < 6; ++k)
      {
        d = X[k] - c[k];
        acc = acc + d * d;
      }
      S[j] = std::exp(-acc / (2.0 * widths[j] * widths[j]));
    }
  }

  /// Z_hat = W_hat^T S (eq. 16): W_hat (m, 6) row-major, S (m,), Z_hat (6,).
  inline void estimate(const double * W_hat, const double * S, std::size_t m, double * Z_hat)
  {
    for (int k = 0; k < 6; ++k)
    {
      double acc = 0.0;
      for (std::size_t j = 0; j < m; ++j)
        acc += W_hat[6 * j + k] * S[j];
      Z_hat[k] = acc;
    }
  }

  /// ||W_hat||_F, summed row by row.
  inline double frobenius(const double * W_hat, std::size_t m)
  {
    double acc = 0.0;
    for (std::size_t j = 0; j < 6 * m; ++j)
      acc += W_hat[j] * W_hat[j];
    return std::sqrt(acc);
  }

  // ---- disturbance observer (§6, eqs. 19-22) ------------------------------------------------------

  /// kappa(0) = K_kap eps(0), so that tau_hat(0) = 0.
  inline double kappa_initial(double K_kap, double eps0) { return K_kap * eps0; }

  /// tau_hat = kappa - K_kap eps (eq. 19).
  inline double tau_hat(double kappa, double K_kap, double eps) { return kappa - K_kap * eps; }

  /// r = tau - C eta' - W_hat^T S - G - tau_hat + M nu, what kappa' applies M^-1 to (eqs. 19/22).
  inline double residual(double tau, double C_eta_dot, double Z_hat, double G, double tau_hat_, double M_nu)
  {
    return tau - C_eta_dot - Z_hat - G - tau_hat_ + M_nu;
  }

  /// kappa' = -m_ratio eps + K_kap M^-1 r (eqs. 19/22), from M^-1 r.
  inline double kappa_rate(double kappa_eps, double K_kap, double Minv_r) { return -kappa_eps + K_kap * Minv_r; }

  // ---- the command (§§6-7, eqs. 23/25) ------------------------------------------------------------

  /// Gamma(t): k_const (eq. 23), or min(k_tau / (T - t), Gamma_max) for t < T and k_tau after (eq. 25);
  /// with a rate cap never above Gamma_max, after T too.
  inline double gamma(double t, bool constant, bool capped, double k_const, double k_tau, double T, double Gamma_max)
  {
    auto min = [](double a, double b) { return b < a ? b : a; }; // Python's min(a, b)
    if (constant)
      return capped ? min(k_const, Gamma_max) : k_const;
    if (t >= T)
      return capped ? min(k_tau, Gamma_max) : k_tau;
    return min(k_tau / (T - t), Gamma_max);
  }

  /// tau = -Gamma K_eps eps - M nu + C eta' + W_hat^T S + tau_hat + G (eqs. 23/25).
  inline double tau_observer(
    double Gamma, double K_eps, double eps, double M_nu, double C_eta_dot, double Z_hat, double tau_hat_, double G)
  {
    return -Gamma * K_eps * eps - M_nu + C_eta_dot + Z_hat + tau_hat_ + G;
  }

  /// The baseline (no observer): ... + G - K_s sat(eps / phi), a boundary-layer sliding term.
  inline double tau_sliding(
    double Gamma, double K_eps, double eps, double M_nu, double C_eta_dot, double Z_hat, double G, double K_s,
    double phi)
  {
    const double x = eps / phi;
    const double lo = x < -1.0 ? -1.0 : x; // np.maximum(x, -1): NaN stays NaN
    const double sat = lo > 1.0 ? 1.0 : lo;
    return -Gamma * K_eps * eps - M_nu + C_eta_dot + Z_hat + G - K_s * sat;
  }

  // ---- adaptive law (§7, eqs. 24/26) --------------------------------------------------------------

  /// W_hat' = -Lambda (S eps + sigma_w W_hat), entry (j, k): sigma-modification keeps W_hat bounded.
  inline double W_hat_dot_standard(double S, double eps, double W_hat, double Lambda, double sigma_w)
  {
    return -Lambda * (S * eps + sigma_w * W_hat);
  }

  /// W_hat' = -Lambda S r with r = eps + M eps' (the printed eq. 24, signs restored), entry (j, k).
  inline double W_hat_dot_paper(double S, double r, double Lambda) { return -Lambda * (S * r); }

  // ---- small linear algebra in a fixed order ------------------------------------------------------

  /// y = A x for A (6, 6) row-major, each row summed from the first column on.
  inline void matvec(const double * A, const double * x, double * y)
  {
    for (int k = 0; k < 6; ++k)
    {
      double acc = 0.0;
      for (int j = 0; j < 6; ++j)
        acc += A[6 * k + j] * x[j];
      y[k] = acc;
    }
  }

  /// x = A^-1 b for a symmetric positive-definite A (6, 6) row-major (a mass matrix): Cholesky from A's
  /// lower triangle, then the two triangular solves; NaN where a pivot is not positive. L (6, 6) scratch.
  inline void spd_solve(const double * A, const double * b, double * L, double * x)
  {
    const int r = 6;
    for (int j = 0; j < r; ++j)
    {
      double d = A[r * j + j];
      for (int k = 0; k < j; ++k)
        d -= L[r * j + k] * L[r * j + k];
      if (!(d > 0.0))
      {
        for (int i = 0; i < r; ++i)
          x[i] = NAN;
        return;
      }
      d = std::sqrt(d);
      L[r * j + j] = d;
      for (int i = j + 1; i < r; ++i)
      {
        double v = A[r * i + j];
        for (int k = 0; k < j; ++k)
          v -= L[r * i + k] * L[r * j + k];
        L[r * i + j] = v / d;
      }
    }
    for (int i = 0; i < r; ++i)
    {
      double v = b[i];
      for (int k = 0; k < i; ++k)
        v -= L[r * i + k] * x[k];
      x[i] = v / L[r * i + i];
    }
    for (int i = r - 1; i >= 0; --i)
    {
      double v = x[i];
      for (int k = i + 1; k < r; ++k)
        v -= L[r * k + i] * x[k];
      x[i] = v / L[r * i + i];
    }
  }

  inline bool all_finite(const double * a, std::size_t n)
  {
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(a[i]))
        return false;
    return true;
  }
} // namespace cosim::law
