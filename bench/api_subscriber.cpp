// rig-bench-subscriber: a control-API subscriber of rigd's `attitude` stream (docs/icd.md §E), for
// the latency figure through the daemon. It subscribes, prints "ready", and writes "index t_ns" per
// notification to `--times` (the steady-clock time at which the notification was parsed; the
// index is the roll of rig-bench-blaster's samples in micro-degrees), until `--expect`
// notifications, `--idle-ms` of silence after the first, or `--max-s`. Then one JSON line.
//
// It is C++ through the rig's own client (rig/api/client.hpp) so that the figure measures rigd,
// not the scheduling of an interpreter sharing the two cores with the simulator and the sender.
// With `--ws host:port` it is a dashboard client instead: the same over rigd's WebSocket /ws
// (Boost.Beast), where one message may carry several notification lines. `--max-rate-hz`
// subscribes with that rate limit.
//
//   rig-bench-subscriber --socket /tmp/rigd.sock --times /tmp/rx --expect 1000
//   rig-bench-subscriber --ws 127.0.0.1:8080 --times /tmp/rx --expect 1000
//   ready
//   {"notifications":1000,"dropped":0}
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#define BOOST_BEAST_USE_STD_STRING_VIEW 1
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "rig/api/client.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using Seen = std::vector<std::pair<long long, long long>>;

// Writes each notification's index and arrival time (ns) to `times_path`, prints the counts.
int report(const std::string& times_path, const Seen& seen, std::uint64_t dropped) {
  if (std::FILE* out = std::fopen(times_path.c_str(), "w")) {
    for (const auto& [index, t] : seen)
      std::fprintf(out, "%lld %lld\n", index, t);
    std::fclose(out);
  }
  std::printf("{\"notifications\":%zu,\"dropped\":%llu}\n", seen.size(),
              static_cast<unsigned long long>(dropped));
  return 0;
}

long long ns(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

/// The dashboard's way in: subscribe over the WebSocket, then time each attitude line.
int run_ws(const std::string& where, double max_rate_hz, std::uint64_t expect, int idle_ms,
           double max_s, Seen& seen, std::uint64_t& dropped) {
  namespace asio = boost::asio;
  namespace beast = boost::beast;
  namespace websocket = beast::websocket;
  using tcp = asio::ip::tcp;
  using nlohmann::json;
  auto colon = where.rfind(':');
  if (colon == std::string::npos) {
    std::cerr << "rig-bench-subscriber: --ws wants host:port\n";
    return 2;
  }
  asio::io_context io;
  websocket::stream<beast::tcp_stream> ws(io);
  beast::flat_buffer buffer;
  try {
    tcp::resolver resolver(io);
    beast::get_lowest_layer(ws).connect(
        resolver.resolve(where.substr(0, colon), where.substr(colon + 1)));
    beast::get_lowest_layer(ws).socket().set_option(tcp::no_delay(true));
    ws.handshake(where, "/ws");
    json sub = {{"jsonrpc", "2.0"},
                {"id", 1},
                {"method", "subscribe"},
                {"params", {{"streams", {"attitude"}}}}};
    if (max_rate_hz > 0) sub["params"]["max_rate_hz"] = max_rate_hz;
    ws.write(asio::buffer(sub.dump()));
    for (bool answered = false; !answered;) {
      buffer.consume(buffer.size());
      ws.read(buffer);
      std::string_view text(static_cast<const char*>(buffer.cdata().data()), buffer.size());
      if (text.find("\"error\"") != std::string_view::npos) {
        std::cerr << "rig-bench-subscriber: subscribe: " << text << '\n';
        return 1;
      }
      answered = text.find("\"id\":1") != std::string_view::npos;
    }
  } catch (const std::exception& e) {
    std::cerr << "rig-bench-subscriber: " << where << ": " << e.what() << '\n';
    return 1;
  }
  std::cout << "ready" << std::endl;

  const auto limit = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(max_s));
  auto last = Clock::now();
  bool finished = false;
  std::function<void()> read = [&] {
    buffer.consume(buffer.size());
    ws.async_read(buffer, [&](beast::error_code ec, std::size_t) {
      if (ec) {
        finished = true;
        return;
      }
      const auto now = Clock::now();
      std::string_view text(static_cast<const char*>(buffer.cdata().data()), buffer.size());
      while (!text.empty()) {
        auto nl = text.find('\n');
        auto line = text.substr(0, nl);
        text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
        if (line.empty()) continue;
        auto j = json::parse(line, nullptr, false);
        if (!j.is_object()) continue;
        const std::string method = j.value("method", "");
        if (method == "dropped") dropped = j["params"].value("dropped", std::uint64_t(0));
        if (method != "attitude") continue;
        last = now;
        seen.emplace_back(std::llround(j["params"].value("roll", 0.0) * 1e6), ns(now));
      }
      if (expect && seen.size() >= expect) {
        finished = true;
        beast::get_lowest_layer(ws).close();
        return;
      }
      read();
    });
  };
  asio::steady_timer tick(io);
  std::function<void()> watch = [&] {
    tick.expires_after(std::chrono::milliseconds(50));
    tick.async_wait([&](beast::error_code) {
      if (finished) return;
      const auto now = Clock::now();
      if (now >= limit || (!seen.empty() && now - last >= std::chrono::milliseconds(idle_ms))) {
        finished = true;
        beast::get_lowest_layer(ws).close();
        return;
      }
      watch();
    });
  };
  read();
  watch();
  io.run();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"rig-bench-subscriber: time rigd's attitude notifications"};
  std::string socket_path, times_path;
  std::uint64_t expect = 0;
  int idle_ms = 2000;
  double max_s = 60;
  std::string ws;
  double max_rate_hz = 0;
  auto* sock = cli.add_option("--socket", socket_path, "rigd's control socket");
  auto* web = cli.add_option("--ws", ws, "rigd's dashboard host:port instead (WebSocket /ws)");
  sock->excludes(web);
  cli.add_option("--max-rate-hz", max_rate_hz, "subscribe with this max_rate_hz (0: every one)");
  cli.add_option("--times", times_path, "write 'index t_ns' per notification")->required();
  cli.add_option("--expect", expect, "stop after this many notifications (0: no limit)");
  cli.add_option("--idle-ms", idle_ms, "stop after this much silence following the first");
  cli.add_option("--max-s", max_s, "stop after this long in any case")
      ->check(CLI::Range(0.1, 600.0));
  CLI11_PARSE(cli, argc, argv);
  if (socket_path.empty() && ws.empty()) {
    std::cerr << "rig-bench-subscriber: give --socket or --ws\n";
    return 2;
  }
  if (!ws.empty()) {
    Seen seen;
    std::uint64_t dropped = 0;
    if (int rc = run_ws(ws, max_rate_hz, expect, idle_ms, max_s, seen, dropped); rc != 0) return rc;
    return report(times_path, seen, dropped);
  }
  auto client = rig::api::Client::connect(socket_path);
  if (!client) {
    std::cerr << "rig-bench-subscriber: " << client.error().message() << '\n';
    return 1;
  }
  nlohmann::json params = {{"streams", {"attitude"}}};
  if (max_rate_hz > 0) params["max_rate_hz"] = max_rate_hz;
  auto subscribed = client->call("subscribe", params);
  if (!subscribed) {
    std::cerr << "rig-bench-subscriber: subscribe: " << subscribed.error().message() << '\n';
    return 1;
  }
  std::cout << "ready" << std::endl;

  Seen seen;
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
    seen.emplace_back(index, ns(now));
  }
  return report(times_path, seen, dropped);
}
