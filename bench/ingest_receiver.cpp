// rig-bench-receiver: the rig's attitude path through its libraries, as rigd wires it: a
// SocketcandBus joined to the simulator's virtual bus, a CanopenIns decoding the stream, a
// CandumpWriter recording every frame, and a CaptureAccumulator taking every sample (a capture).
// It prints "ready" once the bus is open (frames sent after that reach it), and when it is done
// (`--expect` samples seen, `--idle-ms` of silence after the first sample, `--max-s`, or
// SIGTERM/SIGINT) one JSON line with what it received, decoded and recorded, and the CPU time
// (user + system, every thread) it used from "ready" to the end.
//
// Samples come from rig-bench-blaster, whose roll carries the sample index in micro-degrees:
// `index_gaps` counts samples that never arrived, `--times FILE` writes "index t_ns" per sample
// (steady clock when the INS driver published it) for the latency figure.
//
//   rig-bench-receiver --port 40322 --log /tmp/can.log --expect 50000
//   ready
//   {"samples":50000,"index_gaps":0,"counter_gaps":0,"dropped":0,"rx_frames":200020,...}
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "drivers/can/candump_log.hpp"
#include "drivers/can/socketcand_bus.hpp"
#include "drivers/ins/canopen_ins.hpp"
#include "rig/math/capture_stats.hpp"

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t ns(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         double(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

long rss_kb() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      long kb = 0;
      in >> kb;
      return kb;
    }
    std::getline(in, key);
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"rig-bench-receiver: receive, decode and record the INS stream via the rig's libs"};
  std::string host = "127.0.0.1", bus_name = "vcan0", log_path = "/tmp/rig-bench-can.log";
  std::string times_path;
  int port = 29536, node = 0x10;
  std::uint64_t expect = 0;
  int idle_ms = 1000;
  double max_s = 60;
  cli.add_option("--host", host);
  cli.add_option("--port", port)->required();
  cli.add_option("--bus", bus_name);
  cli.add_option("--node", node)->check(CLI::Range(1, 127));
  cli.add_option("--log", log_path, "candump log to record into");
  cli.add_option("--expect", expect, "stop after this many samples (0: no limit)");
  cli.add_option("--idle-ms", idle_ms, "stop after this much silence following the first sample");
  cli.add_option("--max-s", max_s, "stop after this long in any case")
      ->check(CLI::Range(0.1, 600.0));
  cli.add_option("--times", times_path, "write 'index t_ns' per published sample");
  CLI11_PARSE(cli, argc, argv);

  boost::asio::io_context io;
  rig::can::SocketcandBus bus(io.get_executor(),
                              {.host = host, .port = std::uint16_t(port), .bus = bus_name});
  auto log = rig::can::CandumpWriter::create(log_path);
  if (!log) {
    std::cerr << "rig-bench-receiver: " << log.error().message() << '\n';
    return 1;
  }
  (*log)->attach(bus);
  rig::ins::CanopenIns ins(io.get_executor(), bus, {.node_id = std::uint8_t(node)});
  rig::math::CaptureAccumulator capture;

  std::uint64_t samples = 0, index_gaps = 0, out_of_order = 0;
  std::int64_t next_index = 0;
  std::int64_t t_first = 0, t_last = 0;
  std::vector<std::pair<std::int64_t, std::int64_t>> published;
  if (!times_path.empty()) published.reserve(expect ? expect : 100000);
  auto last_sample_at = Clock::now();
  const auto started = Clock::now();
  bool finished = false;
  boost::asio::steady_timer check(io);
  std::function<void()> arm;  // the end check, below
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  auto finish = [&] {
    if (finished) return;
    finished = true;
    check.cancel();
    signals.cancel();
    ins.stop();
    bus.close();
  };

  ins.add_sample_listener([&](const rig::ins::AttitudeSample& s) {
    const auto now = Clock::now();
    const auto index = std::int64_t(std::llround(s.roll_deg * 1e6));
    if (index > next_index)
      index_gaps += std::uint64_t(index - next_index);
    else if (index < next_index)
      ++out_of_order;
    next_index = index + 1;
    if (samples == 0) t_first = ns(now);
    t_last = ns(now);
    ++samples;
    last_sample_at = now;
    if (samples == 1 && !finished) arm();  // from the time limit to the silence deadline
    (void)capture.add(s.attitude);
    if (!times_path.empty()) published.emplace_back(index, ns(now));
    if (expect && samples >= expect) finish();
  });
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) finish();
  });
  // The end check wakes at the next moment it could end the run (silence after the last sample,
  // or the time limit), not periodically: rigd has no such timer, and the Python baseline's recv
  // timeout only fires when the bus is silent.
  const auto idle = std::chrono::milliseconds(idle_ms);
  const auto limit =
      started + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(max_s));
  arm = [&] {
    check.expires_at(samples > 0 ? std::min(last_sample_at + idle, limit) : limit);
    check.async_wait([&](const boost::system::error_code& ec) {
      if (ec) return;
      const auto now = Clock::now();
      if ((samples > 0 && now - last_sample_at >= idle) || now >= limit) return finish();
      arm();
    });
  };
  bool open_failed = false;
  double cpu_at_ready = 0;
  bus.open([&](rig::Result<void> r) {
    if (!r) {
      std::cerr << "rig-bench-receiver: " << r.error().message() << '\n';
      open_failed = true;
      return finish();
    }
    ins.start();
    cpu_at_ready = cpu_seconds();
    std::cout << "ready" << std::endl;
    arm();
  });
  io.run();
  if (open_failed) return 1;
  const double cpu_s = cpu_seconds() - cpu_at_ready;

  const auto counters = bus.counters();
  const auto ins_counters = ins.counters();
  const auto recorded = (*log)->frames();
  auto closed = (*log)->close();
  if (!closed) std::cerr << "rig-bench-receiver: " << closed.error().message() << '\n';
  const auto stats = capture.finish();

  if (!times_path.empty()) {
    std::FILE* out = std::fopen(times_path.c_str(), "w");
    if (out) {
      for (const auto& [index, t] : published)
        std::fprintf(out, "%lld %lld\n", static_cast<long long>(index), static_cast<long long>(t));
      std::fclose(out);
    }
  }
  std::printf(
      "{\"samples\":%llu,\"index_gaps\":%llu,\"out_of_order\":%llu,\"counter_gaps\":%llu,"
      "\"dropped\":%llu,\"rx_frames\":%llu,\"tx_frames\":%llu,\"rx_dropped\":%llu,"
      "\"recorded_frames\":%llu,\"log_ok\":%s,\"capture_samples\":%zu,\"t_first_ns\":%lld,"
      "\"t_last_ns\":%lld,\"rss_kb\":%ld,\"cpu_s\":%.6f}\n",
      static_cast<unsigned long long>(samples), static_cast<unsigned long long>(index_gaps),
      static_cast<unsigned long long>(out_of_order),
      static_cast<unsigned long long>(ins_counters.counter_gaps),
      static_cast<unsigned long long>(ins_counters.samples_dropped),
      static_cast<unsigned long long>(counters.rx_frames),
      static_cast<unsigned long long>(counters.tx_frames),
      static_cast<unsigned long long>(counters.rx_dropped),
      static_cast<unsigned long long>(recorded), closed ? "true" : "false",
      stats ? stats->count : std::size_t(0), static_cast<long long>(t_first),
      static_cast<long long>(t_last), rss_kb(), cpu_s);
  return 0;
}
