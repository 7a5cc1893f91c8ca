#pragma once
// The CAN bus as the rig sees it: one interface, several backends (the way libmodbus has one
// `modbus_backend_t` and a TCP and an RTU backend). The protocol code above it (the CANopen INS,
// the session recorder) never knows which transport carries the frames. Every backend is a
// `BusCore` (bus_core.hpp), which implements the listeners, filters and counters once; a
// backend fills in only its transport (open, close, is_open, send).
//
// Backends:
//   - `SocketCanBus`   (socketcan_bus.hpp): CAN_RAW on a Linux interface such as can0, through
//   Asio.
//   - `SocketcandBus`  (socketcand_bus.hpp): client of the socketcand protocol over TCP
//   (docs/icd.md §C).
//   - `VirtualBus::attach()` (sim/can/virtual_bus.hpp): an in-process port on the simulator's bus.
//
// Every backend runs on the Asio executor it was created with. All calls and all callbacks happen
// on that executor's thread; none of them blocks.
//
// Lifecycle: created (configured, closed) -> `open()` -> open (frames flow) -> `close()`. A backend
// that loses its link reports a `BusEvent::link_down`, and, if it can reconnect by itself
// (socketcand), a `BusEvent::link_up` once it is back.
//
// Worked example:
//
//   asio::io_context io;
//   rig::can::SocketcandBus bus(io.get_executor(), {.host = "127.0.0.1", .port = 29536,
//                                                   .bus = "vcan0"});
//   bus.add_listener([](const rig::can::Frame& f, rig::can::TimePoint t, rig::can::Direction d) {
//     if (d == rig::can::Direction::rx && f.id == 0x190) decode_roll_pitch(f);
//   });
//   bus.add_event_listener([](const rig::can::BusEvent& e) { log(e.message); });
//   bus.open([&](rig::Result<void> r) {
//     if (!r) return fail(r.error());
//     bus.send(rig::can::Frame::standard(0x000, {0x01, 0x10}));  // NMT start node 0x10
//   });
//   io.run();
#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include "rig/base/result.hpp"

namespace rig::can {

using TimePoint = std::chrono::system_clock::time_point;

/// One classic CAN frame. `id` is 11 bits unless `extended` (29 bits).
struct Frame {
  std::uint32_t id = 0;
  bool extended = false;
  bool remote = false;  ///< RTR frame (no data)
  bool error = false;   ///< an error frame (SocketCAN CAN_ERR_FLAG / socketcand `< error >`)
  std::uint8_t len = 0;
  std::array<std::uint8_t, 8> data{};

  /// `Frame::standard(0x190, {1, 2, 3})` builds an 11-bit data frame; len = number of bytes.
  static Frame standard(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
    Frame f;
    f.id = id;
    for (auto b : bytes)
      f.data[f.len++] = b;
    return f;
  }
  bool operator==(const Frame&) const = default;
};

/// Whether a frame reached a listener because it arrived (`rx`) or because this bus sent it
/// (`tx`, reported once the backend has handed it to the transport).
enum class Direction { rx, tx };

/// Accept a frame when `(frame.id & mask) == (id & mask)` and its extended flag equals
/// `extended`. An empty filter list accepts every frame (the default).
struct Filter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;
};

struct BusCounters {
  std::uint64_t rx_frames = 0;     ///< data/remote frames received and delivered
  std::uint64_t tx_frames = 0;     ///< frames handed to the transport
  std::uint64_t rx_dropped = 0;    ///< frames lost on the way in (overflow, unparsable line, ...)
  std::uint64_t tx_dropped = 0;    ///< frames not sent (link down, queue full)
  std::uint64_t error_frames = 0;  ///< error frames / `< error >` lines seen
  std::uint64_t reconnects = 0;    ///< successful re-opens after a link loss
};

struct BusEvent {
  enum class Kind { link_up, link_down, error_frame, overflow, protocol_error };
  Kind kind;
  std::string message;  ///< for a person: what happened and, where useful, what to check
};

using Listener = std::function<void(const Frame&, TimePoint, Direction)>;
using EventListener = std::function<void(const BusEvent&)>;
using ListenerId = std::uint64_t;

/// The transport half of a CAN bus: the calls a backend fills in (bus_core.hpp's `BusBackend`)
/// and that every CanBus offers.
class CanTransport {
 public:
  virtual ~CanTransport() = default;

  /// The name used in candump logs and messages ("can0", "vcan0", ...).
  virtual std::string name() const = 0;

  /// Opens the link; `done` is called once, on the bus's executor, with the outcome.
  virtual void open(std::function<void(Result<void>)> done) = 0;
  /// Closes the link and cancels every outstanding operation. Idempotent.
  virtual void close() = 0;
  virtual bool is_open() const = 0;

  /// Queues a frame for sending. Never blocks; a frame that cannot be sent is counted in
  /// `tx_dropped` and reported as an event.
  virtual void send(const Frame& frame) = 0;
};

/// A CAN bus: its transport, and the listeners, filters and counters every backend shares.
class CanBus : public CanTransport {
 public:
  /// Replaces the receive filters (see `Filter`).
  virtual void set_filters(std::vector<Filter> filters) = 0;

  /// Registers a listener for frames (rx and tx). Several listeners may be registered; each sees
  /// every frame that passes the filters, in order.
  virtual ListenerId add_listener(Listener listener) = 0;
  virtual ListenerId add_event_listener(EventListener listener) = 0;
  virtual void remove_listener(ListenerId id) = 0;

  virtual BusCounters counters() const = 0;
};

}  // namespace rig::can
