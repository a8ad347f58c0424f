// One of the two Pinocchio algorithms of the compiled step, in a unit of its own (two_joints.hpp).
#include "two_joints.hpp"

#include <pinocchio/algorithm/compute-all-terms.hpp>

namespace cosim
{
  void all_terms(const Model & model, Data & data, const Vec6 & q, const Vec6 & v)
  {
    pinocchio::computeAllTerms(model, data, q, v);
  }
} // namespace cosim
