#pragma once
// A small synchronous control-API client, for rigctl, procedure scripts written in C++, and
// tests. One connection, one call at a time; notifications that arrive while a call waits are
// kept for `next_notification`. Every wait has a deadline.
//
// Errors: connecting fails with the errno text ("connect: No such file or directory" when no
// daemon is running); a JSON-RPC error comes back as a rig::Error in `api_category()` with the
// server's code (`api::rpc_code(e)`) and message kept, its `data` in `last_error_data()`;
// no answer in time is Errc::timeout; a closed connection is Errc::disconnected.
//
// Worked example:
//
//   auto client = api::Client::connect("/run/rig/rigd.sock", 2s);
//   if (!client) { std::cerr << client.error().message() << '\n'; return 3; }
//   client->call("hello", {{"name", "my-script"}});
//   auto status = client->call("status");
//   if (status) std::cout << (*status)["table"]["axes"].dump() << '\n';
//
//   auto moved = client->call("table.move", {{"pose", {{"roll", 90}, {"pitch", 0},
//                                                      {"heading", 0}}}}, 300s);
//   if (!moved && api::rpc_code(moved.error()) == 1001) ... // someone else owns motion
//
//   client->call("subscribe", {{"streams", {"attitude"}}});
//   while (running) {
//     auto n = client->next_notification(1s);        // Result<std::optional<Notification>>
//     if (!n) break;                                  // connection lost
//     if (*n) std::cout << (*n)->method << ' ' << (*n)->params.dump() << '\n';
//   }
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>

#include "rig/api/rpc.hpp"

namespace rig::api {

struct Notification {
  std::string method;
  json params;
};

class Client {
 public:
  Client() = default;
  ~Client();
  Client(Client&& other) noexcept;
  Client& operator=(Client&& other) noexcept;
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  /// Connects to the daemon's socket. Error (Errc::disconnected, or Errc::io for permission):
  /// "cannot connect to /run/rig/rigd.sock: connect: No such file or directory".
  static Result<Client> connect(const std::string& path,
                                std::chrono::milliseconds timeout = std::chrono::seconds(5));

  /// Calls a method and waits for its answer.
  Result<json> call(std::string_view method, const json& params = json::object(),
                    std::chrono::milliseconds timeout = std::chrono::seconds(10));

  /// The next notification (queued ones first); nullopt when none came within `timeout` or the
  /// wait was interrupted by a signal. An error when the connection is lost or the server sent
  /// an error without an id (it refused this client).
  Result<std::optional<Notification>> next_notification(std::chrono::milliseconds timeout);

  /// `data` of the last error answer (null when it had none).
  const json& last_error_data() const { return last_error_data_; }
  /// When set and true, waits return early: calls with Errc::aborted, next_notification nullopt.
  void set_interrupt(const std::atomic<bool>* flag) { interrupt_ = flag; }

  bool connected() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  void close();

  /// Exposed for tests: sends one raw line (a newline is added).
  Result<void> send_line(std::string_view line);
  /// Exposed for tests: the next raw line received, waiting up to `timeout`.
  Result<std::optional<std::string>> read_line(std::chrono::milliseconds timeout);

 private:
  int fd_ = -1;
  std::string path_;
  std::string input_;
  std::deque<Notification> notifications_;
  json last_error_data_;
  std::int64_t next_id_ = 1;
  const std::atomic<bool>* interrupt_ = nullptr;

  bool interrupted() const { return interrupt_ && interrupt_->load(); }
};

}  // namespace rig::api
