#include "drivers/can/socketcand_bus.hpp"

#include <algorithm>
#include <array>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <deque>
#include <optional>

#include "drivers/can/bus_core.hpp"
#include "drivers/can/socketcand_codec.hpp"
#include "rig/base/shown_text.hpp"

namespace rig::can {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using boost::system::error_code;
using Clock = std::chrono::steady_clock;

struct SocketcandBus::Impl final : BusBackend, std::enable_shared_from_this<SocketcandBus::Impl> {
  enum class State { closed, connecting, wait_hi, wait_open_ok, wait_raw_ok, up, backoff };

  Impl(asio::any_io_executor ex, SocketcandConfig cfg)
      : executor(ex),
        config(std::move(cfg)),
        resolver(ex),
        socket(ex),
        step_timer(ex),
        keepalive_timer(ex),
        backoff_timer(ex) {}

  asio::any_io_executor executor;
  SocketcandConfig config;
  tcp::resolver resolver;
  tcp::socket socket;
  asio::steady_timer step_timer, keepalive_timer, backoff_timer;
  State state = State::closed;
  std::uint64_t generation = 0;  // bumps on every (re)connect and close; stale handlers return
  bool ever_up = false;          // false until the first open() completed
  std::function<void(Result<void>)> open_done;
  socketcand::Framer framer;
  std::array<char, 65536> read_buffer{};  // ~1,400 frame elements per read
  struct Pending {
    std::string text;
    std::optional<Frame> frame;
  };
  std::deque<Pending> write_queue;
  std::string out;  // the write in flight: the first `in_flight` texts of write_queue
  std::size_t in_flight = 0;
  bool writing = false;
  bool reported_drop = false;
  bool reported_overflow = false;
  Clock::time_point last_rx{};
  TimePoint chunk_time{};  // when the bytes being framed arrived: the time of their frames
  int attempts = 0;

  std::string where() const {
    return "socketcand " + config.host + ":" + std::to_string(config.port) + " bus " + config.bus;
  }

  std::string name() const override { return config.bus; }
  /// True while frames flow (handshake complete, link up).
  bool is_open() const override { return state == State::up; }

  void open(std::function<void(Result<void>)> done) override {
    if (state != State::closed) {
      asio::post(executor, [done = std::move(done), w = where()] {
        done(Error(Errc::busy, w + ": open() called while already open or opening; close() first"));
      });
      return;
    }
    open_done = std::move(done);
    ever_up = false;
    attempts = 0;
    connect();
  }

  void finish_open(Result<void> r) {
    if (!open_done) return;
    auto done = std::move(open_done);
    open_done = nullptr;
    asio::post(executor, [done = std::move(done), r] { done(r); });
  }

  void close() override {
    ++generation;
    const bool was_opening = static_cast<bool>(open_done);
    state = State::closed;
    teardown_socket();
    backoff_timer.cancel();
    if (was_opening) finish_open(Error(Errc::aborted, where() + ": close() during open()"));
  }

  void teardown_socket() {
    resolver.cancel();
    step_timer.cancel();
    keepalive_timer.cancel();
    error_code ignored;
    socket.shutdown(tcp::socket::shutdown_both, ignored);
    socket.close(ignored);
    framer.reset();
    for (const auto& p : write_queue)
      if (p.frame) ++delivery().counters().tx_dropped;
    write_queue.clear();
    in_flight = 0;
    writing = false;
  }

  void connect() {
    const auto gen = ++generation;
    state = State::connecting;
    arm_step(config.connect_timeout, "connect timed out after " +
                                         std::to_string(config.connect_timeout.count()) +
                                         " ms; is the host reachable?");
    auto self = shared_from_this();
    resolver.async_resolve(
        config.host, std::to_string(config.port),
        [self, gen](const error_code& ec, tcp::resolver::results_type results) {
          if (gen != self->generation) return;
          if (ec) return self->link_failed("cannot resolve host: " + ec.message(), Errc::not_found);
          asio::async_connect(self->socket, results, [self, gen](const error_code& ec2, auto&&) {
            if (gen != self->generation) return;
            if (ec2)
              return self->link_failed("connect failed: " + ec2.message() +
                                       "; is the server running?");
            error_code ignored;
            self->socket.set_option(tcp::no_delay(true), ignored);
            self->state = State::wait_hi;
            self->arm_step(self->config.handshake_timeout,
                           "no '< hi >' from the server within " +
                               std::to_string(self->config.handshake_timeout.count()) +
                               " ms; is it a socketcand server?");
            self->last_rx = Clock::now();
            self->read();
          });
        });
  }

  void arm_step(std::chrono::milliseconds t, std::string message) {
    const auto gen = generation;
    step_timer.expires_after(t);
    auto self = shared_from_this();
    step_timer.async_wait([self, gen, message = std::move(message)](const error_code& ec) {
      if (ec || gen != self->generation) return;
      self->link_failed(message, Errc::timeout);
    });
  }

  void read() {
    const auto gen = generation;
    auto self = shared_from_this();
    socket.async_read_some(
        asio::buffer(read_buffer), [self, gen](const error_code& ec, std::size_t n) {
          if (gen != self->generation) return;
          if (ec)
            return self->link_failed(ec == asio::error::eof ? "server closed the connection"
                                                            : "read failed: " + ec.message());
          self->last_rx = Clock::now();
          self->chunk_time = std::chrono::system_clock::now();
          self->framer.feed(std::string_view(self->read_buffer.data(), n),
                            [&](Result<std::string_view> element) {
                              if (gen != self->generation) return;
                              if (!element)
                                return self->protocol_problem(element.error().message());
                              self->on_element(*element);
                            });
          if (gen == self->generation) self->read();
        });
  }

  void protocol_problem(const std::string& message) {
    ++delivery().counters().rx_dropped;
    if (state == State::up) {
      delivery().emit(BusEvent::Kind::protocol_error, where() + ": " + message);
    } else {
      link_failed("handshake: " + message, Errc::protocol);
    }
  }

  void on_element(std::string_view text) {
    auto parsed = socketcand::parse(text);
    if (!parsed) return protocol_problem(parsed.error().message());
    const auto& m = *parsed;
    using K = socketcand::Message::Kind;
    if (m.kind == K::echo) return;  // keepalive reply; last_rx already updated
    switch (state) {
      case State::wait_hi:
        if (m.kind != K::hi) return handshake_unexpected("'< hi >'", text);
        state = State::wait_open_ok;
        write_control(socketcand::format_open(config.bus));
        arm_step(config.handshake_timeout, "no reply to '< open " + config.bus + " >'");
        return;
      case State::wait_open_ok:
        if (m.kind != K::ok) return handshake_unexpected("'< ok >' to '< open >'", text);
        state = State::wait_raw_ok;
        write_control(socketcand::format_rawmode());
        arm_step(config.handshake_timeout, "no reply to '< rawmode >'");
        return;
      case State::wait_raw_ok:
        if (m.kind != K::ok) return handshake_unexpected("'< ok >' to '< rawmode >'", text);
        return link_established();
      case State::up:
        break;
      default:
        return;
    }
    const auto now = chunk_time;  // the frames of one read arrived together
    if (m.kind == K::frame) {
      delivery().deliver_rx(m.frame, now);
    } else if (m.kind == K::error) {
      if (m.frame.error) {
        delivery().deliver_rx(m.frame, now);
      } else {
        ++delivery().counters().error_frames;
        delivery().emit(BusEvent::Kind::error_frame,
                        where() + ": server reports error " + shown_text(m.text, 120));
      }
    } else {
      ++delivery().counters().rx_dropped;
      delivery().emit(BusEvent::Kind::protocol_error,
                      where() + ": unexpected element " + shown_text(text, 120) + " in raw mode");
    }
  }

  void handshake_unexpected(const std::string& wanted, std::string_view got) {
    link_failed("handshake: expected " + wanted + ", got " + shown_text(got, 120), Errc::protocol);
  }

  void link_established() {
    step_timer.cancel();
    state = State::up;
    reported_drop = false;
    reported_overflow = false;
    attempts = 0;
    if (ever_up) ++delivery().counters().reconnects;
    ever_up = true;
    finish_open(rig::ok());
    delivery().emit(BusEvent::Kind::link_up, where() + ": link up (raw mode)");
    if (config.keepalive_interval.count() > 0) keepalive_tick();
    flush();
  }

  void keepalive_tick() {
    const auto gen = generation;
    keepalive_timer.expires_after(config.keepalive_interval);
    auto self = shared_from_this();
    keepalive_timer.async_wait([self, gen](const error_code& ec) {
      if (ec || gen != self->generation || self->state != State::up) return;
      const auto silent = Clock::now() - self->last_rx;
      if (silent > self->config.keepalive_timeout)
        return self->link_failed(
            "no data from the server for " +
                std::to_string(
                    std::chrono::duration_cast<std::chrono::milliseconds>(silent).count()) +
                " ms (keepalive '< echo >' unanswered)",
            Errc::timeout);
      self->write_control(socketcand::format_echo());
      self->keepalive_tick();
    });
  }

  void link_failed(const std::string& why, Errc code = Errc::disconnected) {
    const auto message = where() + ": " + why;
    const bool was_up = state == State::up;
    ++generation;
    teardown_socket();
    if (!ever_up) {
      state = State::closed;
      finish_open(Error(code, message));
      return;
    }
    if (was_up) delivery().emit(BusEvent::Kind::link_down, message + "; reconnecting");
    schedule_reconnect();
  }

  void schedule_reconnect() {
    state = State::backoff;
    auto delay = config.reconnect_min * (1LL << std::min(attempts, 16));
    delay = std::min<std::chrono::milliseconds>(delay, config.reconnect_max);
    ++attempts;
    const auto gen = generation;
    backoff_timer.expires_after(delay);
    auto self = shared_from_this();
    backoff_timer.async_wait([self, gen](const error_code& ec) {
      if (ec || gen != self->generation || self->state != State::backoff) return;
      self->connect();
    });
  }

  void write_control(std::string text) {
    // Ahead of the queued frames, behind the write in flight.
    write_queue.insert(write_queue.begin() + static_cast<std::ptrdiff_t>(in_flight),
                       Pending{std::move(text), std::nullopt});
    flush();
  }

  void send(const Frame& frame) override {
    if (state != State::up) {
      ++delivery().counters().tx_dropped;
      if (!reported_drop) {
        reported_drop = true;
        delivery().emit(BusEvent::Kind::link_down,
                        where() + ": frames not sent, the link is down (counted in tx_dropped)");
      }
      return;
    }
    if (write_queue.size() >= config.max_tx_queue) {
      ++delivery().counters().tx_dropped;
      if (!reported_overflow) {
        reported_overflow = true;
        delivery().emit(BusEvent::Kind::overflow,
                        where() + ": send queue full (" + std::to_string(config.max_tx_queue) +
                            " frames); the server or the network is too slow");
      }
      return;
    }
    write_queue.push_back(Pending{socketcand::format_send(frame), frame});
    flush();
  }

  // Everything queued leaves in one write; what is queued meanwhile goes in the next one.
  void flush() {
    if (writing || write_queue.empty() || !socket.is_open()) return;
    writing = true;
    out.clear();
    for (const auto& p : write_queue)
      out += p.text;
    in_flight = write_queue.size();
    const auto gen = generation;
    auto self = shared_from_this();
    asio::async_write(socket, asio::buffer(out), [self, gen](const error_code& ec, std::size_t) {
      if (gen != self->generation) return;
      if (ec) {
        self->writing = false;
        return self->link_failed("write failed: " + ec.message());
      }
      std::vector<Frame> sent;
      for (; self->in_flight > 0; --self->in_flight) {
        if (auto& f = self->write_queue.front().frame) sent.push_back(*f);
        self->write_queue.pop_front();
      }
      self->writing = false;
      if (self->write_queue.size() < self->config.max_tx_queue / 2) self->reported_overflow = false;
      const auto now = std::chrono::system_clock::now();
      for (const auto& f : sent) {
        if (gen != self->generation) return;
        self->delivery().deliver_tx(f, now);
      }
      self->flush();
    });
  }
};

SocketcandBus::SocketcandBus(asio::any_io_executor executor, SocketcandConfig config)
    : BusCore(std::make_shared<Impl>(std::move(executor), std::move(config))) {}

}  // namespace rig::can
