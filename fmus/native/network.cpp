// UavNetwork<n> as a native FMU: the range-limited predecessor links of
// cosim/platoon/components/network.py (paper Section 2, Assumption 2) over the compiled core's Network
// (cosim/compiled_core/network.hpp): latency, range and a link forced down over [fault_start,
// fault_stop), and the loss process: each step with a loss probability (loss_probability, or
// burst_probability over [burst_start, burst_stop) where larger) a draw per UAV from the generator the
// Python component draws from (rng.hpp: numpy's default_rng(seed) stream). Its inputs are the
// reference's and every UAV's states, one block, then their valid flags; its outputs 21 per UAV, as
// the Python component's rows are.
#include "constants.hpp" // NETWORK_SIZE
#include "network.hpp"
#include "rng.hpp"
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
          fault_stop_(p.real("fault_stop")), loss_(p.real("loss_probability")), burst_(p.real("burst_probability")),
          burst_start_(p.real("burst_start")), burst_stop_(p.real("burst_stop"))
      {
        const int seed = p.integer("seed");
        if (seed < 0)
          throw std::invalid_argument("seed must be >= 0, got " + std::to_string(seed));
        rng_ = std::make_unique<Pcg64>((std::uint64_t)seed);
        lost_ = std::make_unique<bool[]>(n_);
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
        double loss = loss_;
        if (burst_ > loss && burst_start_ <= t && t < burst_stop_)
          loss = burst_;
        if (loss != 0.0) // n draws, only at a step with a loss probability (NetworkComponent.do_step)
          for (Index i = 0; i < n_; ++i)
            lost_[i] = rng_->random() < loss;
        const bool down = 0 < fault_uav_ && fault_uav_ <= n_ && fault_start_ <= t && t < fault_stop_;
        net_->step_checked(loss != 0.0 ? lost_.get() : nullptr, down ? fault_uav_ : 0);
      }

    private:
      Index n_;
      int fault_uav_;
      double fault_start_, fault_stop_, loss_, burst_, burst_start_, burst_stop_;
      std::unique_ptr<Network> net_;
      std::unique_ptr<Pcg64> rng_;
      std::unique_ptr<bool[]> lost_;
    };
  } // namespace

  std::unique_ptr<Component> make_component(const Parameters & p, double * u, double * y, double t0)
  {
    return std::make_unique<NetworkFmu>(p, u, y, t0);
  }
} // namespace cosim::fmu
