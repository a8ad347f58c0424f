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

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;
using cosim::Data;
using cosim::Model;
using cosim::Vec6;
using Arr = py::array_t<double>;

// eta index -> Pinocchio q index (its own inverse): [x, y, z, phi, theta, psi] <-> [x, y, z, psi, theta, phi]
static constexpr int PERM[6] = {0, 1, 2, 5, 4, 3};

namespace
{
  struct Body
  {
    Model model;
    std::unique_ptr<Data> data;
  };

  // A (6, n) Fortran-ordered array: column j (body j) is 6 contiguous doubles. Read from the array's
  // own fields (no buffer request: a request allocates its shape and strides, a few hundred ns for
  // each of a step's arrays).
  double * column_major(const Arr & a, py::ssize_t n, const char * name)
  {
    if (a.ndim() != 2)
      throw std::invalid_argument(std::string(name) + ": wrong number of dimensions");
    if (a.shape(0) != 6 || a.shape(1) != n)
      throw std::invalid_argument(std::string(name) + ": wrong shape");
    // (a stride along a dimension of length 1 is never used: numpy leaves it as it pleases)
    if (a.strides(0) != (py::ssize_t)sizeof(double) || (n > 1 && a.strides(1) != 6 * (py::ssize_t)sizeof(double)))
      throw std::invalid_argument(std::string(name) + ": must be a Fortran-ordered (6, n) float64 array");
    return const_cast<double *>(a.data());
  }

  // The same for an array the step writes: it must be writeable.
  double * column_major_out(Arr & a, py::ssize_t n, const char * name)
  {
    column_major(a, n, name);
    if (!a.writeable())
      throw std::invalid_argument(std::string(name) + ": is read-only");
    return a.mutable_data();
  }
} // namespace

/// The Pinocchio models of a batch of vehicles (one per row of the constructor's arrays).
class Models
{
public:
  /// mass (k,), lever (k, 3) [m], inertia (k, 3, 3) about the com [kg m^2], gravity (k, 3) [m/s^2]:
  /// what VehicleDynamics reads back from its own pin.Model, so both models hold the same numbers.
  Models(Arr mass, Arr lever, Arr inertia, Arr gravity)
  {
    auto m = mass.unchecked<1>();
    auto c = lever.unchecked<2>();
    auto I = inertia.unchecked<3>();
    auto g = gravity.unchecked<2>();
    const py::ssize_t k = m.shape(0);
    if (c.shape(0) != k || c.shape(1) != 3 || I.shape(0) != k || I.shape(1) != 3 || I.shape(2) != 3
        || g.shape(0) != k || g.shape(1) != 3)
      throw std::invalid_argument("Models: mass (k,), lever (k, 3), inertia (k, 3, 3), gravity (k, 3)");
    for (py::ssize_t i = 0; i < k; ++i)
    {
      auto b = std::make_unique<Body>();
      Eigen::Matrix3d Ic;
      for (int r = 0; r < 3; ++r)
        for (int s = 0; s < 3; ++s)
          Ic(r, s) = I(i, r, s);
      const pinocchio::Inertia body(m(i), Eigen::Vector3d(c(i, 0), c(i, 1), c(i, 2)), Ic);
      auto j = b->model.addJoint(0, pinocchio::JointModelTranslation(), pinocchio::SE3::Identity(), "xyz");
      j = b->model.addJoint(j, pinocchio::JointModelSphericalZYX(), pinocchio::SE3::Identity(), "psi_theta_phi");
      b->model.appendBodyToJoint(j, body, pinocchio::SE3::Identity());
      b->model.gravity.linear(Eigen::Vector3d(g(i, 0), g(i, 1), g(i, 2)));
      b->data = std::make_unique<Data>(b->model);
      bodies_.push_back(std::move(b));
    }
  }

  py::ssize_t size() const { return (py::ssize_t)bodies_.size(); }

  /// ABA of body i in the WORLD convention, Pinocchio order: (6,), (6,), (6,) -> (6,).
  Arr aba(py::ssize_t i, Arr q, Arr v, Arr tau)
  {
    Body & b = at(i);
    auto qq = q.unchecked<1>(), vv = v.unchecked<1>(), ff = tau.unchecked<1>();
    if (qq.shape(0) != 6 || vv.shape(0) != 6 || ff.shape(0) != 6)
      throw std::invalid_argument("aba: q, v, tau must be (6,)");
    Vec6 Q, V, F;
    for (int r = 0; r < 6; ++r)
      Q[r] = qq(r), V[r] = vv(r), F[r] = ff(r);
    cosim::world_aba(b.model, *b.data, Q, V, F);
    Arr out(6);
    auto o = out.mutable_unchecked<1>();
    for (int r = 0; r < 6; ++r)
      o(r) = b.data->ddq[r];
    return out;
  }

  /// The law's terms of body k at own[k, 0] (eta) and own[k, 1] (eta'), eta order, for every row:
  /// own (n, >=2, 6) any strides; M (n, 6, 6), C_eta_dot (n, 6), G (n, 6) written.
  void terms(Arr own, Arr M, Arr C_eta_dot, Arr G)
  {
    const py::ssize_t n = own.ndim() == 3 ? own.shape(0) : -1;
    if (n < 0 || n > size() || own.shape(1) < 2 || own.shape(2) != 6 || M.ndim() != 3 || M.shape(0) != n
        || M.shape(1) != 6 || M.shape(2) != 6 || C_eta_dot.ndim() != 2 || C_eta_dot.shape(0) != n
        || C_eta_dot.shape(1) != 6 || G.ndim() != 2 || G.shape(0) != n || G.shape(1) != 6)
      throw std::invalid_argument("terms: own (n, 3, 6), M (n, 6, 6), C_eta_dot (n, 6), G (n, 6), n <= size");
    if (!M.writeable() || !C_eta_dot.writeable() || !G.writeable())
      throw std::invalid_argument("terms: M, C_eta_dot and G must be writeable");
    const py::ssize_t d = (py::ssize_t)sizeof(double);
    for (const Arr * a : {&own, &M, &C_eta_dot, &G})
      for (py::ssize_t i = 0; i < a->ndim(); ++i)
        if (a->strides(i) % d != 0)
          throw std::invalid_argument("terms: strides must be whole float64 elements");
    terms_core(
      n, own.data(), own.strides(0) / d, own.strides(1) / d, own.strides(2) / d, M.mutable_data(), M.strides(0) / d,
      M.strides(1) / d, M.strides(2) / d, C_eta_dot.mutable_data(), C_eta_dot.strides(0) / d,
      C_eta_dot.strides(1) / d, G.mutable_data(), G.strides(0) / d, G.strides(1) / d);
  }

  /// The arithmetic of terms on raw arrays, strides in elements (what the controller batch calls).
  void terms_core(
    py::ssize_t n, const double * own, py::ssize_t o0, py::ssize_t o1, py::ssize_t o2, double * M, py::ssize_t m0,
    py::ssize_t m1, py::ssize_t m2, double * C, py::ssize_t c0, py::ssize_t c1, double * G, py::ssize_t g0,
    py::ssize_t g1)
  {
    for (py::ssize_t k = 0; k < n; ++k)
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

  /// PlantBatch.step for its n bodies, all of model 0: state and inputs (6, n) Fortran order,
  /// Pinocchio order; base (3 substeps + 1, 6): the unscaled disturbance at each RK4 stage time
  /// (tk, tk + dt/2, tk + dt for each substep k), then at t + h. Writes q_out, v_out (t + h) and
  /// a_out, the accelerations at t + h under the held inputs.
  void rk4(
    Arr q0, Arr v0, Arr tau, Arr extra, Arr D_lin, Arr D_quad, Arr scale, Arr base, double h, int substeps,
    Arr q_out, Arr v_out, Arr a_out)
  {
    const py::ssize_t n = q0.ndim() == 2 ? q0.shape(1) : -1;
    const double * Q0 = column_major(q0, n, "q");
    const double * V0 = column_major(v0, n, "v");
    const double * T = column_major(tau, n, "tau");
    const double * X = column_major(extra, n, "extra");
    const double * DL = column_major(D_lin, n, "D_lin");
    const double * DQ = column_major(D_quad, n, "D_quad");
    const double * S = column_major(scale, n, "scale");
    double * QO = column_major_out(q_out, n, "q_out");
    double * VO = column_major_out(v_out, n, "v_out");
    double * AO = column_major_out(a_out, n, "a_out");
    if (substeps < 1 || base.ndim() != 2 || base.shape(0) != 3 * substeps + 1 || base.shape(1) != 6)
      throw std::invalid_argument("rk4: base must be (3 substeps + 1, 6), substeps >= 1");
    rk4_core(
      n, Q0, V0, T, X, DL, DQ, S, base.data(), base.strides(0) / (py::ssize_t)sizeof(double),
      base.strides(1) / (py::ssize_t)sizeof(double), h, substeps, QO, VO, AO);
  }

  /// The arithmetic of rk4 on raw columns (what the plant batch calls: plant_batch.hpp). base: element
  /// (row, r) at base[row * row_stride + r * col_stride].
  void rk4_core(
    py::ssize_t n, const double * Q0, const double * V0, const double * T, const double * X, const double * DL,
    const double * DQ, const double * S, const double * base, py::ssize_t row_stride, py::ssize_t col_stride,
    double h, int substeps, double * QO, double * VO, double * AO)
  {
    Body & b = at(0);
    const double dt = h / substeps;
    const double half = 0.5 * dt, sixth = dt / 6.0;
    for (py::ssize_t j = 0; j < n; ++j)
    {
      const py::ssize_t o = 6 * j;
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
    py::ssize_t n, const double * Q, const double * V, const double * T, const double * X, const double * DL,
    const double * DQ, const double * S, const double * base, double * A)
  {
    Body & b = at(0);
    for (py::ssize_t j = 0; j < n; ++j)
    {
      const py::ssize_t o = 6 * j;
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
    py::gil_scoped_release release;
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
    const double * DQ, const double * S, const double * base, py::ssize_t stride, Vec6 & a)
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

  Body & at(py::ssize_t i)
  {
    if (i < 0 || i >= size())
      throw std::out_of_range("no model " + std::to_string(i));
    return *bodies_[i];
  }
  std::vector<std::unique_ptr<Body>> bodies_;
};
