// UavPlant as a native FMU: the plant of cosim/platoon/components/plant.py (one UAV, paper eq. 3) over
// the compiled core's PlantBatch (cosim/compiled_core/plant_batch.hpp), the same sources the Python
// module is built from, so a run through this FMU computes the native run's numbers.
//
// The parameters are the Python component's; the vehicle's Pinocchio data (the body's mass, centre of
// mass and inertia, gravity, the rotors' allocation) come from a vehicle file (fmus/native_build.py
// writes one per shipped vehicle into the FMU's resources/vehicles/, and `cosim vehicles --fmu-data`
// writes one of any URDF): this binary parses no URDF.
#include "constants.hpp" // PAPER_DIAG_M
#include "plant_batch.hpp"
#include "slave.hpp"
#include "vehicle_file.hpp"
#include "vehicle_model.hpp"

#include <cmath>

namespace cosim::fmu
{
  namespace
  {
    /// The plant's variables in the core's order (plant_batch.hpp's PlantIn, PlantOut).
    std::vector<Index> starts(std::initializer_list<const char *> names, int causality)
    {
      std::vector<Index> out;
      for (const char * n : names)
        out.push_back(Parameters::start(n, causality));
      return out;
    }

    class Plant : public Component
    {
    public:
      Plant(const Parameters & p, double * u, double * y, double t0) : y_(y)
      {
        const VehicleFile v = read_vehicle(p.string("vehicle"), p.resources());
        add_body(models_, v, p.real("mass_scale"));
        const std::array<double, 6> axis = axis_scale(p.boolean("vehicle_scale"));
        const std::vector<double> D_lin = p.reals("D_lin", 6), D_quad = p.reals("D_quad", 6);
        const std::vector<double> eta0 = p.reals("eta0", 6), eta_dot0 = p.reals("eta_dot0", 6);
        const double ds = p.real("disturbance_scale"), margin = p.real("singularity_margin");
        if (std::abs(std::cos(eta0[4])) < std::sin(margin))
          throw std::invalid_argument(
            "pitch theta = " + std::to_string(eta0[4]) + " rad is within " + std::to_string(margin)
            + " rad of +-pi/2, the singularity of the ZYX Euler angles eta uses");
        std::vector<double> dl(6), dq(6), S(6), scale(6), q0(6), v0(6);
        for (int r = 0; r < 6; ++r) // (6, 1) in Pinocchio's order, the published scale in eta order
        {
          const int e = Q_OF_ETA[r];
          dl[r] = D_lin[e] * axis[e], dq[r] = D_quad[e] * axis[e], S[r] = ds * axis[e];
          scale[r] = ds * axis[r], q0[r] = eta0[e], v0[r] = eta_dot0[e];
        }
        const Fault fault{p.integer("fault_axis"), p.real("fault_scale"), p.real("fault_start"), p.real("fault_stop")};
        plant_ = std::make_unique<PlantBatch>(
          models_, 1, p.integer("substeps"), dl, dq, S, scale, std::vector<Fault>{fault}, q0, v0, std::sin(margin));
        if (p.integer("actuation") == 1) // "rotors"
        {
          if (v.f_max.empty())
            throw std::invalid_argument("actuation = rotors: vehicle " + p.string("vehicle") + " has no rotors");
          plant_->set_rotors(0, v.A, v.f_max, v.weights);
        }
        const int n_in = Parameters::start("tau_ext", INPUT) + 6;
        plant_->bind(
          contiguous_rows(u, 1, n_in), contiguous_rows(y, 1, Parameters::start("valid", OUTPUT) + 1),
          starts({"tau", "tau_ext"}, INPUT),
          starts(
            {"eta", "eta_dot", "eta_ddot", "tau_dist", "tau_applied", "saturated", "position", "quaternion",
             "thrust_margin"},
            OUTPUT));
        plant_->accelerate(t0);
        y_[Parameters::start("valid", OUTPUT)] = 1.0;
        y_[Parameters::start("thrust_margin", OUTPUT)] = 1.0;
        plant_->publish();
      }

      /// Accelerations at t0 under the initial command (not free fall under tau = 0).
      void initialize(double t0) override
      {
        plant_->hold(t0);
        plant_->accelerate(t0);
        plant_->publish();
      }

      void step(double t, double h) override
      {
        const std::int64_t code = plant_->step(t, h);
        if (code == 0)
          throw std::runtime_error(
            "pitch theta = " + std::to_string(y_theta()) + " rad at the Euler singularity (singularity_margin)");
        if (code > 0)
          throw std::runtime_error("state went non-finite in the step from t = " + std::to_string(t) + " s");
      }

    private:
      double y_theta() const { return plant_->q()[4]; }

      /// Per axis diag(M(0)) / the paper UAV's (vehicle_scale), else 1 (cosim/platoon/components/plant.py).
      std::array<double, 6> axis_scale(bool vehicle_scale)
      {
        std::array<double, 6> axis;
        axis.fill(1.0);
        if (!vehicle_scale)
          return axis;
        const std::array<double, 36> M = M_at_zero(models_);
        for (int r = 0; r < 6; ++r)
          axis[r] = M[7 * r] / PAPER_DIAG_M[r];
        return axis;
      }

      Models models_;
      std::unique_ptr<PlantBatch> plant_;
      double * y_;
    };
  } // namespace

  std::unique_ptr<Component> make_component(const Parameters & p, double * u, double * y, double t0)
  {
    return std::make_unique<Plant>(p, u, y, t0);
  }
} // namespace cosim::fmu
