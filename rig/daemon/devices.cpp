#include "rig/daemon/devices.hpp"

#include <fmt/format.h>

#include "drivers/can/socketcan_bus.hpp"
#include "drivers/can/socketcand_bus.hpp"
#include "drivers/ins/canopen_ins.hpp"
#include "drivers/power/modbus_relay.hpp"
#include "drivers/table/modbus_rate_table.hpp"
#include "drivers/table/table_profile.hpp"
#include "rig/session/session.hpp"

namespace rig::daemon {

std::string modbus_log_line(const std::string& device, const modbus::Transaction& t) {
  std::string values;
  for (std::size_t i = 0; i < t.values.size(); ++i) {
    if (i) values += ',';
    values += std::to_string(t.values[i]);
  }
  std::string outcome = t.ok ? "ok" : "error: " + t.error_text;
  return fmt::format("{} {} unit={} fc={} addr={} count={} values=[{}] {} {}us\n",
                     iso_time(t.started), device, t.unit_id, t.function, t.address, t.count, values,
                     outcome, t.duration.count());
}

Result<std::unique_ptr<table::RateTable>> make_table(const TableConfig& config,
                                                     TransactionSink sink) {
  auto profile = table::TableProfile::load(config.profile.string());
  if (!profile) return profile.error();
  auto t = std::make_unique<table::ModbusRateTable>(*profile, config.endpoint);
  if (sink) {
    std::string name = config.endpoint.name;
    t->set_transaction_observer([sink, name](const modbus::Transaction& tr) { sink(name, tr); });
  }
  return std::unique_ptr<table::RateTable>(std::move(t));
}

std::unique_ptr<power::PowerSwitch> make_relay(const RelayConfig& config, TransactionSink sink) {
  auto r = std::make_unique<power::ModbusRelay>(config.endpoint);
  if (sink) {
    std::string name = config.endpoint.name;
    r->set_transaction_observer([sink, name](const modbus::Transaction& tr) { sink(name, tr); });
  }
  return r;
}

Result<std::unique_ptr<can::CanBus>> make_bus(boost::asio::any_io_executor executor,
                                              const CanConfig& config) {
  if (config.transport == CanConfig::Transport::socketcand) {
    can::SocketcandConfig c;
    c.host = config.host;
    c.port = static_cast<std::uint16_t>(config.port);
    c.bus = config.bus;
    return std::unique_ptr<can::CanBus>(std::make_unique<can::SocketcandBus>(executor, c));
  }
  can::SocketCanConfig c;
  c.interface = config.interface;
  return std::unique_ptr<can::CanBus>(std::make_unique<can::SocketCanBus>(executor, c));
}

std::unique_ptr<ins::Ins> make_ins(boost::asio::any_io_executor executor, can::CanBus& bus,
                                   const InsConfig& config) {
  ins::CanopenInsConfig c;
  c.node_id = static_cast<std::uint8_t>(config.node_id);
  c.sdo_timeout = config.sdo_timeout;
  c.heartbeat_period = config.heartbeat_period;
  c.heartbeat_timeout_factor =
      static_cast<double>(config.heartbeat_timeout.count()) / config.heartbeat_period.count();
  return std::make_unique<ins::CanopenIns>(executor, bus, c);
}

}  // namespace rig::daemon
