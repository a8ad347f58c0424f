// One of the two Pinocchio algorithms of the compiled step, in a unit of its own (two_joints.hpp).
#include "two_joints.hpp"

#include <pinocchio/algorithm/aba.hpp>

namespace cosim
{
  void world_aba(const Model & model, Data & data, const Vec6 & q, const Vec6 & v, const Vec6 & tau)
  {
    pinocchio::aba(model, data, q, v, tau, pinocchio::Convention::WORLD);
  }
} // namespace cosim
