#pragma once
// Test helpers: a simulated table + relay served on an ephemeral loopback port, endpoints that
// point at it, and waiting for a condition with a deadline (no fixed sleeps).
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "drivers/modbus/modbus_endpoint.hpp"
#include "sim/table/modbus_sim_server.hpp"

namespace rig::test {

inline std::string source_path(const std::string& relative) {
  return std::string(RIG_SOURCE_DIR) + "/" + relative;
}

/// Polls `condition` until it holds or `timeout` passes; returns whether it held.
inline bool wait_for(const std::function<bool()>& condition,
                     std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return condition();
}

struct SimRig {
  explicit SimRig(rig::sim::SimTableConfig table_config = fast_table(),
                  rig::sim::SimRelayConfig relay_config = {})
      : table(std::move(table_config)),
        relay(relay_config),
        server({.link = rig::modbus::TcpLink{"127.0.0.1", 0}}, table, &relay) {}

  static rig::sim::SimTableConfig fast_table() {
    rig::sim::SimTableConfig c;
    c.settle_time = std::chrono::milliseconds(20);
    return c;
  }

  bool start() { return server.start().ok(); }

  rig::modbus::ModbusEndpoint endpoint(int unit = 1, std::string name = "table") const {
    rig::modbus::ModbusEndpoint ep;
    ep.name = std::move(name);
    ep.link = rig::modbus::TcpLink{"127.0.0.1", server.port()};
    ep.unit_id = unit;
    ep.response_timeout = std::chrono::milliseconds(500);
    ep.attempts = 1;
    ep.backoff_initial = std::chrono::milliseconds(10);
    ep.backoff_max = std::chrono::milliseconds(100);
    return ep;
  }

  rig::sim::SimTable table;
  rig::sim::SimRelay relay;
  rig::sim::ModbusSimServer server;
};

}  // namespace rig::test
