#pragma once
// How a rigctl subcommand reports its outcome to main(): the callbacks set the exit code.
//
// Exit codes of rigctl:
//   0  success
//   2  usage or bad input: exactly one line on stderr naming the argument and what is wrong
//   3  internal error (an exception reached main), with a message
// Other command groups (daemon client commands, ...) use the same holder and codes.
//
// Worked example (inside a command group's add_*_commands):
//
//   sub->callback([&status] {
//     if (bad) return status.usage_error("--pose: pitch 95 is outside [-90, 90]");
//     std::cout << ...;   // status.exit_code stays 0
//   });
#include <iostream>
#include <string>

namespace rig::cli {

struct CommandStatus {
  int exit_code = 0;
  /// Prints "rigctl: <message>" on one line to stderr and sets exit code 2.
  void usage_error(const std::string& message) {
    std::cerr << "rigctl: " << message << '\n';
    exit_code = 2;
  }
};

}  // namespace rig::cli
