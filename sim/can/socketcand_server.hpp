#pragma once
// The simulator's socketcand server (docs/icd.md §C): serves a `VirtualBus` over TCP so that the
// rig (its `SocketcandBus`) and stock clients (python-can's `socketcand` interface, ...) join the
// virtual bus. Each client is a port on the hub, labelled "tcp<N>" (N counting connections from 1),
// so bus faults can be scoped to it.
//
// Per connection:
//   server: "< hi >"
//   client: "< open vcan0 >"  -> "< ok >"      (another bus name -> "< error ... >", stay)
//   client: "< rawmode >"     -> "< ok >"      (before open -> "< error ... >")
//   then every bus frame -> "< frame ID SECS.USECS DATA >" (data contiguous, as socketcand),
//   client "< send ID LEN DATA >" -> onto the bus; "< echo >" -> "< echo >" in every state;
//   a malformed or unknown element -> "< error ... >" (the connection stays).
// Stock-client details it honours: each handshake reply is its own write with no newline
// (python-can compares each `recv()` with "< ok >"), and bus frames start `rawmode_grace` after
// the rawmode "< ok >" so that they cannot share a TCP segment with it; frames of that window are
// not forwarded (like a node that joined late). Each frame element is followed by one space: it
// is whitespace between elements for the grammar, and it keeps python-can 4.1's receive buffer
// (which drops one character after the last complete element) from eating the next '<'.
// Per client at most `max_queue` elements wait for the socket; more frames are dropped and
// counted (`stats().dropped_frames`); a client that lets replies pile up beyond that (it sends
// but never reads) is disconnected.
//
// Worked example:
//
//   boost::asio::io_context io;
//   rig::sim::VirtualBus bus(io.get_executor());
//   rig::sim::SocketcandServer server(io.get_executor(), bus, {.port = 0});
//   if (auto r = server.start(); !r) return fail(r.error());
//   std::printf("socketcand on 127.0.0.1:%u\n", server.port());   // an ephemeral port
//   io.run();   // until server.stop() (e.g. from a signal handler)
#include <boost/asio/any_io_executor.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "rig/base/result.hpp"
#include "sim/can/virtual_bus.hpp"

namespace rig::sim {

struct SocketcandServerConfig {
  std::string host = "127.0.0.1";  ///< address to bind
  std::uint16_t port = 29536;      ///< 0: pick a free port (see port())
  std::string bus = "vcan0";       ///< the one bus name clients may open
  std::chrono::milliseconds rawmode_grace{50};
  std::size_t max_queue = 4096;
  std::size_t max_clients = 32;
};

struct SocketcandServerStats {
  std::uint64_t connections = 0;  ///< accepted so far
  std::uint64_t clients = 0;      ///< connected now
  std::uint64_t frames_to_clients = 0;
  std::uint64_t frames_from_clients = 0;
  std::uint64_t dropped_frames = 0;   ///< not forwarded: queue full or inside the grace window
  std::uint64_t protocol_errors = 0;  ///< malformed or unexpected client elements
};

class SocketcandServer {
 public:
  SocketcandServer(boost::asio::any_io_executor executor, VirtualBus& bus,
                   SocketcandServerConfig config);
  ~SocketcandServer();
  SocketcandServer(const SocketcandServer&) = delete;
  SocketcandServer& operator=(const SocketcandServer&) = delete;

  /// Binds, listens and starts accepting. Error (Errc::io) when the address is taken, e.g.
  /// "socketcand server: cannot bind 127.0.0.1:29536: Address already in use; pick another
  /// port or 0".
  Result<void> start();
  /// Closes the listener and every connection; their ports leave the bus. Idempotent.
  void stop();
  /// The bound port (after start()).
  std::uint16_t port() const;
  SocketcandServerStats stats() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace rig::sim
