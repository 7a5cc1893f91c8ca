#include "drivers/power/modbus_relay.hpp"

namespace rig::power {

namespace {
rig::modbus::ModbusEndpoint named(rig::modbus::ModbusEndpoint ep) {
  if (ep.name == rig::modbus::ModbusEndpoint{}.name) ep.name = "INS power relay";
  return ep;
}
}  // namespace

ModbusRelay::ModbusRelay(rig::modbus::ModbusEndpoint endpoint)
    : client_(named(std::move(endpoint))) {}

Result<void> ModbusRelay::connect() {
  if (auto r = client_.connect(); !r) return r;
  if (auto s = read_status(); !s) return s.error();
  return ok();
}

void ModbusRelay::disconnect() {
  client_.close();
}

Result<void> ModbusRelay::set_power(bool on) {
  if (auto r = client_.write_coil(0, on); !r)
    return r.error().context(on ? "switch the INS on" : "switch the INS off");
  return ok();
}

Result<PowerStatus> ModbusRelay::read_status() {
  PowerStatus s;
  auto coil = client_.read_coils(0, 1);
  if (!coil) return coil.error();
  auto good = client_.read_discrete_inputs(0, 1);
  if (!good) return good.error();
  auto current = client_.read_input_registers(0, 1);
  if (!current) return current.error();
  s.on = (*coil)[0];
  s.power_good = (*good)[0];
  s.load_current_ma = (*current)[0];
  return s;
}

}  // namespace rig::power
