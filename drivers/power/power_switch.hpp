#pragma once
// The switch that powers the INS. One interface; the Modbus relay of docs/icd.md §A (`ModbusRelay`,
// modbus_relay.hpp) implements it. Used from one thread at a time, every call bounded by its
// deadline, like `RateTable`.
//
// Worked example:
//
//   rig::power::ModbusRelay relay(link_config);    // unit id 2 on the table's endpoint
//   if (auto r = relay.connect(); !r) return fail(r.error());
//   relay.set_power(true);
//   auto s = relay.read_status();   // s->on == true, s->power_good once the supply is up,
//                                   // s->load_current_ma ~ inrush, then the steady value
#include <cstdint>

#include "rig/base/result.hpp"

namespace rig::power {

struct PowerStatus {
  bool on = false;          ///< the coil as commanded
  bool power_good = false;  ///< the supply reports its output in range
  std::uint16_t load_current_ma = 0;
};

class PowerSwitch {
 public:
  virtual ~PowerSwitch() = default;
  virtual Result<void> connect() = 0;
  virtual void disconnect() = 0;
  virtual Result<void> set_power(bool on) = 0;
  virtual Result<PowerStatus> read_status() = 0;
};

}  // namespace rig::power
