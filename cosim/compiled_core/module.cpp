// The bindings of the compiled core: the models (models.hpp: the plants' RK4 with ABA, the law's
// M, C eta', G), the batches that step on the exchange rows (the controllers' law, the attitude loops,
// the plants with their rotors, the network, the monitor's statistics), each with a C entry point for
// the core's runs of steps (run.hpp), and the log's JSON. Built by `pip install .` (setup.py) against
// the pin wheel's headers (cosim/compiled_core/__init__.py loads it).
#include "allocation.hpp"
#include "cascade.hpp"
#include "controller_batch.hpp"
#include "json_assembly.hpp"
#include "models.hpp"
#include "monitor.hpp"
#include "network.hpp"
#include "plant_batch.hpp"
#include "py_models.hpp"
#include "py_rows.hpp"
#include "reference.hpp"
#include "rng.hpp"
#include "run.hpp"

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

// The C entry points of the parts of a run of steps (run.hpp's PartFn: the object, the point k, t, h;
// -1 to go on, else a code): ControllerBatch::step at t. The object was bound before its address was
// handed out; none of them throws once bound.
extern "C" std::int64_t cosim_controller_step(std::uintptr_t batch, std::int64_t, double t, double) noexcept
{
  return reinterpret_cast<cosim::ControllerBatch *>(batch)->step_core(t, true);
}

// AttitudeBatch::step_core: every loop's command, R_d kept for the next step.
extern "C" std::int64_t cosim_attitude_step(std::uintptr_t batch, std::int64_t, double, double) noexcept
{
  return reinterpret_cast<cosim::cascade::AttitudeBatch *>(batch)->step_core(true);
}

// PlantBatch::step over [t, t + h].
extern "C" std::int64_t cosim_plant_step(std::uintptr_t batch, std::int64_t, double t, double h) noexcept
{
  return reinterpret_cast<cosim::PlantBatch *>(batch)->step_core(t, h);
}

// Network::step with no loss and no link forced down.
extern "C" std::int64_t cosim_network_step(std::uintptr_t network, std::int64_t, double, double) noexcept
{
  return reinterpret_cast<cosim::Network *>(network)->step_core();
}

// MonitorStats::part_step at point k.
extern "C" std::int64_t cosim_monitor_step(std::uintptr_t monitor, std::int64_t k, double t, double) noexcept
{
  return reinterpret_cast<cosim::MonitorStats *>(monitor)->part_step(k, t);
}

namespace
{
  /// A copy of v as a new array of `shape`.
  py::array_t<double> copied(std::vector<py::ssize_t> shape, const std::vector<double> & v)
  {
    py::array_t<double> a(shape);
    std::copy(v.begin(), v.end(), a.mutable_data());
    return a;
  }

  /// Flags as a new bool array.
  py::array_t<bool> flags(const std::vector<char> & v)
  {
    py::array_t<bool> a((py::ssize_t)v.size());
    for (std::size_t i = 0; i < v.size(); ++i)
      a.mutable_data()[i] = v[i] != 0;
    return a;
  }

  std::array<double, 6> six(const py::dict & d, const char * key)
  {
    auto a = py::cast<std::vector<double>>(d[key]);
    if (a.size() != 6)
      throw std::invalid_argument(std::string("coefficients: ") + key + " must have 6 entries");
    std::array<double, 6> out;
    std::copy(a.begin(), a.end(), out.begin());
    return out;
  }

  /// The law's numbers from controllers' dict of them (controllers.kernel_coefficients).
  cosim::Coefficients coefficients(const py::dict & d)
  {
    cosim::Coefficients c;
    c.ppc = py::cast<bool>(d["ppc"]), c.relative = py::cast<bool>(d["relative"]);
    c.observer = py::cast<bool>(d["observer"]), c.standard = py::cast<bool>(d["standard"]);
    c.lambda1 = six(d, "lambda1"), c.H = six(d, "H"), c.rho_0 = six(d, "rho_0"), c.rho_inf = six(d, "rho_inf");
    c.l = six(d, "l"), c.mu = six(d, "mu"), c.K_s = six(d, "K_s"), c.K_eps = six(d, "K_eps");
    c.K_kap = six(d, "K_kap"), c.Lambda = six(d, "Lambda"), c.m_ratio = six(d, "m_ratio");
    c.sigma_w = py::cast<double>(d["sigma_w"]), c.phi = py::cast<double>(d["phi"]);
    c.clamp_margin = py::cast<double>(d["clamp_margin"]);
    c.centres = py::cast<std::vector<double>>(d["centres"]), c.widths = py::cast<std::vector<double>>(d["widths"]);
    c.constant = py::cast<bool>(d["constant"]), c.capped = py::cast<bool>(d["capped"]);
    c.k_const = py::cast<double>(d["k_const"]), c.k_tau = py::cast<double>(d["k_tau"]);
    c.T = py::cast<double>(d["T"]), c.Gamma_max = py::cast<double>(d["Gamma_max"]);
    return c;
  }
} // namespace

PYBIND11_MODULE(_core, mod)
{
  mod.doc() = "The platoon's Pinocchio work in C++ (cosim/compiled_core/__init__.py wraps it)";
  // the hash of the sources it was built from (setup.py), which the loader checks against the tree's
  mod.attr("source_hash") = COSIM_PINSTEP_SOURCE;
  py::class_<Models>(mod, "Models")
    .def(py::init(&py_models::make), py::arg("mass"), py::arg("lever"), py::arg("inertia"), py::arg("gravity"))
    .def("__len__", &Models::size)
    .def("aba", &py_models::aba, py::arg("i"), py::arg("q"), py::arg("v"), py::arg("tau"))
    .def(
      "terms", &py_models::terms, py::arg("own").noconvert(), py::arg("M").noconvert(),
      py::arg("C_eta_dot").noconvert(), py::arg("G").noconvert())
    .def(
      "rk4", &py_models::rk4, py::arg("q").noconvert(), py::arg("v").noconvert(), py::arg("tau").noconvert(),
      py::arg("extra").noconvert(), py::arg("D_lin").noconvert(), py::arg("D_quad").noconvert(),
      py::arg("scale").noconvert(), py::arg("base").noconvert(), py::arg("h"), py::arg("substeps"),
      py::arg("q_out").noconvert(), py::arg("v_out").noconvert(), py::arg("a_out").noconvert())
    .def(
      "floor_seconds", &Models::floor_seconds, py::arg("n"), py::arg("steps"),
      py::call_guard<py::gil_scoped_release>());
  mod.def(
    "disturbance",
    [](double t) {
      std::array<double, 6> d{};
      cosim::disturbance_base(t, d.data());
      return d;
    },
    py::arg("t"), "the paper's unit disturbance tau_dist(t) (6,), eta order");
  mod.def(
    "reference",
    [](int kind, std::array<double, 6> eta0, std::array<double, 6> velocity, std::array<double, 2> center,
       double radius, double speed, double t) {
      if (kind < 0 || kind > 2)
        throw std::invalid_argument("reference: kind 0 (constant), 1 (line) or 2 (circle)");
      std::array<double, 6> e{}, d{}, a{};
      cosim::reference_path(
        static_cast<cosim::PathKind>(kind), eta0.data(), velocity.data(), center.data(), radius, speed, t, e.data(),
        d.data(), a.data());
      return py::make_tuple(e, d, a);
    },
    py::arg("kind"), py::arg("eta_0"), py::arg("velocity"), py::arg("center"), py::arg("radius"), py::arg("speed"),
    py::arg("t"), "(eta_0, eta_0', eta_0'') of the reference path at t (reference.hpp)");
  // the prescribed performance's and the platoon errors' equations of law.hpp, element-wise over numpy
  // arrays (broadcast as numpy's operators are): the monitor's, the checks' and the views' funnel
  namespace law = cosim::law;
  mod.def("rho", py::vectorize([](double t, double rho_0, double rho_inf, double l) {
    double r, rd;
    law::rho(t, rho_0, rho_inf, l, r, rd);
    return r;
  }), "rho(t) (eq. 6)");
  mod.def("rho_dot", py::vectorize([](double t, double rho_0, double rho_inf, double l) {
    double r, rd;
    law::rho(t, rho_0, rho_inf, l, r, rd);
    return rd;
  }), "rho'(t) (eq. 6)");
  mod.def("lower", py::vectorize([](double rho, double lambda1, double H) {
    double lo, up;
    law::bounds(rho, lambda1, H, lo, up);
    return lo;
  }), "the enforced funnel's lower bound -H lambda1 rho (eq. 7)");
  mod.def("upper", py::vectorize([](double rho, double lambda1, double H) {
    double lo, up;
    law::bounds(rho, lambda1, H, lo, up);
    return up;
  }), "the enforced funnel's upper bound lambda1 rho (eq. 7)");
  mod.def("normalized_error", py::vectorize(law::normalized_error), "s = delta / (lambda1 rho) (eq. 10)");
  mod.def("normalized_error_rate", py::vectorize(law::normalized_error_rate), "s'");
  mod.def("clamp", py::vectorize([](double s, double H, double e) {
    bool b;
    return law::clamp(s, H, e, b);
  }), "s clamped into [-H + e, 1 - e]");
  mod.def("breach", py::vectorize([](double s, double H, double e) {
    bool b;
    law::clamp(s, H, e, b);
    return b;
  }), "s outside (-H + e, 1 - e), or NaN");
  mod.def("zeta", py::vectorize(law::zeta), "zeta = ln((H + s) / (H (1 - s))) (eq. 10)");
  mod.def("dzeta_ds", py::vectorize(law::dzeta_ds), "dzeta/ds");
  mod.def("L", py::vectorize(law::L), "L = zeta' = dzeta/ds s'");
  mod.def("wrap_angle", py::vectorize(law::wrap_angle), "an angle wrapped to (-pi, pi]");
  mod.def(
    "spacing_error",
    [](std::array<double, 6> eta, std::array<double, 6> pred, std::array<double, 6> offset) {
      std::array<double, 6> d{};
      for (int k = 0; k < 6; ++k)
        d[k] = law::spacing_error_axis(k, eta[k], pred[k], offset[k]);
      return d;
    },
    py::arg("eta"), py::arg("pred"), py::arg("offset"), "delta = eta - eta_pred - kappa, the angles wrapped (eq. 5)");
  // the observer's M^-1 r (law.hpp, spd_solve) alone, for tests/test_controllers.py
  mod.def(
    "spd_solve",
    [](std::array<double, 36> A, std::array<double, 6> b) {
      std::array<double, 36> L{};
      std::array<double, 6> x{};
      cosim::law::spd_solve(A.data(), b.data(), L.data(), x.data());
      return x;
    },
    py::arg("A"), py::arg("b"));
  // the cascade's equations (cascade.hpp) and the rotors' allocation (allocation.hpp), one at a time:
  // for the checks (cosim/platoon/scenario/checks.py) and the tests
  namespace cascade = cosim::cascade;
  using RowMat6 = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;
  mod.def(
    "body_jacobian", [](std::array<double, 6> eta) { return RowMat6(cascade::body_jacobian(eta.data())); },
    py::arg("eta"), "J_b (6, 6): [v_body; omega_body] = J_b eta' at the root link origin");
  mod.def(
    "attitude_command",
    [](std::array<double, 6> tau_law, std::array<double, 6> eta, std::array<double, 6> eta_dot,
       Eigen::Matrix3d J, double omega_n, double damping, double max_tilt, double h,
       std::optional<Eigen::Matrix3d> R_d_prev) {
      const cascade::Gains g{J, omega_n, damping, max_tilt, h};
      const cascade::Command c =
        cascade::command(tau_law.data(), eta.data(), eta_dot.data(), g, R_d_prev ? &*R_d_prev : nullptr);
      return py::make_tuple(
        c.tau, c.wrench, c.R_d, c.Psi, c.tilt_limited, cascade::euler_zyx(c.R_d));
    },
    py::arg("tau_law"), py::arg("eta"), py::arg("eta_dot"), py::arg("J"), py::arg("omega_n"), py::arg("damping"),
    py::arg("max_tilt"), py::arg("h"), py::arg("R_d_prev"),
    "the attitude loop's (tau, wrench, R_d, Psi, tilt_limited, R_d's ZYX angles)");
  mod.def(
    "allocate",
    [](Eigen::MatrixXd A, Eigen::VectorXd w, Eigen::VectorXd lo, Eigen::VectorXd hi,
       std::optional<Eigen::VectorXd> weights, double tol) {
      if (A.rows() != 6 || w.size() != 6 || lo.size() != A.cols() || hi.size() != A.cols()
          || (weights && weights->size() != 6) || A.cols() < 1)
        throw std::invalid_argument("allocate: A (6, m), w (6,), lo and hi (m,), weights (6,) or None");
      const cosim::allocation::Vec6 W = weights ? cosim::allocation::Vec6(*weights) : cosim::allocation::Vec6::Ones();
      const auto a = cosim::allocation::allocate(A, w, lo, hi, weights ? &W : nullptr, tol);
      return py::make_tuple(a.thrusts, a.wrench, a.residual, a.saturated, a.feasible);
    },
    py::arg("A"), py::arg("w"), py::arg("lo"), py::arg("hi"), py::arg("weights"), py::arg("tol"),
    "(thrusts, wrench, residual, saturated, feasible) of min ||diag(weights) (A f - w)||, lo <= f <= hi");
  py::class_<cascade::AttitudeBatch>(mod, "AttitudeBatch")
    .def(
      py::init([](py::ssize_t n, Eigen::Matrix3d J, double omega_n, double damping, double max_tilt, double h) {
        return new cascade::AttitudeBatch(n, cascade::Gains{J, omega_n, damping, max_tilt, h});
      }),
      py::arg("n"), py::arg("J"), py::arg("omega_n"), py::arg("damping"), py::arg("max_tilt"), py::arg("h"))
    .def("__len__", &cascade::AttitudeBatch::size)
    .def(
      "bind", [](cascade::AttitudeBatch & b, py::array inputs, py::array outputs, std::vector<cosim::Index> in_at, std::vector<cosim::Index> out_at) {
        b.bind(cosim::array_rows(inputs, "inputs", true), cosim::array_rows(outputs, "outputs"), in_at, out_at);
      }, py::arg("inputs").noconvert(), py::arg("outputs").noconvert(),
      py::arg("in_at"), py::arg("out_at"))
    .def("reset", &cascade::AttitudeBatch::reset)
    .def("evaluate", &cascade::AttitudeBatch::evaluate, py::arg("advance"))
    .def_property_readonly("address", [](cascade::AttitudeBatch & b) { return reinterpret_cast<std::uintptr_t>(&b); })
    .def_property_readonly_static("step_address", [](py::object) {
      return reinterpret_cast<std::uintptr_t>(&cosim_attitude_step);
    });
  py::class_<cosim::Fault>(mod, "Fault")
    .def(
      py::init([](int axis, double scale, double start, double stop) {
        return cosim::Fault{axis, scale, start, stop};
      }),
      py::arg("axis"), py::arg("scale"), py::arg("start"), py::arg("stop"));
  // a (6, n) view of one of the batch's arrays, alive as long as the batch
  auto plant_view = [](std::vector<double> & (cosim::PlantBatch::*array)()) {
    return [array](py::object self) {
      auto & b = self.cast<cosim::PlantBatch &>();
      const py::ssize_t n = b.size();
      return py::array_t<double>({(py::ssize_t)6, n}, {(py::ssize_t)sizeof(double), (py::ssize_t)(6 * sizeof(double))}, (b.*array)().data(), self);
    };
  };
  py::class_<cosim::PlantBatch>(mod, "PlantBatch")
    .def(
      py::init<
        Models &, py::ssize_t, int, std::vector<double>, std::vector<double>, std::vector<double>, std::vector<double>,
        std::vector<cosim::Fault>, std::vector<double>, std::vector<double>, double>(),
      py::arg("models"), py::arg("n"), py::arg("substeps"), py::arg("D_lin"), py::arg("D_quad"), py::arg("S"),
      py::arg("scale_eta"), py::arg("faults"), py::arg("q0"), py::arg("v0"), py::arg("sin_margin"),
      py::keep_alive<1, 2>()) // the models outlive the batch that steps with them
    .def("__len__", &cosim::PlantBatch::size)
    .def(
      "bind", [](cosim::PlantBatch & b, py::array inputs, py::array outputs, std::vector<cosim::Index> in_at, std::vector<cosim::Index> out_at) {
        b.bind(cosim::array_rows(inputs, "inputs", true), cosim::array_rows(outputs, "outputs"), in_at, out_at);
      }, py::arg("inputs").noconvert(), py::arg("outputs").noconvert(),
      py::arg("in_at"), py::arg("out_at"))
    .def("set_rotors", &cosim::PlantBatch::set_rotors, py::arg("j"), py::arg("A"), py::arg("f_max"), py::arg("weights"))
    .def("hold", &cosim::PlantBatch::hold, py::arg("t"))
    .def("accelerate", &cosim::PlantBatch::accelerate, py::arg("t"))
    .def("advance", &cosim::PlantBatch::advance, py::arg("t"), py::arg("h"))
    .def("publish", &cosim::PlantBatch::publish)
    .def("step", &cosim::PlantBatch::step, py::arg("t"), py::arg("h"))
    .def_property_readonly("q", plant_view(&cosim::PlantBatch::q))
    .def_property_readonly("v", plant_view(&cosim::PlantBatch::v))
    .def_property_readonly("a", plant_view(&cosim::PlantBatch::a))
    .def_property_readonly("tau_q", plant_view(&cosim::PlantBatch::tau_q))
    .def_property_readonly("extra_q", plant_view(&cosim::PlantBatch::extra_q))
    .def_property_readonly("q_prev", plant_view(&cosim::PlantBatch::q_prev))
    .def_property_readonly("v_prev", plant_view(&cosim::PlantBatch::v_prev))
    .def_property_readonly("base_now", [](py::object self) {
      auto & b = self.cast<cosim::PlantBatch &>();
      return py::array_t<double>({(py::ssize_t)6}, {(py::ssize_t)sizeof(double)}, b.base_now().data(), self);
    })
    .def_property_readonly("address", [](cosim::PlantBatch & b) { return reinterpret_cast<std::uintptr_t>(&b); })
    .def_property_readonly_static("step_address", [](py::object) {
      return reinterpret_cast<std::uintptr_t>(&cosim_plant_step);
    });
  py::class_<cosim::JsonAssembly>(mod, "JsonAssembly")
    .def(
      py::init<py::array, py::array, py::bytes, py::array, py::array, py::array, py::ssize_t>(),
      py::arg("buffer").noconvert(), py::arg("take").noconvert(), py::arg("lits"), py::arg("lit_at").noconvert(),
      py::arg("ops").noconvert(), py::arg("groups").noconvert(), py::arg("n_extra"))
    .def("gather", &cosim::JsonAssembly::gather, py::arg("t"), py::arg("extra"))
    .def("assemble", &cosim::JsonAssembly::assemble, py::arg("text"));
  py::class_<cosim::Copy>(mod, "Copy")
    .def(
      py::init<py::array, py::array, py::array, py::array>(), py::arg("inbuf").noconvert(),
      py::arg("outbuf").noconvert(), py::arg("dst").noconvert(), py::arg("src").noconvert())
    .def("__call__", &cosim::Copy::copy)
    .def_property_readonly("address", [](cosim::Copy & b) { return reinterpret_cast<std::uintptr_t>(&b); })
    .def_property_readonly_static("step_address", [](py::object) {
      return reinterpret_cast<std::uintptr_t>(&cosim::Copy::part);
    });
  py::class_<cosim::Snapshot>(mod, "Snapshot")
    .def(
      py::init<py::array, py::array, py::array, py::array, py::array, py::array, py::array, std::int64_t>(),
      py::arg("buffer"), py::arg("rows"), py::arg("slot_state"), py::arg("heads_k"), py::arg("heads_t"),
      py::arg("heads_slot"), py::arg("n_heads"), py::arg("every"))
    .def("step", &cosim::Snapshot::step, py::arg("k"), py::arg("t"))
    .def_property_readonly("address", [](cosim::Snapshot & b) { return reinterpret_cast<std::uintptr_t>(&b); })
    .def_property_readonly_static("step_address", [](py::object) {
      return reinterpret_cast<std::uintptr_t>(&cosim::Snapshot::part);
    });
  py::class_<cosim::Run>(mod, "Run")
    .def(
      py::init([](std::vector<std::pair<std::uintptr_t, std::uintptr_t>> before,
                  std::vector<std::pair<std::uintptr_t, std::uintptr_t>> observe,
                  std::vector<std::pair<std::uintptr_t, std::uintptr_t>> after, double t0, double h) {
        auto parts = [](const std::vector<std::pair<std::uintptr_t, std::uintptr_t>> & v) {
          std::vector<cosim::Part> out;
          for (auto & [fn, self] : v)
            out.push_back({reinterpret_cast<cosim::PartFn>(fn), self});
          return out;
        };
        return new cosim::Run(parts(before), parts(observe), parts(after), t0, h);
      }),
      py::arg("before"), py::arg("observe"), py::arg("after"), py::arg("t0"), py::arg("h"))
    .def("advance", &cosim::Run::advance, py::arg("k"), py::arg("resume"), py::arg("k_stop"), py::arg("n_steps"));
  py::class_<cosim::MonitorStats>(mod, "MonitorStats")
    .def(
      py::init<py::ssize_t, double, double, py::dict>(), py::arg("n"), py::arg("h"), py::arg("safety"),
      py::arg("arrays"))
    .def(
      "bind", &cosim::MonitorStats::bind, py::arg("delta").noconvert(), py::arg("s").noconvert(),
      py::arg("breach").noconvert(), py::arg("tau").noconvert(), py::arg("G").noconvert(),
      py::arg("dist").noconvert(), py::arg("up").noconvert(), py::arg("sat").noconvert(),
      py::arg("margin").noconvert())
    .def(
      "bind_attitude", &cosim::MonitorStats::bind_attitude, py::arg("error").noconvert(), py::arg("tilt").noconvert(),
      py::arg("uav"))
    .def("accumulate", &cosim::MonitorStats::accumulate, py::arg("t"))
    .def_property_readonly("address", [](cosim::MonitorStats & b) { return reinterpret_cast<std::uintptr_t>(&b); })
    .def_property_readonly_static("step_address", [](py::object) {
      return reinterpret_cast<std::uintptr_t>(&cosim_monitor_step);
    });
  py::class_<cosim::Pcg64>(mod, "Pcg64")
    .def(py::init<std::uint64_t>(), py::arg("seed"))
    .def(
      "random",
      [](cosim::Pcg64 & g, py::ssize_t n) {
        py::array_t<double> out(n);
        for (py::ssize_t i = 0; i < n; ++i)
          out.mutable_data()[i] = g.random();
        return out;
      },
      py::arg("n"), "n doubles in [0, 1): numpy.random.default_rng(seed).random(n)'s");
  py::class_<cosim::Network>(mod, "Network")
    .def(py::init<py::ssize_t, py::ssize_t, double>(), py::arg("n"), py::arg("latency"), py::arg("range"))
    .def(
      "bind",
      [](cosim::Network & b, py::array states, py::array valid, py::array out) {
        const py::ssize_t n = b.size();
        b.bind(
          cosim::rows_of(states, n + 1, 18, "states", true), cosim::rows_of(valid, n + 1, 1, "valid", true),
          cosim::rows_of(out, n, 21, "out"));
      },
      py::arg("states").noconvert(), py::arg("valid").noconvert(),
      py::arg("out").noconvert())
    .def("initialize", &cosim::Network::initialize)
    .def(
      "step",
      [](cosim::Network & b, py::object lost, py::ssize_t forced) {
        if (lost.is_none())
          return b.step_checked(nullptr, forced);
        auto a = py::cast<py::array_t<bool, py::array::c_style>>(lost);
        if (a.ndim() != 1 || a.shape(0) != b.size())
          throw std::invalid_argument("step: lost must be (n,) bool");
        b.step_checked(a.data(), forced);
      },
      py::arg("lost"), py::arg("forced"))
    .def_property_readonly("address", [](cosim::Network & b) { return reinterpret_cast<std::uintptr_t>(&b); })
    .def_property_readonly_static("step_address", [](py::object) {
      return reinterpret_cast<std::uintptr_t>(&cosim_network_step);
    });
  py::class_<cosim::ControllerBatch>(mod, "ControllerBatch")
    .def(
      py::init([](py::dict c, std::vector<double> offset, std::array<bool, 6> axes, double h, Models & models) {
        return new cosim::ControllerBatch(coefficients(c), std::move(offset), axes, h, models);
      }),
      py::arg("coefficients"), py::arg("offset"), py::arg("axes"), py::arg("h"), py::arg("models"),
      py::keep_alive<1, 6>()) // the models outlive the batch that computes its terms with them
    .def("__len__", &cosim::ControllerBatch::size)
    .def(
      "bind", [](cosim::ControllerBatch & b, py::array inputs, py::array outputs, std::vector<cosim::Index> in_at, std::vector<cosim::Index> out_at) {
        b.bind(cosim::array_rows(inputs, "inputs", true), cosim::array_rows(outputs, "outputs"), in_at, out_at);
      }, py::arg("inputs").noconvert(), py::arg("outputs").noconvert(),
      py::arg("in_at"), py::arg("out_at"))
    .def("reset", &cosim::ControllerBatch::reset)
    .def("step", &cosim::ControllerBatch::step, py::arg("t"), py::arg("advance"))
    .def_property_readonly("kappa", [](const cosim::ControllerBatch & b) { return copied({b.size(), 6}, b.kappa()); })
    .def_property_readonly(
      "W_hat", [](const cosim::ControllerBatch & b) { return copied({b.size(), (py::ssize_t)b.rbf_count(), 6}, b.W_hat()); })
    .def_property_readonly("held", [](const cosim::ControllerBatch & b) { return copied({b.size(), 3, 6}, b.held()); })
    .def_property_readonly("kappa_set", [](const cosim::ControllerBatch & b) { return flags(b.kappa_set()); })
    .def_property_readonly("held_set", [](const cosim::ControllerBatch & b) { return flags(b.held_set()); })
    .def_property_readonly("address", [](cosim::ControllerBatch & b) { return reinterpret_cast<std::uintptr_t>(&b); })
    .def_property_readonly_static("step_address", [](py::object) {
      return reinterpret_cast<std::uintptr_t>(&cosim_controller_step);
    });
}
