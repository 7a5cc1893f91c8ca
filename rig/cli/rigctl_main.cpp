// rigctl: the rig's command-line client and offline calculator.
// Command groups register themselves on the app; adding one is one line below.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <string>

#include "rig/base/version.hpp"
#include "rig/cli/command_status.hpp"
#include "rig/cli/daemon_commands.hpp"
#include "rig/cli/history_command.hpp"
#include "rig/cli/offline_commands.hpp"
#include "rig/cli/replay_command.hpp"
#include "rig/cli/report_command.hpp"

int main(int argc, char** argv) {
  try {
    CLI::App app{"rigctl: rig client and offline misalignment calculator", "rigctl"};
    app.set_version_flag("--version", std::string(rig::version()));
    rig::cli::CommandStatus status;
    rig::cli::add_offline_commands(app, status);
    rig::cli::add_daemon_commands(app, status);
    rig::cli::add_replay_command(app, status);
    rig::cli::add_report_command(app, status);
    rig::cli::add_history_command(app, status);
    try {
      app.parse(argc, argv);
    } catch (const CLI::Success& e) {
      return app.exit(e);  // --help, --version
    } catch (const CLI::ParseError& e) {
      status.usage_error(e.what());
    }
    if (status.exit_code == 0 && app.get_subcommands().empty())
      status.usage_error("give a command (see rigctl --help)");
    return status.exit_code;
  } catch (const std::exception& e) {
    std::cerr << "rigctl: internal error: " << e.what() << '\n';
    return 3;
  } catch (...) {
    std::cerr << "rigctl: internal error: unknown exception\n";
    return 3;
  }
}
