// Rotor allocation within thrust limits (docs/architecture.md, cosim/vehicle/allocation.py): the
// thrusts f that best reproduce a body wrench w, min ||diag(W) (A f - w)|| subject to lo <= f <= hi,
// A (6, m) the allocation matrix (column j: rotor j's wrench per newton of thrust).
//
// A primal active-set method for the bounded least-squares problem (Stark and Parker's BVLS,
// "Bounded-variable least-squares: an algorithm and applications", Computational Statistics 10, 1995;
// Nocedal and Wright, Numerical Optimization, §16.5): the free rotors' thrusts solve the least-squares
// problem with the others at their bounds; a free thrust that would leave its bounds is stopped there
// and joins the bound ones; a bound thrust whose gradient points into the bounds is freed. Finite: each
// step lowers the residual or fixes one more rotor. tests/oracle/cascade.py (scipy's lsq_linear, method
// "bvls") is what tests/test_cascade_core.py holds it to.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <vector>

namespace cosim::allocation
{
  using Mat = Eigen::Matrix<double, 6, Eigen::Dynamic>;
  using Vec = Eigen::VectorXd;
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  struct Allocation
  {
    Vec thrusts;           // (m,) within [lo, hi]
    Vec6 wrench;           // the achieved body wrench A f
    double residual = 0.0; // ||A f - w||
    std::vector<bool> saturated; // rotor at a bound (within 1e-9 of its span)
    bool feasible = false;       // residual <= tol max(1, ||w||)
    bool any_saturated() const { return std::find(saturated.begin(), saturated.end(), true) != saturated.end(); }
  };

  /// The least-squares solution of B x = c of least norm (B of any rank).
  inline Vec least_squares(const Eigen::MatrixXd & B, const Vec & c)
  {
    return B.completeOrthogonalDecomposition().solve(c);
  }

  /// min ||B f - c|| over lo <= f <= hi, from a point within the bounds.
  inline Vec bounded_least_squares(const Eigen::MatrixXd & B, const Vec & c, const Vec & lo, const Vec & hi)
  {
    const Eigen::Index m = B.cols();
    enum State { FREE, LOWER, UPPER };
    std::vector<State> state(m, FREE);
    Vec f = least_squares(B, c).cwiseMax(lo).cwiseMin(hi);
    for (Eigen::Index j = 0; j < m; ++j)
      state[j] = f[j] <= lo[j] ? LOWER : f[j] >= hi[j] ? UPPER : FREE;
    const double scale = std::max(1.0, B.cwiseAbs().maxCoeff() * (c.cwiseAbs().maxCoeff() + 1.0));
    for (int iteration = 0; iteration < 20 * (int)(m + 1); ++iteration)
    {
      std::vector<Eigen::Index> free;
      for (Eigen::Index j = 0; j < m; ++j)
        if (state[j] == FREE)
          free.push_back(j);
      if (!free.empty())
      {
        // the free thrusts' least squares with the bound ones held
        Vec r = c;
        for (Eigen::Index j = 0; j < m; ++j)
          if (state[j] != FREE)
            r -= B.col(j) * f[j];
        Eigen::MatrixXd B_free(B.rows(), (Eigen::Index)free.size());
        for (std::size_t i = 0; i < free.size(); ++i)
          B_free.col(i) = B.col(free[i]);
        const Vec z = least_squares(B_free, r);
        // as far towards z as the bounds let: the first free thrust to meet its bound stops there
        double alpha = 1.0;
        Eigen::Index blocking = -1;
        bool blocking_low = false;
        for (std::size_t i = 0; i < free.size(); ++i)
        {
          const Eigen::Index j = free[i];
          const double d = z[i] - f[j];
          const double room = d < 0.0 ? lo[j] - f[j] : d > 0.0 ? hi[j] - f[j] : 0.0;
          if (d != 0.0 && room / d < alpha)
            alpha = std::max(0.0, room / d), blocking = j, blocking_low = d < 0.0;
        }
        for (std::size_t i = 0; i < free.size(); ++i)
          f[free[i]] += alpha * (z[i] - f[free[i]]);
        if (blocking >= 0)
        {
          f[blocking] = blocking_low ? lo[blocking] : hi[blocking];
          state[blocking] = blocking_low ? LOWER : UPPER;
          continue;
        }
      }
      // optimal for this set: free the bound thrust whose gradient most points into its bounds
      const Vec g = B.transpose() * (B * f - c);
      Eigen::Index release = -1;
      double worst = 1e-13 * scale;
      for (Eigen::Index j = 0; j < m; ++j)
      {
        const double pull = state[j] == LOWER ? -g[j] : state[j] == UPPER ? g[j] : 0.0;
        if (pull > worst && lo[j] < hi[j])
          worst = pull, release = j;
      }
      if (release < 0)
        break;
      state[release] = FREE;
    }
    return f.cwiseMax(lo).cwiseMin(hi);
  }

  /// A's pseudo-inverse (m, 6): A_pinv w is the least-squares solution of A f = w of least norm.
  inline Eigen::MatrixXd pseudo_inverse(const Mat & A)
  {
    return A.completeOrthogonalDecomposition().pseudoInverse();
  }

  /// The thrusts that best reproduce w within [lo, hi]; weights (6,) or null (unweighted): minimise
  /// ||diag(weights) (A f - w)|| instead (the same solution wherever w is feasible and A has full row
  /// rank on it). Where weights are given, the exact solution within the bounds needs no search
  /// (A_pinv: A's pseudo-inverse, made once for a vehicle; null: solved here).
  inline Allocation allocate(
    const Mat & A, const Vec6 & w, const Vec & lo, const Vec & hi, const Vec6 * weights, double tol = 1e-8,
    const Eigen::MatrixXd * A_pinv = nullptr)
  {
    const Eigen::Index m = A.cols();
    const double w_norm = std::max(1.0, w.norm());
    auto result = [&](const Vec & f) {
      Allocation a;
      a.thrusts = f, a.wrench = A * f, a.residual = (a.wrench - w).norm();
      a.saturated.resize(m);
      for (Eigen::Index j = 0; j < m; ++j)
      {
        const double span = hi[j] - lo[j];
        a.saturated[j] = f[j] <= lo[j] + 1e-9 * span || f[j] >= hi[j] - 1e-9 * span;
      }
      a.feasible = a.residual <= tol * w_norm;
      return a;
    };
    if (weights)
    {
      const Vec f = A_pinv ? Vec(*A_pinv * w) : least_squares(A, w);
      if ((f.array() >= lo.array()).all() && (f.array() <= hi.array()).all())
      {
        Allocation a = result(f);
        if (a.feasible)
          return a;
      }
    }
    const Vec6 W = weights ? *weights : Vec6::Ones();
    return result(bounded_least_squares(W.asDiagonal() * A, W.cwiseProduct(w), lo, hi));
  }
} // namespace cosim::allocation
