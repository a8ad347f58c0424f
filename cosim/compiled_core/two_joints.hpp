// The two-joint model of the compiled step (cosim/compiled_core/module.cpp) and the two Pinocchio
// algorithms it calls, each compiled in a translation unit of its own (aba.cpp, terms.cpp) so that
// the build compiles them in parallel.
//
// The joint collection holds just Translation and SphericalZYX (cosim/vehicle/dynamics.py,
// joints="spherical") and the Mimic wrapper Pinocchio's model code requires: instantiating the
// algorithms for three joint types instead of the default collection's twenty-five is what keeps
// the compile near half a minute a unit.
#pragma once

#include <pinocchio/multibody.hpp>
#include <boost/variant.hpp>

namespace cosim
{
  template<typename _Scalar, int _Options>
  struct TwoJointsTpl
  {
    typedef _Scalar Scalar;
    static constexpr int Options = _Options;
    typedef pinocchio::JointModelTranslationTpl<Scalar, Options> JointModelTranslation;
    typedef pinocchio::JointModelSphericalZYXTpl<Scalar, Options> JointModelSphericalZYX;
    typedef pinocchio::JointModelMimicTpl<Scalar, Options, TwoJointsTpl> JointModelMimic;
    typedef pinocchio::JointDataTranslationTpl<Scalar, Options> JointDataTranslation;
    typedef pinocchio::JointDataSphericalZYXTpl<Scalar, Options> JointDataSphericalZYX;
    typedef pinocchio::JointDataMimicTpl<Scalar, Options, TwoJointsTpl> JointDataMimic;
    typedef boost::variant<
      JointModelTranslation,
      JointModelSphericalZYX,
      boost::recursive_wrapper<JointModelMimic>>
      JointModelVariant;
    typedef boost::variant<
      JointDataTranslation,
      JointDataSphericalZYX,
      boost::recursive_wrapper<JointDataMimic>>
      JointDataVariant;
  };
} // namespace cosim

namespace cosim
{
  using Model = pinocchio::ModelTpl<double, 0, TwoJointsTpl>;
  using Data = pinocchio::DataTpl<double, 0, TwoJointsTpl>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  /// pinocchio::aba in the WORLD convention (the one pin.abaInParallel implements): data.ddq.
  void world_aba(const Model & model, Data & data, const Vec6 & q, const Vec6 & v, const Vec6 & tau);

  /// The law's terms: pinocchio::crba (LOCAL) for data.M (upper triangle), nonLinearEffects for
  /// data.nle (C v + g), computeGeneralizedGravity for data.g.
  void law_terms(const Model & model, Data & data, const Vec6 & q, const Vec6 & v);
} // namespace cosim
