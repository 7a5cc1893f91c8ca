// rig-bench-table: the rig's table-control path (ModbusRateTable over libmodbus) against a Modbus
// server such as rig-sim's. Two figures, printed as one JSON line:
//   - status polls per second: back-to-back `read_status()` (input registers + discrete inputs,
//     what the daemon's worker polls) for `--poll-s` seconds;
//   - command-to-ack latency: `--commands` hold blocks (accepted in any drive state, no motion),
//     each timed from the call until `ack_seq` equals the written seq (what `hold()` returns on).
//
//   rig-bench-table --port 40321 --profile config/tables/generic-3axis.yaml
//   {"polls":1234,"poll_s":2.0,"polls_per_s":617.0,"commands":300,"ack_p50_ms":0.9,...}
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <vector>

#include "drivers/table/modbus_rate_table.hpp"

namespace {

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto i = std::size_t(std::min(double(v.size() - 1), p * double(v.size() - 1) + 0.5));
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"rig-bench-table: status poll rate and command-ack latency of the Modbus table"};
  std::string host = "127.0.0.1", profile_path = "config/tables/generic-3axis.yaml";
  int port = 1502, commands = 300;
  double poll_s = 2;
  cli.add_option("--host", host);
  cli.add_option("--port", port)->required();
  cli.add_option("--profile", profile_path);
  cli.add_option("--poll-s", poll_s, "seconds of status polling")->check(CLI::Range(0.1, 60.0));
  cli.add_option("--commands", commands, "hold commands to time")->check(CLI::Range(1, 100000));
  CLI11_PARSE(cli, argc, argv);

  auto profile = rig::table::TableProfile::load(profile_path);
  if (!profile) {
    std::cerr << "rig-bench-table: " << profile.error().message() << '\n';
    return 1;
  }
  rig::modbus::ModbusEndpoint link;
  link.name = "table";
  link.link = rig::modbus::TcpLink{host, port};
  rig::table::ModbusRateTable table(*profile, link);
  if (auto r = table.connect(); !r) {
    std::cerr << "rig-bench-table: " << r.error().message() << '\n';
    return 1;
  }

  using Clock = std::chrono::steady_clock;
  std::uint64_t polls = 0, poll_errors = 0;
  const auto t0 = Clock::now();
  const auto poll_end =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(poll_s));
  while (Clock::now() < poll_end) {
    if (table.read_status())
      ++polls;
    else
      ++poll_errors;
  }
  const double polled = std::chrono::duration<double>(Clock::now() - t0).count();

  std::vector<double> ack_ms;
  ack_ms.reserve(std::size_t(commands));
  std::uint64_t command_errors = 0;
  const auto commands_end = Clock::now() + std::chrono::seconds(30);
  for (int i = 0; i < commands && Clock::now() < commands_end; ++i) {
    const auto start = Clock::now();
    auto r = table.hold(rig::table::Axis::inner);
    const auto stop = Clock::now();
    if (!r) {
      ++command_errors;
      std::cerr << "rig-bench-table: " << r.error().message() << '\n';
      continue;
    }
    ack_ms.push_back(std::chrono::duration<double>(stop - start).count() * 1e3);
  }
  table.disconnect();
  std::printf(
      "{\"polls\":%llu,\"poll_errors\":%llu,\"poll_s\":%.3f,\"polls_per_s\":%.1f,"
      "\"commands\":%zu,\"command_errors\":%llu,\"ack_p50_ms\":%.3f,\"ack_p99_ms\":%.3f,"
      "\"ack_max_ms\":%.3f}\n",
      static_cast<unsigned long long>(polls), static_cast<unsigned long long>(poll_errors), polled,
      double(polls) / polled, ack_ms.size(), static_cast<unsigned long long>(command_errors),
      percentile(ack_ms, 0.5), percentile(ack_ms, 0.99),
      ack_ms.empty() ? 0.0 : *std::max_element(ack_ms.begin(), ack_ms.end()));
  return 0;
}
