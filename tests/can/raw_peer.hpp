#pragma once
// Test helper: a scripted raw TCP server on an ephemeral loopback port, to play a socketcand
// server that misbehaves (stalls, sends garbage, never answers echo) or sends what our own
// server never sends (spaced data, error lines); tests/modbus uses it to play a hostile Modbus
// TCP server (running the io_context on a thread of its own).
#include <array>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>
#include <functional>
#include <memory>
#include <string>

namespace rig::test {

class RawPeer {
 public:
  /// Called with everything received so far on the current connection, after each read.
  using OnData = std::function<void(RawPeer&, const std::string& received)>;

  explicit RawPeer(boost::asio::io_context& io, OnData on_data = {}, std::string greeting = {})
      : acceptor_(io, {boost::asio::ip::make_address("127.0.0.1"), 0}),
        on_data_(std::move(on_data)),
        greeting_(std::move(greeting)) {
    accept();
  }

  std::uint16_t port() const { return acceptor_.local_endpoint().port(); }
  int connections() const { return connections_; }
  const std::string& received() const { return received_; }
  bool connected() const { return socket_ && socket_->is_open(); }

  /// Sends `text` on the current connection; `done` (optional) is called when it is written or
  /// failed, with the bytes written (to chain trickled or endless writes).
  using OnSent = std::function<void(const boost::system::error_code&, std::size_t)>;
  void send(const std::string& text, OnSent done = {}) {
    if (!connected()) {
      if (done) done(boost::asio::error::not_connected, 0);
      return;
    }
    auto keep = std::make_shared<std::string>(text);
    boost::asio::async_write(
        *socket_, boost::asio::buffer(*keep),
        [keep, done = std::move(done)](const boost::system::error_code& ec, std::size_t n) {
          if (done) done(ec, n);
        });
  }
  /// Sends `text` only once: remembers what was answered (for scripted handshakes).
  bool once(const std::string& key) {
    if (answered_.find("|" + key + "|") != std::string::npos) return false;
    answered_ += "|" + key + "|";
    return true;
  }
  void drop_connection() {
    if (socket_) socket_->close();
  }

 private:
  void accept() {
    acceptor_.async_accept(
        [this](const boost::system::error_code& ec, boost::asio::ip::tcp::socket s) {
          if (ec) return;
          ++connections_;
          received_.clear();
          answered_.clear();
          socket_ = std::make_shared<boost::asio::ip::tcp::socket>(std::move(s));
          if (!greeting_.empty()) send(greeting_);
          read(socket_);
          accept();
        });
  }
  void read(std::shared_ptr<boost::asio::ip::tcp::socket> s) {
    s->async_read_some(boost::asio::buffer(buf_),
                       [this, s](const boost::system::error_code& ec, std::size_t n) {
                         if (ec || s != socket_) return;
                         received_.append(buf_.data(), n);
                         if (on_data_) on_data_(*this, received_);
                         read(s);
                       });
  }

  boost::asio::ip::tcp::acceptor acceptor_;
  OnData on_data_;
  std::string greeting_;
  std::shared_ptr<boost::asio::ip::tcp::socket> socket_;
  std::array<char, 4096> buf_{};
  std::string received_;
  std::string answered_;
  int connections_ = 0;
};

/// The standard handshake answers for a RawPeer script: ok to open and to rawmode.
inline void answer_handshake(RawPeer& peer, const std::string& received) {
  if (received.find("< open vcan0 >") != std::string::npos && peer.once("open"))
    peer.send("< ok >");
  if (received.find("< rawmode >") != std::string::npos && peer.once("raw")) peer.send("< ok >");
}

}  // namespace rig::test
