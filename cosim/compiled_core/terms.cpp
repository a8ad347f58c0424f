// One of the two Pinocchio algorithms of the compiled step, in a unit of its own (two_joints.hpp).
#include "two_joints.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace cosim
{
  void law_terms(const Model & model, Data & data, const Vec6 & q, const Vec6 & v)
  {
    // the three passes the law needs (1.17 us here against computeAllTerms' 1.65, which also computes
    // Jacobians, the centre of mass and the energies): VehicleDynamics.terms makes the same calls
    pinocchio::crba(model, data, q, pinocchio::Convention::LOCAL);
    pinocchio::nonLinearEffects(model, data, q, v);
    pinocchio::computeGeneralizedGravity(model, data, q);
  }
} // namespace cosim
