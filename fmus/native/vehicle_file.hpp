// A vehicle file: the numbers of one airframe a native plant FMU needs, which cosim/vehicle reads from
// its URDF (fmus/native_build.py writes them): lines of a keyword and its numbers,
//
//   mass 0.027                      [kg]
//   lever x y z                     the centre of mass in the root link's frame [m]
//   inertia Ixx Ixy Ixz Iyx ...     (3, 3) row-major about the centre of mass [kg m^2]
//   gravity gx gy gz                [m/s^2]
//   rotors m                        then, where m > 0:
//   A a11 a21 ...                   the allocation matrix (6, m) column-major
//   f_max f1 ... fm                 the thrust limits [N]
//   weights w1 ... w6               the residual's weights of an under-actuated airframe (or none)
//
// every number as Python's repr writes it, so that strtod reads back the same double.
#pragma once

#include <array>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace cosim::fmu
{
  struct VehicleFile
  {
    double mass = 0.0;
    std::array<double, 3> lever{}, gravity{};
    std::array<double, 9> inertia{};
    std::vector<double> A, f_max, weights;
  };

  /// The file of `vehicle`: a shipped name (resources/vehicles/<name>.txt) or a path to a vehicle file.
  inline VehicleFile read_vehicle(const std::string & vehicle, const std::string & resources)
  {
    const bool named = vehicle.find('/') == std::string::npos && vehicle.find('\\') == std::string::npos;
    const std::string path = named ? resource_path(resources, "vehicles/" + vehicle + ".txt") : vehicle;
    std::ifstream in(path);
    if (!in)
      throw std::invalid_argument(
        "vehicle " + vehicle + ": no vehicle file " + path
        + " (a shipped vehicle's name, or a file of `cosim vehicles --fmu-data`)");
    VehicleFile v;
    std::string line;
    std::size_t m = 0;
    auto numbers = [&](std::istringstream & s, std::size_t n, const std::string & key) {
      std::vector<double> out;
      std::string tok;
      while (s >> tok)
      {
        char * end = nullptr;
        errno = 0;
        const double x = std::strtod(tok.c_str(), &end);
        if (*end != '\0' || errno == ERANGE)
          throw std::invalid_argument(path + ": " + key + ": not a number: " + tok);
        out.push_back(x);
      }
      if (out.size() != n)
        throw std::invalid_argument(path + ": " + key + " wants " + std::to_string(n) + " numbers");
      return out;
    };
    while (std::getline(in, line))
    {
      std::istringstream s(line);
      std::string key;
      if (!(s >> key) || key[0] == '#')
        continue;
      if (key == "mass")
        v.mass = numbers(s, 1, key)[0];
      else if (key == "lever" || key == "gravity")
      {
        const auto x = numbers(s, 3, key);
        std::copy(x.begin(), x.end(), (key == "lever" ? v.lever : v.gravity).begin());
      }
      else if (key == "inertia")
      {
        const auto x = numbers(s, 9, key);
        std::copy(x.begin(), x.end(), v.inertia.begin());
      }
      else if (key == "rotors")
        m = (std::size_t)numbers(s, 1, key)[0];
      else if (key == "A")
        v.A = numbers(s, 6 * m, key);
      else if (key == "f_max")
        v.f_max = numbers(s, m, key);
      else if (key == "weights")
        v.weights = numbers(s, 6, key);
      else
        throw std::invalid_argument(path + ": unknown key " + key + " (mass, lever, inertia, gravity, rotors, A, f_max, weights)");
    }
    if (!(v.mass > 0.0))
      throw std::invalid_argument(path + ": mass must be > 0");
    return v;
  }
} // namespace cosim::fmu
