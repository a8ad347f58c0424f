// The attitude loop of the cascade for under-actuated multirotors (docs/control-law.md §9): Lee, Leok
// and McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)", CDC 2010, eqs. 11-16.
//
// The law's translational command F_d = tau[0:3] (a world-frame force, gravity included) gives the
// desired thrust axis b3_d (its tilt limited); R_d keeps the current heading (yaw is the law's
// channel); roll and pitch torques m = -J (omega_n^2 e_R + 2 damping omega_n e_Omega) + Omega x J Omega;
// the collective thrust f = F_d . R e3; the body yaw torque m_z = tau[5] / J_b[5, 5]. The body wrench
// w = [0, 0, f, m_x, m_y, m_z] (at the root link origin) goes to the plant as the generalized force
// J_b^T w. AttitudeBatch steps a batch of such loops on the exchange rows.
//
// tests/oracle/cascade.py (numpy) is what tests/test_cascade_core.py holds these to.
#pragma once

#include "rows.hpp"

#include <Eigen/Dense>

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace cosim::cascade
{
  using Mat3 = Eigen::Matrix3d;
  using Vec3 = Eigen::Vector3d;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  /// World-from-body rotation Rz(psi) Ry(theta) Rx(phi): URDF's roll-pitch-yaw convention.
  inline Mat3 rpy_matrix(double phi, double theta, double psi)
  {
    const double cf = std::cos(phi), sf = std::sin(phi), ct = std::cos(theta), st = std::sin(theta);
    const double cp = std::cos(psi), sp = std::sin(psi);
    Mat3 R;
    R << cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf, //
      sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,    //
      -st, ct * sf, ct * cf;
    return R;
  }

  /// ZYX Euler angles (phi, theta, psi) of R, the inverse of rpy_matrix.
  inline Vec3 euler_zyx(const Mat3 & R)
  {
    return Vec3(
      std::atan2(R(2, 1), R(2, 2)), -std::asin(std::min(1.0, std::max(-1.0, R(2, 0)))), std::atan2(R(1, 0), R(0, 0)));
  }

  /// The body Jacobian J_b (6, 6) of eta: [v_body; omega_body] = J_b eta' at the root link origin, what
  /// Pinocchio's LOCAL joint Jacobian of the Translation + SphericalZYX model is (the translation's
  /// velocity in the body frame, R^T; the SphericalZYX joint's motion subspace, in eta's angle order).
  inline Mat6 body_jacobian(const double * eta)
  {
    const double cf = std::cos(eta[3]), sf = std::sin(eta[3]), ct = std::cos(eta[4]), st = std::sin(eta[4]);
    Mat6 J = Mat6::Zero();
    J.topLeftCorner<3, 3>() = rpy_matrix(eta[3], eta[4], eta[5]).transpose();
    J.bottomRightCorner<3, 3>() << 1.0, 0.0, -st, //
      0.0, cf, ct * sf,                          //
      0.0, -sf, ct * cf;
    return J;
  }

  inline Vec3 vee(const Mat3 & S) { return Vec3(S(2, 1), S(0, 2), S(1, 0)); }

  /// The desired thrust axis b3_d of the world force F_d, its tilt from the vertical limited to
  /// max_tilt; limited: the limit acted (a force pointing down, or too far sideways, or none).
  inline Vec3 thrust_axis(const Vec3 & F_d, double max_tilt, bool & limited)
  {
    const double n = F_d.norm();
    limited = true;
    if (n < 1e-12)
      return Vec3::UnitZ();
    const Vec3 b3 = F_d / n;
    if (std::acos(std::min(1.0, std::max(-1.0, b3[2]))) <= max_tilt)
    {
      limited = false;
      return b3;
    }
    const double horiz = std::hypot(b3[0], b3[1]);
    const double d0 = horiz > 1e-12 ? b3[0] / horiz : 1.0, d1 = horiz > 1e-12 ? b3[1] / horiz : 0.0;
    return Vec3(std::sin(max_tilt) * d0, std::sin(max_tilt) * d1, std::cos(max_tilt));
  }

  /// R_d with thrust axis b3_d that keeps the current heading: b1_d = (R's y axis) x b3_d, so R_d = R
  /// whenever b3_d is R's thrust axis, and R_d differs from R by a rotation normal to the thrust axis.
  inline Mat3 desired_attitude(const Vec3 & b3_d, const Mat3 & R)
  {
    Vec3 b1 = R.col(1).cross(b3_d);
    double n = b1.norm();
    if (n < 1e-9) // b3_d along the body y axis (a 90 degree tilt): the body x axis instead
    {
      b1 = R.col(0) - R.col(0).dot(b3_d) * b3_d;
      n = b1.norm();
    }
    b1 /= n;
    Mat3 R_d;
    R_d.col(0) = b1, R_d.col(1) = b3_d.cross(b1), R_d.col(2) = b3_d;
    return R_d;
  }

  /// Lee et al.'s e_R = vee(R_d^T R - R^T R_d) / 2 (eq. 11), e_Omega = Omega - R^T R_d Omega_d (eq. 12),
  /// and the attitude error function Psi = tr(I - R_d^T R) / 2 (0 aligned, 2 upside down).
  inline void attitude_errors(
    const Mat3 & R, const Mat3 & R_d, const Vec3 & Omega, const Vec3 & Omega_d, Vec3 & e_R, Vec3 & e_Omega,
    double & Psi)
  {
    e_R = 0.5 * vee(R_d.transpose() * R - R.transpose() * R_d);
    e_Omega = Omega - R.transpose() * R_d * Omega_d;
    Psi = 0.5 * (Mat3::Identity() - R_d.transpose() * R).trace();
  }

  /// m = -J (omega_n^2 e_R + 2 damping omega_n e_Omega) + Omega x J Omega (Lee et al. eq. 16 with
  /// k_R = omega_n^2 J, k_Omega = 2 damping omega_n J; the feed-forward of Omega_d' left out).
  inline Vec3 body_torque(
    const Mat3 & J, const Vec3 & e_R, const Vec3 & e_Omega, const Vec3 & Omega, double omega_n, double damping)
  {
    return -J * (omega_n * omega_n * e_R + 2.0 * damping * omega_n * e_Omega) + Omega.cross(J * Omega);
  }

  /// The loop's gains and the inertia J (3, 3) about the root link origin in the body frame.
  struct Gains
  {
    Mat3 J = Mat3::Identity();
    double omega_n = 40.0, damping = 1.0, max_tilt = 0.6, h = 0.001;
  };

  /// One step of the loop: the generalized force tau = J_b^T w, the body wrench w, R_d, Psi, limited.
  struct Command
  {
    Vec6 tau, wrench;
    Mat3 R_d;
    double Psi = 0.0;
    bool tilt_limited = false;
  };

  /// The cascade's command from the law's tau_law (6,) at eta (6,), eta' (6,); R_d_prev: the desired
  /// attitude one step h earlier, for Omega_d = vee(R_d_prev^T R_d - R_d^T R_d_prev) / (2 h) (none:
  /// Omega_d = 0).
  inline Command command(const double * tau_law, const double * eta, const double * eta_dot, const Gains & g, const Mat3 * R_d_prev)
  {
    const Mat6 J_b = body_jacobian(eta);
    const Vec6 Omega6 = J_b * Eigen::Map<const Vec6>(eta_dot);
    const Vec3 Omega = Omega6.tail<3>(); // the body rate
    const Mat3 R = rpy_matrix(eta[3], eta[4], eta[5]);
    const Vec3 F_d(tau_law[0], tau_law[1], tau_law[2]);
    Command c;
    const Vec3 b3_d = thrust_axis(F_d, g.max_tilt, c.tilt_limited);
    c.R_d = desired_attitude(b3_d, R);
    const Vec3 Omega_d = R_d_prev ? Vec3(vee(R_d_prev->transpose() * c.R_d - c.R_d.transpose() * *R_d_prev) / (2.0 * g.h))
                                  : Vec3::Zero();
    Vec3 e_R, e_Omega;
    attitude_errors(R, c.R_d, Omega, Omega_d, e_R, e_Omega, c.Psi);
    const Vec3 m = body_torque(g.J, e_R, e_Omega, Omega, g.omega_n, g.damping);
    // the body yaw torque whose generalized yaw force is the law's, J_b[5, 5] m_z = tau_law[5]; the
    // projections of the roll and pitch torques on psi are left to the law's observer: cancelling them
    // would ask a multirotor's weak yaw torque (its rotors' drag) for as much as roll and pitch get
    c.wrench << 0.0, 0.0, F_d.dot(R.col(2)), m[0], m[1], tau_law[5] / J_b(5, 5);
    c.tau = J_b.transpose() * c.wrench;
    return c;
  }

  enum class AttIn { TAU_CMD, ETA, ETA_DOT };
  constexpr std::size_t N_ATT_IN = 3;
  enum class AttOut { TAU, WRENCH, ATTITUDE_D, ATTITUDE_ERROR, TILT_LIMITED };
  constexpr std::size_t N_ATT_OUT = 5;

  /// n attitude loops of one airframe and gains on the exchange rows: reads tau_cmd, eta, eta_dot;
  /// writes tau, wrench, attitude_d (R_d as ZYX angles), attitude_error (Psi), tilt_limited.
  class AttitudeBatch
  {
  public:
    AttitudeBatch(Index n, Gains gains) : n_(n), g_(gains), R_d_prev_(n), has_prev_(n, false)
    {
      if (n < 1 || !(gains.h > 0.0))
        throw std::invalid_argument("AttitudeBatch: n >= 1 loops, h > 0");
    }

    Index size() const { return n_; }

    void bind(Rows inputs, Rows outputs, std::vector<Index> in_at, std::vector<Index> out_at)
    {
      rows_.bind(inputs, outputs, in_at, out_at, n_, {6, 6, 6}, {6, 6, 3, 1, 1});
    }

    /// Forget R_d of the step before (a run's start).
    void reset() { std::fill(has_prev_.begin(), has_prev_.end(), false); }

    /// Every loop's command from its rows; advance: keep R_d for the next step's Omega_d (a step, not
    /// the initialization's evaluations).
    void evaluate(bool advance)
    {
      if (!rows_.bound)
        throw std::logic_error("AttitudeBatch: bind its rows first");
      step_core(advance);
    }

    /// evaluate without the check of bind (what the C entry calls: bound by its caller). -1.
    std::int64_t step_core(bool advance)
    {
      for (Index j = 0; j < n_; ++j)
      {
        double tau_cmd[6], eta[6], eta_dot[6];
        for (int r = 0; r < 6; ++r)
          tau_cmd[r] = in(j, AttIn::TAU_CMD, r), eta[r] = in(j, AttIn::ETA, r), eta_dot[r] = in(j, AttIn::ETA_DOT, r);
        const Command c = command(tau_cmd, eta, eta_dot, g_, has_prev_[j] ? &R_d_prev_[j] : nullptr);
        if (advance)
          R_d_prev_[j] = c.R_d, has_prev_[j] = true;
        const Vec3 angles = euler_zyx(c.R_d);
        for (int r = 0; r < 6; ++r)
          out(j, AttOut::TAU, r) = c.tau[r], out(j, AttOut::WRENCH, r) = c.wrench[r];
        for (int r = 0; r < 3; ++r)
          out(j, AttOut::ATTITUDE_D, r) = angles[r];
        out(j, AttOut::ATTITUDE_ERROR) = c.Psi;
        out(j, AttOut::TILT_LIMITED) = c.tilt_limited ? 1.0 : 0.0;
      }
      return -1;
    }

  private:
    double & in(Index j, AttIn v, int r) { return rows_.input(j, static_cast<std::size_t>(v), r); }
    double & out(Index j, AttOut v, int r = 0) { return rows_.output(j, static_cast<std::size_t>(v), r); }

    Index n_;
    Gains g_;
    std::vector<Mat3> R_d_prev_;
    std::vector<bool> has_prev_;
    BoundRows<N_ATT_IN, N_ATT_OUT> rows_;
  };
} // namespace cosim::cascade
