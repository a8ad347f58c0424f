// The Pinocchio models of a batch of vehicles and the work over them: the plants' RK4 with ABA and the
// law's M, C eta', G (module.cpp binds them; controller_batch.hpp uses the terms). Every operation
// mirrors the Python path it replaces, in the same order, so the results are the same bits
// (tests/test_compiled_step.py):
//   - the model: Translation + SphericalZYX (cosim/vehicle/dynamics.py, joints="spherical"), one
//     body, identity placements, over the two-joint collection of two_joints.hpp;
//   - the plant: PlantBatch.step (cosim/vehicle/plant.py): _forces, _half, _combine and ABA in the
//     WORLD convention, the one pin.abaInParallel implements;
//   - the law's terms: VehicleDynamics.terms: crba, nonLinearEffects, computeGeneralizedGravity, the
//     upper triangle of M mirrored and permuted to eta order, C eta' = nle - g.
#pragma once

#include "two_joints.hpp"

#include "rows.hpp" // Index

#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

using cosim::Data;
using cosim::Index;
using cosim::Model;
using cosim::Vec6;

// eta index -> Pinocchio q index (its own inverse): [x, y, z, phi, theta, psi] <-> [x, y, z, psi, theta, phi]
static constexpr int PERM[6] = {0, 1, 2, 5, 4, 3};

namespace
{
  struct Body
  {
    Model model;
    std::unique_ptr<Data> data;
  };
} // namespace

/// The Pinocchio models of a batch of vehicles (one per row of the constructor's arrays).
class Models
{
public:
  Models() = default;

  /// One more body: mass [kg], lever (3,) the centre of mass in the body frame [m], inertia (3, 3)
  /// row-major about the com [kg m^2], gravity (3,) [m/s^2]: what VehicleDynamics reads back from its
  /// own pin.Model, so both models hold the same numbers.
  void add(double mass, const double * lever, const double * inertia, const double * gravity)
  {
    auto b = std::make_unique<Body>();
    Eigen::Matrix3d Ic;
    for (int r = 0; r < 3; ++r)
      for (int s = 0; s < 3; ++s)
        Ic(r, s) = inertia[3 * r + s];
    const pinocchio::Inertia body(mass, Eigen::Vector3d(lever[0], lever[1], lever[2]), Ic);
    auto j = b->model.addJoint(0, pinocchio::JointModelTranslation(), pinocchio::SE3::Identity(), "xyz");
    j = b->model.addJoint(j, pinocchio::JointModelSphericalZYX(), pinocchio::SE3::Identity(), "psi_theta_phi");
    b->model.appendBodyToJoint(j, body, pinocchio::SE3::Identity());
    b->model.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));
    b->data = std::make_unique<Data>(b->model);
    bodies_.push_back(std::move(b));
  }

  Index size() const { return (Index)bodies_.size(); }

  /// ABA of body i in the WORLD convention, Pinocchio order: q, v, tau (6,) -> ddq (6,).
  Vec6 aba(Index i, const Vec6 & q, const Vec6 & v, const Vec6 & tau)
  {
    Body & b = at(i);
    cosim::world_aba(b.model, *b.data, q, v, tau);
    return b.data->ddq;
  }

  /// The arithmetic of terms on raw arrays, strides in elements (what the controller batch calls).
  void terms_core(
    Index n, const double * own, Index o0, Index o1, Index o2, double * M, Index m0,
    Index m1, Index m2, double * C, Index c0, Index c1, double * G, Index g0,
    Index g1)
  {
    for (Index k = 0; k < n; ++k)
    {
      Body & b = *bodies_[k];
      Vec6 q, v;
      for (int r = 0; r < 6; ++r)
        q[r] = own[k * o0 + PERM[r] * o2], v[r] = own[k * o0 + o1 + PERM[r] * o2];
      cosim::law_terms(b.model, *b.data, q, v);
      const Data & d = *b.data;
      for (int r = 0; r < 6; ++r)
      {
        for (int c = 0; c < 6; ++c)
        {
          const int pr = PERM[r], pc = PERM[c];
          M[k * m0 + r * m1 + c * m2] = pr <= pc ? d.M(pr, pc) : d.M(pc, pr); // Pinocchio fills the upper triangle
        }
        C[k * c0 + r * c1] = d.nle[PERM[r]] - d.g[PERM[r]];
        G[k * g0 + r * g1] = d.g[PERM[r]];
      }
    }
  }

  /// The arithmetic of rk4 on raw columns (what the plant batch calls: plant_batch.hpp). base: element
  /// (row, r) at base[row * row_stride + r * col_stride].
  void rk4_core(
    Index n, const double * Q0, const double * V0, const double * T, const double * X, const double * DL,
    const double * DQ, const double * S, const double * base, Index row_stride, Index col_stride,
    double h, int substeps, double * QO, double * VO, double * AO)
  {
    Body & b = at(0);
    const double dt = h / substeps;
    const double half = 0.5 * dt, sixth = dt / 6.0;
    for (Index j = 0; j < n; ++j)
    {
      const Index o = 6 * j;
      auto accel = [&](const Vec6 & q, const Vec6 & v, int row, Vec6 & a) {
        accel_one(b, q, v, T + o, X + o, DL + o, DQ + o, S + o, base + row * row_stride, col_stride, a);
      };
      Vec6 q, v, a1, a2, a3, a4, q2, v2, q3, v3, q4, v4;
      for (int r = 0; r < 6; ++r)
        q[r] = Q0[o + r], v[r] = V0[o + r];
      for (int k = 0; k < substeps; ++k)
      {
        accel(q, v, 3 * k, a1);
        for (int r = 0; r < 6; ++r)
          q2[r] = q[r] + half * v[r], v2[r] = v[r] + half * a1[r];
        accel(q2, v2, 3 * k + 1, a2);
        for (int r = 0; r < 6; ++r)
          q3[r] = q[r] + half * v2[r], v3[r] = v[r] + half * a2[r];
        accel(q3, v3, 3 * k + 1, a3);
        for (int r = 0; r < 6; ++r)
          q4[r] = q[r] + dt * v3[r], v4[r] = v[r] + dt * a3[r];
        accel(q4, v4, 3 * k + 2, a4);
        for (int r = 0; r < 6; ++r)
        {
          const double qn = q[r] + sixth * (v[r] + 2.0 * v2[r] + 2.0 * v3[r] + v4[r]);
          const double vn = v[r] + sixth * (a1[r] + 2.0 * a2[r] + 2.0 * a3[r] + a4[r]);
          q[r] = qn, v[r] = vn;
        }
      }
      Vec6 a;
      accel(q, v, 3 * substeps, a); // update_acceleration(t + h)
      for (int r = 0; r < 6; ++r)
        QO[o + r] = q[r], VO[o + r] = v[r], AO[o + r] = a[r];
    }
  }

  /// The accelerations (6, n) of n bodies of model 0 at (Q, V) (6, n) under held T and X, drag DL, DQ
  /// and the disturbance S * base (base (6,), Pinocchio order): update_acceleration's.
  void accel_core(
    Index n, const double * Q, const double * V, const double * T, const double * X, const double * DL,
    const double * DQ, const double * S, const double * base, double * A)
  {
    Body & b = at(0);
    for (Index j = 0; j < n; ++j)
    {
      const Index o = 6 * j;
      Vec6 q, v, a;
      for (int r = 0; r < 6; ++r)
        q[r] = Q[o + r], v[r] = V[o + r];
      accel_one(b, q, v, T + o, X + o, DL + o, DQ + o, S + o, base, 1, a);
      for (int r = 0; r < 6; ++r)
        A[o + r] = a[r];
    }
  }

  /// The C++ floor of `cosim bench`: the Pinocchio work of `steps` macro steps of `n` UAVs of
  /// model 0 (per UAV-step the law's terms as Models.terms computes them, crba, nonLinearEffects and
  /// computeGeneralizedGravity, and four ABA for the plant's RK4),
  /// nothing else; wall seconds.
  double floor_seconds(int n, int steps)
  {
    const Model & model = at(0).model;
    std::vector<std::unique_ptr<Data>> data;
    std::vector<Vec6> q(n), v(n), f(n);
    for (int i = 0; i < n; ++i)
    {
      data.push_back(std::make_unique<Data>(model));
      q[i] = Vec6::Constant(0.01 * (i + 1)), v[i] = Vec6::Constant(0.02), f[i] = Vec6::Constant(1.0);
    }
    const auto t0 = std::chrono::steady_clock::now();
    double sink = 0.0;
    for (int s = 0; s < steps; ++s)
      for (int i = 0; i < n; ++i)
      {
        Data & d = *data[i];
        cosim::law_terms(model, d, q[i], v[i]);
        sink += d.nle[2];
        for (int r = 0; r < 4; ++r)
        {
          cosim::world_aba(model, d, q[i], v[i], f[i]);
          sink += d.ddq[0];
        }
        q[i][0] += 1e-12 * sink; // the next step depends on this one: nothing can be hoisted
      }
    const auto t1 = std::chrono::steady_clock::now();
    return std::chrono::duration<double>(t1 - t0).count() + 0.0 * sink;
  }

private:
  /// One body's acceleration: the forces tau - drag(v) - scale * base - extra (in the reference's order;
  /// no disturbance term at all where the scale is 0), then ABA. base: element r at base[r * stride].
  static void accel_one(
    Body & b, const Vec6 & q, const Vec6 & v, const double * T, const double * X, const double * DL,
    const double * DQ, const double * S, const double * base, Index stride, Vec6 & a)
  {
    Vec6 f;
    for (int r = 0; r < 6; ++r)
    {
      const double s = S[r], x = v[r];
      double fr = T[r] - (DL[r] * x + DQ[r] * std::abs(x) * x);
      if (s != 0.0)
        fr = fr - s * base[r * stride];
      f[r] = fr - X[r];
    }
    cosim::world_aba(b.model, *b.data, q, v, f);
    a = b.data->ddq;
  }

  Body & at(Index i)
  {
    if (i < 0 || i >= size())
      throw std::out_of_range("no model " + std::to_string(i));
    return *bodies_[i];
  }
  std::vector<std::unique_ptr<Body>> bodies_;
};
