#include "drivers/can/socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/generic/raw_protocol.hpp>
#include <boost/asio/post.hpp>
#include <cstring>
#include <deque>

#include "drivers/can/bus_core.hpp"

namespace rig::can {

namespace asio = boost::asio;
using boost::system::error_code;
using raw = asio::generic::raw_protocol;

static_assert(sizeof(can_frame) == 16);

std::array<std::uint8_t, 16> encode_can_frame(const Frame& frame) {
  can_frame cf{};
  cf.can_id = frame.extended ? (frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG : frame.id & CAN_SFF_MASK;
  if (frame.remote) cf.can_id |= CAN_RTR_FLAG;
  if (frame.error) cf.can_id = (frame.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  cf.can_dlc = frame.len > 8 ? 8 : frame.len;
  std::memcpy(cf.data, frame.data.data(), 8);
  std::array<std::uint8_t, 16> out{};
  std::memcpy(out.data(), &cf, sizeof cf);
  return out;
}

Frame decode_can_frame(const std::array<std::uint8_t, 16>& bytes) {
  can_frame cf{};
  std::memcpy(&cf, bytes.data(), sizeof cf);
  Frame f;
  if (cf.can_id & CAN_ERR_FLAG) {
    f.error = true;
    f.id = cf.can_id & CAN_ERR_MASK;
  } else if (cf.can_id & CAN_EFF_FLAG) {
    f.extended = true;
    f.id = cf.can_id & CAN_EFF_MASK;
  } else {
    f.id = cf.can_id & CAN_SFF_MASK;
  }
  f.remote = !f.error && (cf.can_id & CAN_RTR_FLAG);
  f.len = cf.can_dlc > 8 ? 8 : cf.can_dlc;
  if (!f.remote) std::memcpy(f.data.data(), cf.data, f.len);
  return f;
}

struct SocketCanBus::Impl final : BusBackend, std::enable_shared_from_this<SocketCanBus::Impl> {
  Impl(asio::any_io_executor ex, SocketCanConfig cfg)
      : executor(ex), config(std::move(cfg)), socket(ex) {}

  asio::any_io_executor executor;
  SocketCanConfig config;
  raw::socket socket;
  bool adopted = false;
  bool opened = false;
  bool kernel_filters = false;
  std::uint64_t generation = 0;
  std::array<std::uint8_t, 64> rx{};  // larger than can_frame, to see oversize datagrams
  std::deque<std::pair<std::array<std::uint8_t, 16>, Frame>> queue;
  bool writing = false;
  bool reported_overflow = false;

  std::string where() const { return "SocketCAN " + config.interface; }

  Result<void> open_interface() {
    error_code ec;
    socket.open(raw(PF_CAN, CAN_RAW), ec);
    if (ec)
      return Error(Errc::io, where() + ": cannot create a CAN_RAW socket (" + ec.message() +
                                 "); the kernel needs the can and can_raw modules");
    const unsigned index = if_nametoindex(config.interface.c_str());
    if (index == 0) {
      socket.close(ec);
      return Error(Errc::not_found, where() +
                                        ": no such interface (if_nametoindex); check `ip "
                                        "link show " +
                                        config.interface + "`");
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(index);
    socket.bind(raw::endpoint(&addr, sizeof addr, CAN_RAW), ec);
    if (ec) {
      error_code ignored;
      socket.close(ignored);
      return Error(Errc::io, where() + ": bind failed (" + ec.message() + "); is the link up?");
    }
    const can_err_mask_t err_mask = CAN_ERR_MASK;
    setsockopt(socket.native_handle(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask);
    return rig::ok();
  }

  std::string name() const override { return config.interface; }
  bool is_open() const override { return opened; }

  void filters_changed() override {
    if (!socket.is_open()) return;
    std::vector<can_filter> kf;
    for (const auto& f : delivery().filters()) {
      can_filter k{};
      k.can_id = f.extended ? (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG : f.id & CAN_SFF_MASK;
      k.can_mask = (f.mask & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK)) | CAN_EFF_FLAG;
      kf.push_back(k);
    }
    // An empty list keeps the kernel default (one filter that accepts everything).
    can_filter all{0, 0};
    const void* data = kf.empty() ? static_cast<const void*>(&all) : kf.data();
    const auto size =
        static_cast<socklen_t>(kf.empty() ? sizeof all : kf.size() * sizeof(can_filter));
    kernel_filters =
        setsockopt(socket.native_handle(), SOL_CAN_RAW, CAN_RAW_FILTER, data, size) == 0;
  }

  void open(std::function<void(Result<void>)> done) override {
    if (opened) {
      asio::post(executor, [done = std::move(done), w = where()] {
        done(Error(Errc::busy, w + ": already open"));
      });
      return;
    }
    Result<void> r = rig::ok();
    if (adopted) {
      if (!socket.is_open())
        r = Error(Errc::disconnected, where() +
                                          ": the adopted socket was closed; it cannot be "
                                          "reopened, create a new bus");
    } else {
      r = open_interface();
    }
    if (r) {
      opened = true;
      ++generation;
      filters_changed();
      read();
      delivery().emit(BusEvent::Kind::link_up, where() + ": open");
    }
    asio::post(executor, [done = std::move(done), r] { done(r); });
  }

  void close() override {
    ++generation;
    opened = false;
    error_code ignored;
    socket.close(ignored);
    for (std::size_t i = 0; i < queue.size(); ++i)
      ++delivery().counters().tx_dropped;
    queue.clear();
    writing = false;
  }

  void fail(const std::string& why) {
    close();
    delivery().emit(BusEvent::Kind::link_down,
                    where() + ": " + why + "; the bus is closed, open() again");
  }

  void read() {
    const auto gen = generation;
    auto self = shared_from_this();
    socket.async_receive(asio::buffer(rx), [self, gen](const error_code& ec, std::size_t n) {
      if (gen != self->generation) return;
      if (ec) return self->fail("receive failed: " + ec.message());
      if (n == 0) return self->fail("the socket's peer closed it");
      if (n != sizeof(can_frame)) {
        ++self->delivery().counters().rx_dropped;
        self->delivery().emit(
            BusEvent::Kind::protocol_error,
            self->where() + ": datagram of " + std::to_string(n) +
                " bytes is not a struct can_frame (16); CAN FD frames are not used");
      } else {
        std::array<std::uint8_t, 16> bytes{};
        std::memcpy(bytes.data(), self->rx.data(), 16);
        self->delivery().deliver_rx(decode_can_frame(bytes), std::chrono::system_clock::now());
      }
      if (gen == self->generation) self->read();
    });
  }

  void send(const Frame& frame) override {
    if (!opened) {
      ++delivery().counters().tx_dropped;
      delivery().emit(BusEvent::Kind::link_down, where() + ": frame not sent, the bus is not open");
      return;
    }
    if (queue.size() >= config.max_tx_queue) {
      ++delivery().counters().tx_dropped;
      if (!reported_overflow) {
        reported_overflow = true;
        delivery().emit(
            BusEvent::Kind::overflow,
            where() + ": send queue full (" + std::to_string(config.max_tx_queue) + " frames)");
      }
      return;
    }
    queue.emplace_back(encode_can_frame(frame), frame);
    flush();
  }

  void flush() {
    if (writing || queue.empty()) return;
    writing = true;
    const auto gen = generation;
    auto self = shared_from_this();
    socket.async_send(asio::buffer(queue.front().first), [self, gen](const error_code& ec,
                                                                     std::size_t) {
      if (gen != self->generation) return;
      self->writing = false;
      auto item = std::move(self->queue.front());
      self->queue.pop_front();
      if (ec == asio::error::no_buffer_space) {
        ++self->delivery().counters().tx_dropped;
        self->delivery().emit(BusEvent::Kind::overflow,
                              self->where() + ": interface tx queue full (ENOBUFS); frame dropped");
      } else if (ec) {
        ++self->delivery().counters().tx_dropped;
        return self->fail("send failed: " + ec.message());
      } else {
        if (self->queue.size() < self->config.max_tx_queue / 2) self->reported_overflow = false;
        self->delivery().deliver_tx(item.second, std::chrono::system_clock::now());
      }
      self->flush();
    });
  }
};

SocketCanBus::SocketCanBus(asio::any_io_executor executor, SocketCanConfig config)
    : SocketCanBus(std::make_shared<Impl>(std::move(executor), std::move(config))) {}

SocketCanBus::SocketCanBus(std::shared_ptr<Impl> impl) : BusCore(impl), impl_(std::move(impl)) {}

std::unique_ptr<SocketCanBus> SocketCanBus::adopt(asio::any_io_executor executor, int fd,
                                                  int family, int protocol, std::string name) {
  auto impl = std::make_shared<Impl>(executor, SocketCanConfig{.interface = std::move(name)});
  impl->adopted = true;
  error_code ec;
  impl->socket.assign(raw(family, protocol), fd, ec);
  if (ec) ::close(fd);
  return std::unique_ptr<SocketCanBus>(new SocketCanBus(std::move(impl)));
}

bool SocketCanBus::kernel_filters() const {
  return impl_->kernel_filters;
}

}  // namespace rig::can
