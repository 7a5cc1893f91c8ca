#pragma once
// The server's inside, shared by its files and by nothing else (not a public header of rig/api):
// the state behind `Server` (Server::Impl) and one client `Connection`.
//
// - server.cpp: the method table, dispatch of one request, the built-in methods, publish.
// - connection.cpp: one connection's line framing, its bounded queue and gathered writes.
// - server_listener.cpp: the Unix socket (start, stop, stale sockets), accepting a peer and
//   checking its credentials.
//
// Worked example (how dispatch answers a bad request, in server.cpp):
//
//   deliver(error_response(id, rpc(Code::invalid_request, "missing \"method\"")));
#include <sys/types.h>

#include <atomic>
#include <boost/asio/local/stream_protocol.hpp>
#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "rig/api/server.hpp"

namespace rig::api {

/// {"jsonrpc":"2.0","id":id,"error":e}: e.g. error_response(1, rpc(Code::parse_error, "...")).
inline json error_response(const json& id, const RpcError& e) {
  return json{{"jsonrpc", "2.0"}, {"id", id}, {"error", e.to_json()}};
}

/// An RpcError of a JSON-RPC code: rpc(Code::rig_error, "busy", {{"errc", "busy"}}).
inline RpcError rpc(Code code, std::string message, json data = nullptr) {
  return RpcError{static_cast<int>(code), std::move(message), std::move(data)};
}

class Connection;

struct Server::Impl : std::enable_shared_from_this<Server::Impl> {
  using stream = boost::asio::local::stream_protocol;
  Impl(boost::asio::any_io_executor ex, Server& s) : executor(ex), acceptor(ex), server(&s) {}

  boost::asio::any_io_executor executor;
  stream::acceptor acceptor;
  Server* server;
  std::map<std::string, MethodSpec, std::less<>> methods;
  std::set<std::string, std::less<>> streams;
  std::map<std::uint64_t, std::shared_ptr<Connection>> connections;
  std::vector<std::function<void(const ClientInfo&)>> disconnect_callbacks;
  std::uint64_t next_id = 1;
  std::atomic<bool> running{false};
  std::shared_ptr<std::string> spare_line;  ///< the last notification's line, for reuse
  ino_t socket_inode = 0;
  dev_t socket_dev = 0;

  void accept();
  void admit_socket(stream::socket socket);
  void admit(std::unique_ptr<Transport> transport, ClientInfo info, ConnectionPolicy policy,
             std::string refusal);
  void dispatch(const std::shared_ptr<Connection>& connection, const json& request,
                std::function<void(json)> deliver);
  void closed(std::uint64_t id);
};

/// One subscription of a connection: the stream and, with max_rate_hz, its least interval.
struct Subscription {
  std::chrono::steady_clock::duration min_interval{0};
  std::chrono::steady_clock::time_point last_sent{};
};

/// One client connection, whatever carries it: its requests, its subscriptions and its bounded
/// outgoing queue. Everything queued waiting is written in one gathered write.
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(std::weak_ptr<Server::Impl> server, std::unique_ptr<Transport> transport,
             ClientInfo info, ConnectionPolicy policy, const ServerOptions& options)
      : server_(std::move(server)),
        transport_(std::move(transport)),
        info_(std::move(info)),
        policy_(std::move(policy)),
        options_(options) {}

  ClientInfo& info() { return info_; }
  const ConnectionPolicy& policy() const { return policy_; }
  std::map<std::string, Subscription, std::less<>>& streams() { return streams_; }
  std::uint64_t dropped() const { return dropped_; }
  std::size_t queued_messages() const { return queue_.size(); }
  std::size_t queued_bytes() const { return queued_bytes_; }
  bool open() const { return open_; }

  void start() { read(); }

  /// True when a notification of `stream` would be due now (subscribed, and its max_rate_hz
  /// interval has passed); marks nothing.
  bool would_be_due(std::string_view stream, std::chrono::steady_clock::time_point now) const;

  /// True when a notification of `stream` is due for this connection now (subscribed, and its
  /// max_rate_hz interval has passed); marks it sent.
  bool due(std::string_view stream, std::chrono::steady_clock::time_point now);

  /// Queues one line (with its newline). Responses are never dropped.
  void send(std::shared_ptr<const std::string> text, bool droppable);
  void send_json(const json& message, bool droppable);

  /// Sends what is queued, then closes.
  void close_after_flush();
  void shutdown();

 private:
  struct Outgoing {
    std::shared_ptr<const std::string> text;
    bool droppable;
  };
  /// At most this much goes into one gathered write.
  static constexpr std::size_t kWriteBatchMessages = 256;
  static constexpr std::size_t kWriteBatchBytes = 256 * 1024;

  void note_drop();
  void read();
  void take_lines();
  void too_large();
  void handle_line(std::string_view line);
  void write();
  /// The messages in flight went out: the next write, the drop notice, a close, reading again.
  void written();

  std::weak_ptr<Server::Impl> server_;
  std::unique_ptr<Transport> transport_;
  ClientInfo info_;
  ConnectionPolicy policy_;
  const ServerOptions options_;
  std::string input_;
  std::deque<Outgoing> queue_;
  std::vector<boost::asio::const_buffer> buffers_;
  std::size_t in_flight_ = 0;  ///< queue_'s first messages, being written
  std::size_t queued_bytes_ = 0;
  std::uint64_t dropped_ = 0;
  std::map<std::string, Subscription, std::less<>> streams_;
  bool open_ = true, closing_ = false, reading_ = false, read_paused_ = false;
  bool drop_notice_due_ = false;
};

}  // namespace rig::api
