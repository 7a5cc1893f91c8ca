// Fuzz target: the control API's line -> response path, through real servers on Unix sockets in
// a temporary directory, their event loop run by the fuzzing thread.
//
// Input: bytes a client sends; they are split into lines by the server as usual, and a final
// request with id "fuzz-end" marks the end. Each input is sent to two servers:
//   - rigd's own: a real rig::daemon::Daemon with every method of its table registered (the
//     real dispatch, schemas and handlers), its devices configured on closed local ports so
//     that every handler answers at once with the error a missing device gives;
//   - a bare api::Server with tight limits (256-byte lines, a 4-message queue) whose handlers
//     answer asynchronously, never, twice, by throwing, or by publishing.
// Invariants:
//   - the server never crashes, and answers the end marker unless it closed the connection
//     because a line was too long;
//   - every line it sends is strict JSON (valid UTF-8): a JSON-RPC 2.0 response with an id and
//     exactly one of result and error (code: integer, message: non-empty string), a batch of
//     them, or a notification; unparsable lines get -32700;
//   - no more answers than requests; after the client disconnects the server forgets it and
//     motion is free again.
#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>
#include <chrono>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "rig/api/server.hpp"
#include "rig/config/config.hpp"
#include "rig/daemon/daemon.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace asio = boost::asio;
namespace api = rig::api;
using json = nlohmann::json;
using rig::fuzz::printable;

namespace {

constexpr const char* kEnd =
    R"({"jsonrpc":"2.0","id":"fuzz-end","method":"hello","params":{"name":"end"}})";

void register_methods(api::Server& server, asio::io_context& io) {
  using api::Param;
  server.add_stream("attitude");
  server.add_stream("events");
  server.add_method(
      {.name = "echo",
       .params = {Param::string("text"), Param::number("n"), Param::values("set")},
       .handler = api::sync(
           [](const json& p, const api::ClientInfo&) -> rig::Result<json> { return p; })});
  server.add_method({.name = "capture",
                     .access = api::Access::motion,
                     .params = {Param::string("name", 64), Param::boolean("enabled"),
                                Param::object("pose", {Param::number("roll").required()})},
                     .handler = [&io](const json& p, const api::ClientInfo&, api::Reply reply) {
                       asio::post(io, [reply, n = p.value("name", "c")]() mutable {
                         reply.result({{"name", n}});
                       });
                     }});
  server.add_method(
      {.name = "forget", .handler = [](const json&, const api::ClientInfo&, api::Reply) {}});
  server.add_method(
      {.name = "twice", .handler = [](const json&, const api::ClientInfo&, api::Reply reply) {
         reply.result(1);
         reply.fail(rig::Error(rig::Errc::busy, "second answer"));
       }});
  server.add_method(
      {.name = "throws", .handler = [](const json& p, const api::ClientInfo&, api::Reply) {
         throw std::runtime_error("handler failed on " + api::describe(p));
       }});
  server.add_method(
      {.name = "publish",
       .params = {Param::integer("count", {.min = 0, .max = 64}).required()},
       .handler = api::sync([&server](const json& p, const api::ClientInfo&) -> rig::Result<json> {
         std::size_t sent = 0;
         for (int i = 0; i < p["count"].get<int>(); ++i)
           sent += server.publish("attitude", {{"i", i}});
         return json{{"sent", sent}};
       })});
  server.add_method(
      {.name = "fail",
       .params = {Param::integer("code", {.min = 0, .max = 20}).required()},
       .handler = api::sync([](const json& p, const api::ClientInfo&) -> rig::Result<json> {
         return rig::Error(static_cast<rig::Errc>(p["code"].get<int>()), "asked to fail");
       })});
}

// rigd's configuration for the fuzzer: every device on a closed local port, short timeouts.
std::string daemon_config(const std::string& dir) {
  return fmt::format(R"(table:
  profile: {0}/config/tables/generic-3axis.yaml
  endpoint: {{name: table, tcp: {{host: 127.0.0.1, port: 9}}, unit_id: 1, response_timeout_ms: 20, attempts: 1}}
  watchdog_ms: 1000
  heartbeat_ms: 200
  poll_ms: 100
  move: {{speed_dps: 30, accel_dps2: 30}}
  survey: {{base_azimuth_deg: 0, base_tilt_roll_deg: 0, base_tilt_pitch_deg: 0}}
relay:
  endpoint: {{name: relay, tcp: {{host: 127.0.0.1, port: 9}}, unit_id: 2, response_timeout_ms: 20, attempts: 1}}
can: {{transport: socketcand, host: 127.0.0.1, port: 9, bus: vcan0}}
ins: {{node_id: 0x10, sdo_timeout_ms: 20, heartbeat_period_ms: 100, heartbeat_timeout_ms: 350}}
limits:
  inner: {{travel_deg: continuous, max_rate_dps: 60, max_accel_dps2: 60}}
  middle: {{travel_deg: [-95, 95], max_rate_dps: 60, max_accel_dps2: 60}}
  outer: {{travel_deg: continuous, max_rate_dps: 60, max_accel_dps2: 60}}
  misalignment_limit_deg: 1.0
sensor: {{accel_bias_ug: 100, gyro_bias_dph: 0.01, attitude_noise_deg: 0.002, latitude_deg: 35, sample_rate_hz: 100, table_pose_sigma_deg: 0.003}}
api: {{socket: {1}/rigd.sock, mode: "0660"}}
sessions: {{dir: {1}/sessions}}
)",
                     RIG_SOURCE_DIR, dir);
}

struct Rig {
  std::string dir;
  asio::io_context io;
  std::unique_ptr<rig::daemon::Daemon> daemon;
  std::unique_ptr<api::Server> tight;

  Rig() {
    ::signal(SIGPIPE, SIG_IGN);
    spdlog::set_level(spdlog::level::off);  // one connection per input: keep the log quiet
    std::string tmpl = (std::filesystem::temp_directory_path() / "rig-api-fuzz-XXXXXX").string();
    FUZZ_CHECK(::mkdtemp(tmpl.data()) != nullptr);
    dir = tmpl;
    auto config = rig::config::parse_config(daemon_config(dir), dir + "/rig.yaml");
    FUZZ_CHECK(config.ok(), config ? std::string() : config.error().message());
    daemon = std::make_unique<rig::daemon::Daemon>(io, std::move(*config));
    auto up = daemon->start();
    FUZZ_CHECK(up.ok(), up ? std::string() : up.error().message());
    api::ServerOptions b;
    b.socket_path = dir + "/tight.sock";
    b.max_request_bytes = 256;
    b.queue_messages = 4;
    b.queue_bytes = 1024;
    tight = std::make_unique<api::Server>(io.get_executor(), b);
    register_methods(*tight, io);
    auto started = tight->start();
    FUZZ_CHECK(started.ok(), started ? std::string() : started.error().message());
  }
  ~Rig() {
    bool closed = false;
    daemon->shutdown("end of fuzzing", [&] { closed = true; });
    for (int i = 0; i < 100 && !closed; ++i)
      io.run_one_for(std::chrono::milliseconds(50));
    tight->stop();
    std::filesystem::remove_all(dir);
  }
};

void check_response(const json& r, const std::string& line) {
  FUZZ_CHECK(r.is_object(), line);
  FUZZ_CHECK(r.value("jsonrpc", "") == "2.0", line);
  if (!r.contains("id")) {  // a notification (stream, "dropped")
    FUZZ_CHECK(r.contains("method") && r["method"].is_string(), line);
    return;
  }
  FUZZ_CHECK(r.contains("result") != r.contains("error"), line);
  if (r.contains("error")) {
    const auto& e = r["error"];
    FUZZ_CHECK(e.is_object() && e.contains("code") && e["code"].is_number_integer(), line);
    FUZZ_CHECK(e.contains("message") && e["message"].is_string() &&
                   !e["message"].get<std::string>().empty(),
               line);
  }
}

void run_one(Rig& rig, api::Server& server, std::string_view input) {
  asio::local::stream_protocol::socket client(rig.io);
  boost::system::error_code ec;
  client.connect(asio::local::stream_protocol::endpoint(server.options().socket_path), ec);
  FUZZ_CHECK(!ec, ec.message());

  std::string out(input);
  out += '\n';
  out += kEnd;
  out += '\n';
  std::size_t request_lines = 0;
  for (char c : out)
    request_lines += c == '\n';

  bool written = false, finished = false, saw_end = false, closed = false;
  std::size_t answers = 0;
  std::string received;
  std::array<char, 4096> buffer{};
  asio::async_write(client, asio::buffer(out),
                    [&](boost::system::error_code, std::size_t) { written = true; });
  std::function<void()> read = [&] {
    client.async_read_some(asio::buffer(buffer), [&](boost::system::error_code e, std::size_t n) {
      received.append(buffer.data(), n);
      std::size_t nl;
      while ((nl = received.find('\n')) != std::string::npos) {
        const std::string line = received.substr(0, nl);
        received.erase(0, nl + 1);
        json r;
        try {
          r = json::parse(line);  // strict: invalid UTF-8 throws
        } catch (const json::exception& x) {
          FUZZ_CHECK(false, "not JSON: " + printable(line) + ": " + x.what());
        }
        if (r.is_array()) {
          FUZZ_CHECK(!r.empty(), line);
          for (const auto& m : r)
            check_response(m, line);
        } else {
          check_response(r, line);
        }
        if (r.is_object() && r.contains("id")) ++answers;
        if (r.is_array()) ++answers;
        if (r.is_object() && r.value("id", json()) == "fuzz-end") saw_end = true;
      }
      if (e) {
        closed = true;
        finished = true;
        return;
      }
      if (saw_end) {
        finished = true;
        return;
      }
      read();
    });
  };
  read();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!(finished && written) && std::chrono::steady_clock::now() < deadline)
    rig.io.run_one_for(std::chrono::milliseconds(100));
  FUZZ_CHECK(finished, "no answer to the end marker within 5 s");
  // Too-long lines close the connection (after a -32600); otherwise the end marker is answered.
  FUZZ_CHECK(saw_end || closed);
  FUZZ_CHECK(answers <= request_lines + 1,
             std::to_string(answers) + " answers to " + std::to_string(request_lines) + " lines");

  client.close();
  while (!server.clients().empty() && std::chrono::steady_clock::now() < deadline)
    rig.io.run_one_for(std::chrono::milliseconds(100));
  FUZZ_CHECK(server.clients().empty(), "the server still lists a disconnected client");
  FUZZ_CHECK(!server.ownership().owner().has_value(), "motion still owned after disconnect");
  rig.io.poll();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Rig rig;
  const std::string_view input = rig::fuzz::as_text(data, size);
  run_one(rig, rig.daemon->api_server(), input);
  run_one(rig, *rig.tight, input);
  return 0;
}
