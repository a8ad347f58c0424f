// The models' bindings (models.hpp) over numpy arrays: the constructor of a batch of vehicles' arrays,
// ABA of one body, the law's terms and RK4 of whole arrays (tests/test_compiled_step.py holds them to
// the Python oracles), the floor of `cosim bench` with the GIL released.
#pragma once

#include "models.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

namespace py = pybind11;
using Arr = py::array_t<double>;

namespace py_models
{
  // A (6, n) Fortran-ordered array: column j (body j) is 6 contiguous doubles. Read from the array's
  // own fields (no buffer request: a request allocates its shape and strides, a few hundred ns for
  // each of a step's arrays).
  inline double * column_major(const Arr & a, py::ssize_t n, const char * name)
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
  inline double * column_major_out(Arr & a, py::ssize_t n, const char * name)
  {
    column_major(a, n, name);
    if (!a.writeable())
      throw std::invalid_argument(std::string(name) + ": is read-only");
    return a.mutable_data();
  }

  /// mass (k,), lever (k, 3) [m], inertia (k, 3, 3) about the com [kg m^2], gravity (k, 3) [m/s^2].
  inline Models * make(Arr mass, Arr lever, Arr inertia, Arr gravity)
  {
    auto m = mass.unchecked<1>();
    auto c = lever.unchecked<2>();
    auto I = inertia.unchecked<3>();
    auto g = gravity.unchecked<2>();
    const py::ssize_t k = m.shape(0);
    if (c.shape(0) != k || c.shape(1) != 3 || I.shape(0) != k || I.shape(1) != 3 || I.shape(2) != 3
        || g.shape(0) != k || g.shape(1) != 3)
      throw std::invalid_argument("Models: mass (k,), lever (k, 3), inertia (k, 3, 3), gravity (k, 3)");
    auto models = std::make_unique<Models>();
    for (py::ssize_t i = 0; i < k; ++i)
    {
      double lv[3], Ic[9], gr[3];
      for (int r = 0; r < 3; ++r)
      {
        lv[r] = c(i, r), gr[r] = g(i, r);
        for (int s = 0; s < 3; ++s)
          Ic[3 * r + s] = I(i, r, s);
      }
      models->add(m(i), lv, Ic, gr);
    }
    return models.release();
  }

  /// ABA of body i in the WORLD convention, Pinocchio order: (6,), (6,), (6,) -> (6,).
  inline Arr aba(Models & models, py::ssize_t i, Arr q, Arr v, Arr tau)
  {
    auto qq = q.unchecked<1>(), vv = v.unchecked<1>(), ff = tau.unchecked<1>();
    if (qq.shape(0) != 6 || vv.shape(0) != 6 || ff.shape(0) != 6)
      throw std::invalid_argument("aba: q, v, tau must be (6,)");
    Vec6 Q, V, F;
    for (int r = 0; r < 6; ++r)
      Q[r] = qq(r), V[r] = vv(r), F[r] = ff(r);
    const Vec6 a = models.aba(i, Q, V, F);
    Arr out(6);
    auto o = out.mutable_unchecked<1>();
    for (int r = 0; r < 6; ++r)
      o(r) = a[r];
    return out;
  }

  /// The law's terms of body k at own[k, 0] (eta) and own[k, 1] (eta'), eta order, for every row:
  /// own (n, >=2, 6) any strides; M (n, 6, 6), C_eta_dot (n, 6), G (n, 6) written.
  inline void terms(Models & models, Arr own, Arr M, Arr C_eta_dot, Arr G)
  {
    const py::ssize_t n = own.ndim() == 3 ? own.shape(0) : -1;
    if (n < 0 || n > models.size() || own.shape(1) < 2 || own.shape(2) != 6 || M.ndim() != 3 || M.shape(0) != n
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
    models.terms_core(
      n, own.data(), own.strides(0) / d, own.strides(1) / d, own.strides(2) / d, M.mutable_data(), M.strides(0) / d,
      M.strides(1) / d, M.strides(2) / d, C_eta_dot.mutable_data(), C_eta_dot.strides(0) / d,
      C_eta_dot.strides(1) / d, G.mutable_data(), G.strides(0) / d, G.strides(1) / d);
  }

  /// PlantBatch.step for its n bodies, all of model 0: state and inputs (6, n) Fortran order,
  /// Pinocchio order; base (3 substeps + 1, 6): the unscaled disturbance at each RK4 stage time
  /// (tk, tk + dt/2, tk + dt for each substep k), then at t + h. Writes q_out, v_out (t + h) and
  /// a_out, the accelerations at t + h under the held inputs.
  inline void rk4(
    Models & models, Arr q0, Arr v0, Arr tau, Arr extra, Arr D_lin, Arr D_quad, Arr scale, Arr base, double h, int substeps,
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
    models.rk4_core(
      n, Q0, V0, T, X, DL, DQ, S, base.data(), base.strides(0) / (py::ssize_t)sizeof(double),
      base.strides(1) / (py::ssize_t)sizeof(double), h, substeps, QO, VO, AO);
  }

} // namespace py_models
