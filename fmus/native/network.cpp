// UavNetwork<n> as a native FMU: the range-limited predecessor links of
// cosim/platoon/components/network.py (paper Section 2, Assumption 2) over the compiled core's Network
// (cosim/compiled_core/network.hpp): latency, range and a link forced down over [fault_start,
// fault_stop). Its inputs are the reference's and every UAV's states, one block, then their valid
// flags; its outputs 21 per UAV, as the Python component's rows are.
//
// Not here yet: the loss process (loss_probability, burst_probability > 0), whose draws are numpy's
// generator in the Python component: refused by name, never silently different.
#include "constants.hpp" // NETWORK_SIZE
#include "network.hpp"
#include "slave.hpp"

namespace cosim::fmu
{
  namespace
  {
    class NetworkFmu : public Component
    {
    public:
      NetworkFmu(const Parameters & p, double * u, double * y, double)
        : n_((Index)NETWORK_SIZE[0]), fault_uav_(p.integer("fault_uav")), fault_start_(p.real("fault_start")),
          fault_stop_(p.real("fault_stop"))
      {
        for (const char * key : {"loss_probability", "burst_probability"})
          if (p.real(key) != 0.0)
            throw std::invalid_argument(
              std::string(key) + " = " + std::to_string(p.real(key))
              + ": the native network FMU has no loss process yet (the Python UavNetwork FMU has)");
        const double range = p.real("range");
        const int latency = p.integer("latency_steps");
        if (!(range > 0.0))
          throw std::invalid_argument("range must be > 0, got " + std::to_string(range));
        if (latency < 0)
          throw std::invalid_argument("latency_steps must be >= 0, got " + std::to_string(latency));
        net_ = std::make_unique<Network>(n_, latency, range);
        Rows valid; // (n + 1, 1): the flags after the states' block
        valid.data = u + Parameters::start("valid_0", INPUT), valid.rows = n_ + 1, valid.cols = 1, valid.s0 = 1, valid.s1 = 1;
        net_->bind(contiguous_rows(u, n_ + 1, 18), valid, contiguous_rows(y, n_, 21));
        for (Index i = 0; i < n_; ++i) // the outputs' starts until the first delivery
          y[21 * i + 18] = 1.0, y[21 * i + 20] = 1.0;
      }

      void initialize(double) override { net_->initialize(); }

      void step(double t, double) override
      {
        const bool down = 0 < fault_uav_ && fault_uav_ <= n_ && fault_start_ <= t && t < fault_stop_;
        net_->step_checked(nullptr, down ? fault_uav_ : 0);
      }

    private:
      Index n_;
      int fault_uav_;
      double fault_start_, fault_stop_;
      std::unique_ptr<Network> net_;
    };
  } // namespace

  std::unique_ptr<Component> make_component(const Parameters & p, double * u, double * y, double t0)
  {
    return std::make_unique<NetworkFmu>(p, u, y, t0);
  }
} // namespace cosim::fmu
