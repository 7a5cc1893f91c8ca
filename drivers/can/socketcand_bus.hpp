#pragma once
// `SocketcandBus`: the CanBus backend that reaches a CAN interface on another machine through a
// socketcand server (docs/icd.md §C), over TCP with Boost.Asio. Protocol text is in
// socketcand_codec.hpp.
//
// Lifecycle:
//   open(done): resolve + connect (connect_timeout), then the handshake, each step with
//     handshake_timeout:  server `< hi >` -> `< open BUS >` -> `< ok >` -> `< rawmode >` -> `< ok
//     >`. done(ok) and a `link_up` event when it completes; done(error) when the first attempt
//     fails (the bus then stays closed: the caller decides whether to retry).
//   open: frames flow. `< frame ... >` -> listeners (rx, time = local receive time);
//     `< error ... >` -> `error_frames` + an `error_frame` event (and, when it carries an error
//     frame, the frame goes to the listeners with `Frame::error`); unparsable elements and
//     garbage -> `rx_dropped` + a `protocol_error` event.
//   keepalive: every `keepalive_interval` the bus sends `< echo >`; if nothing at all arrives for
//     `keepalive_timeout`, the link is declared down (a silent server is a dead server).
//     keepalive_interval = 0 disables both.
//   link loss (EOF, socket error, keepalive timeout, server `< error >` during a re-handshake):
//     a `link_down` event, then reconnect attempts with exponential backoff from
//     reconnect_min to reconnect_max; each success is a `link_up` event and counts in
//     `reconnects`. Frames sent while the link is down are counted in `tx_dropped` (one
//     `link_down` event per outage reports it, not one per frame).
//   close(): cancels everything; a pending open() gets Errc::aborted. Idempotent.
// Sending: `send()` queues `< send ... >`; everything queued goes out in one write, what is
// queued while it is in flight in the next one; at most `max_tx_queue` frames wait, further
// frames are dropped (`tx_dropped`, an `overflow` event once per burst). A frame is reported to
// the listeners as tx once its write completed.
//
// Worked example:
//
//   boost::asio::io_context io;
//   rig::can::SocketcandBus bus(io.get_executor(), {.host = "127.0.0.1", .port = 29536,
//                                                   .bus = "vcan0"});
//   bus.add_event_listener([](const rig::can::BusEvent& e) { spdlog::warn("{}", e.message); });
//   bus.open([&](rig::Result<void> r) {
//     if (!r) { spdlog::error("{}", r.error().message()); return; }
//     // "socketcand 127.0.0.1:29536: connect failed: Connection refused; is the server running?"
//     bus.send(rig::can::Frame::standard(0x000, {0x01, 0x10}));
//   });
//   io.run();
#include <boost/asio/any_io_executor.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "drivers/can/bus_core.hpp"

namespace rig::can {

struct SocketcandConfig {
  std::string host = "127.0.0.1";
  std::uint16_t port = 29536;
  std::string bus = "vcan0";  ///< the server-side interface to open
  std::chrono::milliseconds connect_timeout{2000};
  std::chrono::milliseconds handshake_timeout{2000};   ///< per handshake reply
  std::chrono::milliseconds keepalive_interval{1000};  ///< 0: no keepalive, no silence check
  std::chrono::milliseconds keepalive_timeout{3000};   ///< silence that means the link is down
  std::chrono::milliseconds reconnect_min{100};
  std::chrono::milliseconds reconnect_max{5000};
  std::size_t max_tx_queue = 1024;
};

class SocketcandBus final : public BusCore {
 public:
  SocketcandBus(boost::asio::any_io_executor executor, SocketcandConfig config);
  /// name(): the server-side bus name (config.bus), e.g. "vcan0"; is_open(): true while frames
  /// flow (handshake complete, link up).

  struct Impl;  ///< its BusBackend
};

}  // namespace rig::can
