// The platoon's reference eta_0(t) with its derivatives (cosim/platoon/components/reference.py, the
// paper's constant reference and two moving ones): constant eta_0; a line eta_0 + velocity t; a circle
// of `radius` about `center` at `speed` [m/s] in x, y (counter-clockwise from angle 0), the other
// coordinates from eta_0. What the Python component and the native reference FMU both call.
#pragma once

#include <cmath>

namespace cosim
{
  enum class PathKind { CONSTANT = 0, LINE = 1, CIRCLE = 2 };

  /// (eta_0, eta_0', eta_0'') at t into e, d, a (6,) each; eta0, velocity (6,), center (2,).
  inline void reference_path(
    PathKind kind, const double * eta0, const double * velocity, const double * center, double radius, double speed,
    double t, double * e, double * d, double * a)
  {
    for (int r = 0; r < 6; ++r)
      e[r] = eta0[r], d[r] = 0.0, a[r] = 0.0;
    if (kind == PathKind::LINE)
      for (int r = 0; r < 6; ++r)
        e[r] = eta0[r] + velocity[r] * t, d[r] = velocity[r];
    else if (kind == PathKind::CIRCLE)
    {
      const double w = speed / radius;
      const double c = std::cos(w * t), s = std::sin(w * t);
      e[0] = center[0] + radius * c, e[1] = center[1] + radius * s;
      d[0] = -radius * w * s, d[1] = radius * w * c;
      a[0] = -radius * w * w * c, a[1] = -radius * w * w * s;
    }
  }
} // namespace cosim
