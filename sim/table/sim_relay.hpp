#pragma once
// The simulated INS power relay of docs/icd.md §A (coil 0 = power, discrete input 0 = power_good,
// input register 0 = load current in mA). Switching on: the supply reports power_good after
// `power_good_delay`; the load draws `inrush_ma` for `inrush_duration`, then `steady_ma`.
// Off: no current, no power_good. A supply fault (fault injection) drops the output: no
// power_good, no current, the INS unpowered, until cleared.
//
// Configuration, the `relay:` section of config/sim.yaml (every key optional):
//
//   relay:
//     power_good_delay_ms: 100
//     inrush_ms: 50
//     inrush_ma: 1200
//     steady_ma: 350
//     initially_on: false
//
// Worked example:
//
//   rig::sim::ManualClock clock;
//   rig::sim::SimRelay relay({}, clock);
//   relay.write_coil(true);
//   relay.load_current_ma();          // 1200 (inrush)
//   clock.advance(std::chrono::milliseconds(200));
//   relay.power_good();               // true; load_current_ma() == 350; ins_powered() == true
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string_view>

#include "rig/base/result.hpp"
#include "sim/table/sim_clock.hpp"
#include "sim/world/rig_world.hpp"

namespace rig::sim {

struct SimRelayConfig {
  std::chrono::milliseconds power_good_delay{100};
  std::chrono::milliseconds inrush_duration{50};
  std::uint16_t inrush_ma = 1200;
  std::uint16_t steady_ma = 350;
  bool initially_on = false;
};

/// Reads the `relay:` section (see above); unknown keys and wrong types are errors with file:line.
Result<SimRelayConfig> load_sim_relay_config(const YAML::Node& section, std::string_view file);

class SimRelay final : public InsPowerLine {
 public:
  explicit SimRelay(SimRelayConfig config = {}, const SimClock& clock = SteadyClock::instance());

  void write_coil(bool on);
  bool coil() const;
  bool power_good() const;
  std::uint16_t load_current_ma() const;
  /// Fault injection: the supply drops its output while set.
  void set_supply_fault(bool fault);

  /// The INS has power: coil on, supply up (power_good), no supply fault.
  bool ins_powered() const override { return power_good(); }

 private:
  SimRelayConfig config_;
  const SimClock& clock_;
  mutable std::mutex mutex_;
  bool on_ = false;
  bool supply_fault_ = false;
  SimClock::time_point switched_on_{};
};

}  // namespace rig::sim
