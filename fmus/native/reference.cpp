// UavReference as a native FMU: the reference path of cosim/platoon/components/reference.py, the
// compiled core's reference_path (cosim/compiled_core/reference.hpp). No inputs; the outputs at t + h.
#include "reference.hpp"
#include "slave.hpp"

namespace cosim::fmu
{
  namespace
  {
    class Reference : public Component
    {
    public:
      Reference(const Parameters & p, double *, double * y, double t0)
        : y_(y), eta0_(p.reals("eta_0", 6)), velocity_(p.reals("velocity", 6)), center_(p.reals("center", 2)),
          radius_(p.real("radius")), speed_(p.real("speed"))
      {
        const int kind = p.integer("kind");
        if (kind < 0 || kind > 2)
          throw std::invalid_argument("kind = " + std::to_string(kind) + ": 0 (constant), 1 (line) or 2 (circle)");
        if (!(radius_ > 0.0))
          throw std::invalid_argument("radius must be > 0, got " + std::to_string(radius_));
        kind_ = static_cast<PathKind>(kind);
        y_[Parameters::start("valid", OUTPUT)] = 1.0;
        write(t0);
      }

      void initialize(double) override {} // the outputs at t0 are the ones the constructor wrote

      void step(double t, double h) override
      {
        if (kind_ != PathKind::CONSTANT) // a constant reference's outputs are the ones written at t0
          write(t + h);
      }

    private:
      void write(double t)
      {
        reference_path(
          kind_, eta0_.data(), velocity_.data(), center_.data(), radius_, speed_, t, y_ + Parameters::start("eta", OUTPUT),
          y_ + Parameters::start("eta_dot", OUTPUT), y_ + Parameters::start("eta_ddot", OUTPUT));
      }

      double * y_;
      std::vector<double> eta0_, velocity_, center_;
      double radius_, speed_;
      PathKind kind_ = PathKind::CONSTANT;
    };
  } // namespace

  std::unique_ptr<Component> make_component(const Parameters & p, double * u, double * y, double t0)
  {
    return std::make_unique<Reference>(p, u, y, t0);
  }
} // namespace cosim::fmu
