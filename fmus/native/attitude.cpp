// UavAttitude as a native FMU: the cascade's attitude loop of cosim/platoon/components/attitude.py
// (docs/control-law.md §9) over the compiled core's AttitudeBatch (cosim/compiled_core/cascade.hpp),
// the same sources the Python module is built from. J, the nominal inertia about the root link origin,
// is M(0)'s rotational block of the vehicle file's airframe (AttitudeComponent.J).
#include "cascade.hpp"
#include "slave.hpp"
#include "vehicle_file.hpp"
#include "vehicle_model.hpp"

namespace cosim::fmu
{
  namespace
  {
    class Attitude : public Component
    {
    public:
      Attitude(const Parameters & p, double * u, double * y, double)
      {
        const VehicleFile v = read_vehicle(p.string("vehicle"), p.resources());
        add_body(models_, v, p.real("nominal_mass_scale"), "nominal_mass_scale");
        const std::array<double, 36> M = M_at_zero(models_);
        cascade::Mat3 J;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c)
            J(r, c) = M[6 * (3 + r) + 3 + c];
        const double h = p.real("h");
        if (!(h > 0.0))
          throw std::invalid_argument("h must be > 0, got " + std::to_string(h));
        loop_ = std::make_unique<cascade::AttitudeBatch>(
          1, cascade::Gains{J, p.real("omega_n"), p.real("damping"), p.real("max_tilt"), h});
        const Index n_in = Parameters::start("eta_dot", INPUT) + 6, n_out = Parameters::start("tilt_limited", OUTPUT) + 1;
        loop_->bind(
          contiguous_rows(u, 1, n_in), contiguous_rows(y, 1, n_out),
          {Parameters::start("tau_cmd", INPUT), Parameters::start("eta", INPUT), Parameters::start("eta_dot", INPUT)},
          {Parameters::start("tau", OUTPUT), Parameters::start("wrench", OUTPUT), Parameters::start("attitude_d", OUTPUT),
           Parameters::start("attitude_error", OUTPUT), Parameters::start("tilt_limited", OUTPUT)});
        loop_->reset();
      }

      /// The command at t0 from the inputs, R_d not kept (an evaluation, as the initialization's).
      void initialize(double) override { loop_->evaluate(false); }

      void step(double, double) override { loop_->evaluate(true); }

    private:
      Models models_;
      std::unique_ptr<cascade::AttitudeBatch> loop_;
    };
  } // namespace

  std::unique_ptr<Component> make_component(const Parameters & p, double * u, double * y, double t0)
  {
    return std::make_unique<Attitude>(p, u, y, t0);
  }
} // namespace cosim::fmu
