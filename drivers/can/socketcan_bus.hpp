#pragma once
// `SocketCanBus`: the CanBus backend on a Linux CAN interface (can0, vcan0), a CAN_RAW socket
// through Boost.Asio (`asio::generic::raw_protocol(PF_CAN, CAN_RAW)`, bound to the interface
// found by `if_nametoindex`), carrying `struct can_frame` (classic CAN, 16 bytes).
//
//   - Receive filters: `set_filters()` installs them in the kernel (setsockopt CAN_RAW_FILTER;
//     a Filter with `extended` matches on CAN_EFF_FLAG too) and also applies them in software,
//     so the result is the same where the socket does not take the option (the injected socket
//     pair of the tests, see `adopt`). `kernel_filters()` says which one is active.
//   - Error frames: CAN_RAW_ERR_FILTER = CAN_ERR_MASK is enabled; a frame with CAN_ERR_FLAG is
//     delivered with `Frame::error` set (id = the error class bits, data = the details, see
//     linux/can/error.h), counted in `error_frames`, and reported as an `error_frame` event.
//   - Remote frames (CAN_RTR_FLAG) are delivered with `Frame::remote`.
//   - A datagram that is not exactly one `struct can_frame` counts in `rx_dropped` with a
//     `protocol_error` event. Timestamps are the local receive time.
//   - Sending: one write at a time from a bounded queue (`max_tx_queue`); ENOBUFS (the
//     interface's tx queue is full) drops the frame (`tx_dropped`, `overflow` event). A frame is
//     reported as tx once the kernel took it. Any other socket error is a `link_down` event and
//     the bus closes (SocketCAN does not reconnect by itself; open() again).
//
// Worked example (real interface):
//
//   boost::asio::io_context io;
//   rig::can::SocketCanBus bus(io.get_executor(), {.interface = "can0"});
//   bus.open([&](rig::Result<void> r) {
//     if (!r) return fail(r.error());  // "SocketCAN can0: no such interface (if_nametoindex);
//                                      //  check `ip link show can0`"
//     bus.set_filters({{.id = 0x580 + 0x10, .mask = 0x7FF}});  // SDO responses of node 0x10
//   });
//   io.run();
//
// Worked example (tests without AF_CAN): one end of socketpair(AF_UNIX, SOCK_SEQPACKET) carries
// `struct can_frame` datagrams exactly like a CAN_RAW socket:
//
//   int fds[2];
//   socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fds);
//   auto bus = rig::can::SocketCanBus::adopt(io.get_executor(), fds[0], AF_UNIX, 0, "vcan0");
//   bus->open(...);  // starts reading; write(fds[1], &can_frame, 16) is a received frame
#include <array>
#include <boost/asio/any_io_executor.hpp>
#include <cstdint>
#include <memory>
#include <string>

#include "drivers/can/bus_core.hpp"

namespace rig::can {

struct SocketCanConfig {
  std::string interface = "can0";
  std::size_t max_tx_queue = 1024;
};

class SocketCanBus final : public BusCore {
 public:
  /// A bus on `config.interface`; the socket is created by open().
  SocketCanBus(boost::asio::any_io_executor executor, SocketCanConfig config);
  /// A bus on an already-open native socket `fd` (ownership passes to the bus) of the given
  /// family/protocol, carrying `struct can_frame` datagrams; `name` is what name() reports.
  /// open() starts reading; after close() it cannot be reopened.
  static std::unique_ptr<SocketCanBus> adopt(boost::asio::any_io_executor executor, int fd,
                                             int family, int protocol, std::string name);
  /// True when the last set_filters() went into the kernel (CAN_RAW_FILTER accepted).
  bool kernel_filters() const;

  struct Impl;  ///< its BusBackend

 private:
  explicit SocketCanBus(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;  ///< the backend BusCore holds, for kernel_filters()
};

/// Conversions between `Frame` and the kernel's `struct can_frame` (as 16 raw bytes), used by
/// the backend and by tests that play the kernel's side.
///   encode_can_frame(Frame::standard(0x190, {1}))  -> can_id 0x190, can_dlc 1, data 01
///   decode_can_frame(bytes with can_id 0x80000123) -> {id 0x123, extended}
std::array<std::uint8_t, 16> encode_can_frame(const Frame& frame);
Frame decode_can_frame(const std::array<std::uint8_t, 16>& raw);

}  // namespace rig::can
