// rig-bench-subscriber: a control-API subscriber of rigd's `attitude` stream (docs/icd.md §E), for
// the latency figure through the daemon. It subscribes, prints "ready", and writes "index t_ns" per
// notification to `--times` (the steady-clock time at which the notification was parsed; the
// index is the roll of rig-bench-blaster's samples in micro-degrees), until `--expect`
// notifications, `--idle-ms` of silence after the first, or `--max-s`. Then one JSON line.
//
// It is C++ through the rig's own client (rig/api/client.hpp) so that the figure measures rigd,
// not the scheduling of an interpreter sharing the two cores with the simulator and the sender.
//
//   rig-bench-subscriber --socket /tmp/rigd.sock --times /tmp/rx --expect 1000
//   ready
//   {"notifications":1000,"dropped":0}
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "rig/api/client.hpp"

int main(int argc, char** argv) {
  CLI::App cli{"rig-bench-subscriber: time rigd's attitude notifications"};
  std::string socket_path, times_path;
  std::uint64_t expect = 0;
  int idle_ms = 2000;
  double max_s = 60;
  cli.add_option("--socket", socket_path, "rigd's control socket")->required();
  cli.add_option("--times", times_path, "write 'index t_ns' per notification")->required();
  cli.add_option("--expect", expect, "stop after this many notifications (0: no limit)");
  cli.add_option("--idle-ms", idle_ms, "stop after this much silence following the first");
  cli.add_option("--max-s", max_s, "stop after this long in any case")
      ->check(CLI::Range(0.1, 600.0));
  CLI11_PARSE(cli, argc, argv);

  using Clock = std::chrono::steady_clock;
  auto client = rig::api::Client::connect(socket_path);
  if (!client) {
    std::cerr << "rig-bench-subscriber: " << client.error().message() << '\n';
    return 1;
  }
  auto subscribed = client->call("subscribe", {{"streams", {"attitude"}}});
  if (!subscribed) {
    std::cerr << "rig-bench-subscriber: subscribe: " << subscribed.error().message() << '\n';
    return 1;
  }
  std::cout << "ready" << std::endl;

  std::vector<std::pair<long long, long long>> seen;
  seen.reserve(expect ? expect : 100000);
  std::uint64_t dropped = 0;
  const auto limit = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(max_s));
  auto last = Clock::now();
  while (Clock::now() < limit && !(expect && seen.size() >= expect)) {
    auto n = client->next_notification(std::chrono::milliseconds(50));
    if (!n) {
      std::cerr << "rig-bench-subscriber: " << n.error().message() << '\n';
      break;
    }
    const auto now = Clock::now();
    if (!*n) {
      if (!seen.empty() && now - last >= std::chrono::milliseconds(idle_ms)) break;
      continue;
    }
    if ((*n)->method == "dropped") dropped = (*n)->params.value("dropped", std::uint64_t(0));
    if ((*n)->method != "attitude") continue;
    last = now;
    const auto index = std::llround((*n)->params.value("roll", 0.0) * 1e6);
    seen.emplace_back(
        index,
        std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count());
  }
  if (std::FILE* out = std::fopen(times_path.c_str(), "w")) {
    for (const auto& [index, t] : seen)
      std::fprintf(out, "%lld %lld\n", index, t);
    std::fclose(out);
  }
  std::printf("{\"notifications\":%zu,\"dropped\":%llu}\n", seen.size(),
              static_cast<unsigned long long>(dropped));
  return 0;
}
