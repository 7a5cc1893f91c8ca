#pragma once
// The concrete devices a configuration names, behind their interfaces: the Modbus table and
// relay (with their transaction observers feeding the session's modbus.log), the CAN bus
// backend, the CANopen INS, and the candump line the session's can.log records.
//
//   auto table = rig::daemon::make_table(cfg, [&](const std::string& line) { log(line); });
//   auto bus = rig::daemon::make_bus(io.get_executor(), cfg.can);
//   auto ins = rig::daemon::make_ins(io.get_executor(), *bus, cfg.ins);
#include <boost/asio/any_io_executor.hpp>
#include <functional>
#include <memory>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "drivers/ins/ins.hpp"
#include "drivers/modbus/modbus_client.hpp"
#include "drivers/power/power_switch.hpp"
#include "drivers/table/rate_table.hpp"
#include "rig/config/config.hpp"

namespace rig::daemon {

using config::CanConfig;  // the configuration's words (rig/config)
using config::InsConfig;
using config::RelayConfig;
using config::TableConfig;

/// One modbus.log line: "2026-12-13T00:47:25.123Z table unit=1 fc=4 addr=0 count=48
/// values=[...] ok 812us" (or "error: <text>").
std::string modbus_log_line(const std::string& device, const modbus::Transaction& t);

using TransactionSink = std::function<void(const std::string& device, const modbus::Transaction&)>;

Result<std::unique_ptr<table::RateTable>> make_table(const TableConfig& config,
                                                     TransactionSink sink);
std::unique_ptr<power::PowerSwitch> make_relay(const RelayConfig& config, TransactionSink sink);
Result<std::unique_ptr<can::CanBus>> make_bus(boost::asio::any_io_executor executor,
                                              const CanConfig& config);
std::unique_ptr<ins::Ins> make_ins(boost::asio::any_io_executor executor, can::CanBus& bus,
                                   const InsConfig& config);

}  // namespace rig::daemon
