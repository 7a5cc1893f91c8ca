#include "sim/table/sim_relay.hpp"

#include "rig/base/yaml_input.hpp"

namespace rig::sim {

SimRelay::SimRelay(SimRelayConfig config, const SimClock& clock)
    : config_(config), clock_(clock), on_(config.initially_on), switched_on_(clock.now()) {}

void SimRelay::write_coil(bool on) {
  std::lock_guard lock(mutex_);
  if (on && !on_) switched_on_ = clock_.now();
  on_ = on;
}

bool SimRelay::coil() const {
  std::lock_guard lock(mutex_);
  return on_;
}

bool SimRelay::power_good() const {
  std::lock_guard lock(mutex_);
  return on_ && !supply_fault_ && clock_.now() - switched_on_ >= config_.power_good_delay;
}

std::uint16_t SimRelay::load_current_ma() const {
  std::lock_guard lock(mutex_);
  if (!on_ || supply_fault_) return 0;
  return clock_.now() - switched_on_ < config_.inrush_duration ? config_.inrush_ma
                                                               : config_.steady_ma;
}

void SimRelay::set_supply_fault(bool fault) {
  std::lock_guard lock(mutex_);
  if (!fault && supply_fault_) switched_on_ = clock_.now();
  supply_fault_ = fault;
}

Result<SimRelayConfig> load_sim_relay_config(const YAML::Node& node, std::string_view file) {
  SimRelayConfig c;
  if (!node) return c;
  yamlcfg::Section s(node, file, "relay");
  if (auto r =
          s.only({"power_good_delay_ms", "inrush_ms", "inrush_ma", "steady_ma", "initially_on"});
      !r)
    return r.error();
  auto delay = s.get<int>("power_good_delay_ms", int(c.power_good_delay.count()));
  auto inrush_ms = s.get<int>("inrush_ms", int(c.inrush_duration.count()));
  auto inrush = s.get<int>("inrush_ma", c.inrush_ma);
  auto steady = s.get<int>("steady_ma", c.steady_ma);
  auto on = s.get<bool>("initially_on", c.initially_on);
  for (const Result<int>* r : {&delay, &inrush_ms, &inrush, &steady})
    if (!*r) return r->error();
  if (!on) return on.error();
  if (*delay < 0 || *inrush_ms < 0) return s.error("durations must not be negative");
  if (*inrush < 0 || *inrush > 65535 || *steady < 0 || *steady > 65535)
    return s.error("currents must be 0..65535 mA");
  c.power_good_delay = std::chrono::milliseconds(*delay);
  c.inrush_duration = std::chrono::milliseconds(*inrush_ms);
  c.inrush_ma = std::uint16_t(*inrush);
  c.steady_ma = std::uint16_t(*steady);
  c.initially_on = *on;
  return c;
}

}  // namespace rig::sim
