#pragma once
// The configuration of `rig-sim` (config/sim.yaml). Every section and key is optional; absent
// ones take the defaults below. Unknown keys and wrong types are errors with file:line.
//
//   seed: 1                  # one seed for the whole simulation (bus faults, INS biases, noise);
//                            # the INS uses `ins.seed` if set there, else this one
//   modbus:                  # the table controller and the INS relay (docs/icd.md §A)
//     host: 127.0.0.1        # address to bind
//     port: 1502             # 0 = pick a free port (printed in the ready line)
//     table_unit: 1
//     relay_unit: 2
//   can:                     # the INS's bus (docs/icd.md §B, §C)
//     transport: socketcand  # socketcand: a virtual bus served over TCP (host, port, bus);
//                            # socketcan: the INS on the kernel interface `interface`
//     host: 127.0.0.1
//     port: 29536            # 0 = pick a free port
//     bus: vcan0             # the bus name clients open
//     interface: vcan0       # socketcan only
//   table: {...}             # sim/table/sim_table.hpp  (SimTableConfig)
//   relay: {...}             # sim/table/sim_relay.hpp  (SimRelayConfig)
//   ins: {...}               # sim/ins/sim_ins_config.hpp (SimInsConfig)
//
// Worked example:
//
//   auto config = rig::sim::load_sim_app_config("config/sim.yaml");
//   if (!config) { std::cerr << config.error().message() << '\n'; return 2; }
//   // "config/sim.yaml:7: can: transport must be socketcand or socketcan, got 'tcp'"
//   config->modbus.port;   // 1502
#include <cstdint>
#include <filesystem>
#include <string>

#include "rig/base/result.hpp"
#include "sim/ins/sim_ins_config.hpp"
#include "sim/table/sim_relay.hpp"
#include "sim/table/sim_table.hpp"

namespace rig::sim {

struct SimModbusSection {
  std::string host = "127.0.0.1";
  int port = 1502;
  int table_unit = 1;
  int relay_unit = 2;
};

struct SimCanSection {
  enum class Transport { socketcand, socketcan };
  Transport transport = Transport::socketcand;
  std::string host = "127.0.0.1";
  int port = 29536;
  std::string bus = "vcan0";
  std::string interface = "vcan0";
};

struct SimAppConfig {
  std::uint64_t seed = 1;
  bool ins_seed_set = false;  ///< `ins.seed` given explicitly (then `seed` does not override it)
  SimModbusSection modbus;
  SimCanSection can;
  SimTableConfig table;
  SimRelayConfig relay;
  SimInsConfig ins;
};

/// Reads a YAML document (already parsed); `file` names it in messages.
Result<SimAppConfig> parse_sim_app_config(const YAML::Node& root, std::string_view file);
/// Reads and parses the file. Errors: missing file (Errc::not_found), YAML syntax with line.
Result<SimAppConfig> load_sim_app_config(const std::filesystem::path& path);

}  // namespace rig::sim
