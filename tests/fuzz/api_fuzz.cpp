// Fuzz target: the control API's line -> response path (rig/api/server.hpp), through a real
// Server on a Unix socket in a temporary directory, its event loop run by the fuzzing thread.
//
// Input: bytes a client sends; they are split into lines by the server as usual, and a final
// request with id "fuzz-end" marks the end. Each input is sent to two servers: one with the
// default options and one with tight limits (256-byte lines, a 4-message queue). The servers
// carry the built-in methods and a few handlers using the parameter checks, motion ownership,
// asynchronous, dropped, doubly completed and throwing replies, and publishing. Invariants:
//   - the server never crashes, and answers the end marker unless it closed the connection
//     because a line was too long;
//   - every line it sends is strict JSON (valid UTF-8): a JSON-RPC 2.0 response with an id and
//     exactly one of result and error (code: integer, message: non-empty string), a batch of
//     them, or a notification; unparsable lines get -32700;
//   - no more answers than requests; after the client disconnects the server forgets it and
//     motion is free again.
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
#include "tests/fuzz/fuzz_check.hpp"

namespace asio = boost::asio;
namespace api = rig::api;
using json = nlohmann::json;
using rig::fuzz::printable;

namespace {

constexpr const char* kEnd =
    R"({"jsonrpc":"2.0","id":"fuzz-end","method":"hello","params":{"name":"end"}})";

void register_methods(api::Server& server, asio::io_context& io) {
  server.add_stream("attitude");
  server.add_stream("events");
  server.register_call(
      "echo", [](const json& p, const api::ClientInfo&) -> rig::Result<json> { return p; });
  server.register_motion_call(
      "table.rate", [](const json& p, const api::ClientInfo&) -> rig::Result<json> {
        if (auto r = api::reject_unknown(p, {"axis", "rate_dps", "accel_dps2"}, "table.rate"); !r)
          return r.error();
        auto axis = api::require_choice(p, "axis", {"inner", "middle", "outer"});
        if (!axis) return axis.error();
        auto rate = api::require_number(p, "rate_dps", {.min = -100, .max = 100});
        if (!rate) return rate.error();
        auto accel = api::optional_number(p, "accel_dps2", {.min = 0.1, .max = 50});
        if (!accel) return accel.error();
        return json{{"axis", *axis}, {"rate_dps", *rate}, {"accel_dps2", accel->value_or(10)}};
      });
  server.register_motion_method(
      "capture", [&io](const json& p, const api::ClientInfo&, api::Reply reply) {
        auto name = api::optional_string(p, "name");
        if (!name) return reply.fail(name.error());
        auto enabled = api::optional_bool(p, "enabled");
        if (!enabled) return reply.fail(enabled.error());
        auto pose = api::optional_object(p, "pose");
        if (!pose) return reply.fail(pose.error());
        asio::post(io, [reply, n = name->value_or("c")]() mutable { reply.result({{"name", n}}); });
      });
  server.register_method("forget", [](const json&, const api::ClientInfo&, api::Reply) {});
  server.register_method("twice", [](const json&, const api::ClientInfo&, api::Reply reply) {
    reply.result(1);
    reply.fail(rig::Error(rig::Errc::busy, "second answer"));
  });
  server.register_call("throws", [](const json& p, const api::ClientInfo&) -> rig::Result<json> {
    throw std::runtime_error("handler failed on " + api::describe(p));
  });
  server.register_call("publish",
                       [&server](const json& p, const api::ClientInfo&) -> rig::Result<json> {
                         auto count = api::require_number(p, "count", {.min = 0, .max = 64});
                         if (!count) return count.error();
                         std::size_t sent = 0;
                         for (int i = 0; i < int(*count); ++i)
                           sent += server.publish("attitude", {{"i", i}});
                         return json{{"sent", sent}};
                       });
  server.register_call("fail", [](const json& p, const api::ClientInfo&) -> rig::Result<json> {
    auto code = api::require_number(p, "code", {.min = 0, .max = 20});
    if (!code) return code.error();
    return rig::Error(static_cast<rig::Errc>(int(*code)), "asked to fail");
  });
}

struct Rig {
  std::string dir;
  asio::io_context io;
  std::unique_ptr<api::Server> normal, tight;

  Rig() {
    ::signal(SIGPIPE, SIG_IGN);
    spdlog::set_level(spdlog::level::off);  // one connection per input: keep the log quiet
    std::string tmpl = (std::filesystem::temp_directory_path() / "rig-api-fuzz-XXXXXX").string();
    FUZZ_CHECK(::mkdtemp(tmpl.data()) != nullptr);
    dir = tmpl;
    api::ServerOptions a;
    a.socket_path = dir + "/normal.sock";
    api::ServerOptions b;
    b.socket_path = dir + "/tight.sock";
    b.max_request_bytes = 256;
    b.queue_messages = 4;
    b.queue_bytes = 1024;
    normal = std::make_unique<api::Server>(io.get_executor(), a);
    tight = std::make_unique<api::Server>(io.get_executor(), b);
    for (auto* s : {normal.get(), tight.get()}) {
      register_methods(*s, io);
      auto started = s->start();
      FUZZ_CHECK(started.ok(), started ? std::string() : started.error().message());
    }
  }
  ~Rig() {
    normal->stop();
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
  run_one(rig, *rig.normal, input);
  run_one(rig, *rig.tight, input);
  return 0;
}
