// A vehicle file's airframe as the core's model (models.hpp), as cosim/vehicle/dynamics.py builds it:
// scaled as a whole by mass_scale, no extra inertia; and M(0), which the plant's per-axis scale and the
// attitude loop's J are taken from (VehicleDynamics.M(zeros(6)), the same crba).
#pragma once

#include "models.hpp"
#include "vehicle_file.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cosim::fmu
{
  /// One body of `v` appended to `models`, mass and inertia times mass_scale.
  inline void add_body(Models & models, const VehicleFile & v, double mass_scale, const char * key = "mass_scale")
  {
    const double k = mass_scale;
    if (!(k > 0.0) || !std::isfinite(k))
      throw std::invalid_argument(std::string(key) + " must be a finite number > 0, got " + std::to_string(k));
    double I[9];
    for (int r = 0; r < 9; ++r)
      I[r] = k * v.inertia[r] + 0.0; // + np.diag(extra_inertia), zeros
    models.add(k * v.mass, v.lever.data(), I, v.gravity.data());
  }

  /// M(eta = 0) of body 0 (6, 6) row-major, eta order.
  inline std::array<double, 36> M_at_zero(Models & models)
  {
    std::array<double, 36> M{};
    double own[18] = {0.0}, C[6], G[6];
    models.terms_core(1, own, 18, 6, 1, M.data(), 36, 6, 1, C, 6, 1, G, 6, 1);
    return M;
  }
} // namespace cosim::fmu
