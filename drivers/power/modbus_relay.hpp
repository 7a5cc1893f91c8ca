#pragma once
// PowerSwitch over Modbus per docs/icd.md §A: coil 0 = INS power, discrete input 0 = power_good,
// input register 0 = load current in mA. Its own unit id (2 by default on the table's endpoint) and
// its own ModbusClient (one thread at a time; calls bounded by the endpoint's worst_case_call()).
//
// Worked example:
//
//   rig::modbus::ModbusEndpoint link;
//   link.name = "relay"; link.link = rig::modbus::TcpLink{"127.0.0.1", 1502}; link.unit_id = 2;
//   rig::power::ModbusRelay relay(link);
//   if (auto r = relay.connect(); !r) return r.error();
//   relay.set_power(true);
//   auto s = relay.read_status();   // s->on, then s->power_good, s->load_current_ma ~ 350
#include <functional>

#include "drivers/modbus/modbus_client.hpp"
#include "drivers/power/power_switch.hpp"

namespace rig::power {

class ModbusRelay final : public PowerSwitch {
 public:
  explicit ModbusRelay(rig::modbus::ModbusEndpoint endpoint);

  rig::modbus::ModbusClient& client() { return client_; }
  void set_transaction_observer(std::function<void(const rig::modbus::Transaction&)> observer) {
    client_.set_transaction_observer(std::move(observer));
  }

  /// Opens the link and reads the status once (so a wrong unit id fails here).
  Result<void> connect() override;
  void disconnect() override;
  Result<void> set_power(bool on) override;
  Result<PowerStatus> read_status() override;

 private:
  rig::modbus::ModbusClient client_;
};

}  // namespace rig::power
