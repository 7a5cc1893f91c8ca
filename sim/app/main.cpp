// rig-sim: the simulated rate table, INS power relay and CANopen INS, on the wire protocols of
// docs/icd.md. `rig-sim --config config/sim.yaml`; docs/rig-sim.md describes it and its control
// socket.
#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <csignal>
#include <iostream>

#include "rig/base/version.hpp"
#include "sim/app/sim_app.hpp"

int main(int argc, char** argv) {
  CLI::App cli{"rig-sim: the simulated calibration rig (table, relay, INS) over Modbus and CAN"};
  std::string config_path = "config/sim.yaml";
  std::optional<int> modbus_port, can_port;
  std::optional<std::uint64_t> seed;
  std::string state_dir, control;
  cli.add_option("--config", config_path, "simulator configuration (YAML)");
  cli.add_option("--modbus-port", modbus_port, "Modbus TCP port (0 = a free port, printed)")
      ->check(CLI::Range(0, 65535));
  cli.add_option("--can-port", can_port, "socketcand port (0 = a free port, printed)")
      ->check(CLI::Range(0, 65535));
  cli.add_option("--seed", seed, "seed of the whole simulation (overrides the file)");
  cli.add_option("--state-dir", state_dir,
                 "directory of the INS's non-volatile memory and the control socket");
  cli.add_option("--control", control, "control socket path (default STATE_DIR/control.sock)");
  cli.set_version_flag("--version", std::string(rig::version()));
  CLI11_PARSE(cli, argc, argv);

  auto config = rig::sim::load_sim_app_config(config_path);
  if (!config) {
    std::cerr << "rig-sim: " << config.error().message() << '\n';
    return 2;
  }
  boost::asio::io_context io;
  rig::sim::SimAppOptions options;
  options.state_dir = state_dir;
  options.modbus_port = modbus_port;
  options.can_port = can_port;
  options.seed = seed;
  options.control = control;
  rig::sim::SimApp app(io, std::move(*config), options);
  if (auto r = app.start(); !r) {
    std::cerr << "rig-sim: " << r.error().message() << '\n';
    app.stop();
    return 1;
  }
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int sig) {
    if (ec) return;
    std::cerr << "rig-sim: " << (sig == SIGTERM ? "SIGTERM" : "SIGINT") << ", stopping\n";
    app.stop();
  });
  std::cout << app.ready_line() << std::endl;
  io.run();
  return 0;
}
