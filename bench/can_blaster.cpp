// rig-bench-blaster: a socketcand client that plays the INS at a chosen rate. It joins the
// simulator's virtual bus (docs/icd.md §C handshake), then sends attitude samples (the four frames
// of docs/icd.md §B) at `--rate` frames per second for `--duration` seconds, plus a heartbeat every
// 100 ms, and prints one JSON line with what it sent. Each sample's roll carries its index in
// micro-degrees (sample i has roll = i * 1e-6 deg, the quaternion matching), so a receiver can tell
// a lost sample from a late one and match each sample to its send time (`--times FILE`: "index
// t_ns" per line, the steady-clock time at which the write holding the sample's last frame
// returned).
//
//   rig-bench-blaster --port 40322 --rate 100000 --duration 2
//   {"samples":50000,"frames":200000,"t_first_ns":..., "t_last_ns":..., "achieved_fps":99987.1}
//
// With `--serve`, it is a socketcand server instead, feeding one receiver as fast as the receiver
// reads (the capacity benchmark): it formats `--frames` frames of samples (and a heartbeat every
// 256 samples) before anyone connects, prints "listening port=N", accepts one client, answers its
// handshake (hi, open, rawmode), writes the whole stream (TCP flow control paces it to the
// receiver; nothing is lost) and waits for the client to close.
//
//   rig-bench-blaster --serve --port 0 --frames 2000000
//   listening port=40411
//   {"ok":true,"samples":500000,"frames":2000000,"write_s":0.61,...}
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "drivers/can/socketcand_codec.hpp"
#include "drivers/ins/canopen_codec.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace canopen = rig::ins::canopen;
namespace socketcand = rig::can::socketcand;

std::int64_t ns(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

bool write_all(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::send(fd, text.data() + done, text.size() - done, MSG_NOSIGNAL);
    if (n <= 0) return false;
    done += std::size_t(n);
  }
  return true;
}

// Reads one "< ... >" element (the handshake replies carry no newline), within 2 s.
std::string read_element(int fd) {
  std::string element;
  const auto deadline = Clock::now() + std::chrono::seconds(2);
  timeval tv{0, 200000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  while (Clock::now() < deadline && element.size() < 256) {
    char c = 0;
    const ssize_t n = ::recv(fd, &c, 1, 0);
    if (n == 0) break;
    if (n < 0) continue;
    if (element.empty() && c != '<') continue;
    element.push_back(c);
    if (c == '>') return element;
  }
  return element;
}

// Sample `index` as the four frames of docs/icd.md §B, roll = index micro-degrees.
auto sample_frames(std::uint8_t node, std::uint64_t index) {
  const double roll_deg = double(index) * 1e-6;
  auto wire = canopen::make_wire_sample(canopen::quaternion_from_euler321_deg(roll_deg, 0, 0),
                                        rig::ins::status_bit::aligned, std::uint8_t(index & 0xFF));
  wire.roll = std::int32_t(index);
  return canopen::encode_sample(node, wire);
}

// As a client sends it onto the bus (`< send ... >`).
std::string sample_text(std::uint8_t node, std::uint64_t index) {
  std::string text;
  for (const auto& f : sample_frames(node, index))
    text += socketcand::format_send(f);
  return text;
}

// The capacity feed of `--serve` (see the header); returns the exit status.
int serve_feed(int port, std::uint64_t frames, std::uint8_t node, std::uint64_t first_index) {
  const std::uint64_t samples = frames / 4;
  const auto stamp = std::chrono::system_clock::now();
  const std::string heartbeat =
      socketcand::format_frame(canopen::encode_heartbeat(node, canopen::NmtState::operational),
                               stamp) +
      ' ';
  std::string stream;
  stream.reserve(std::size_t(samples) * 4 * 48 + std::size_t(samples / 256 + 1) * 32);
  for (std::uint64_t i = 0; i < samples; ++i) {
    if (i % 256 == 0) stream += heartbeat;
    for (const auto& f : sample_frames(node, first_index + i)) {
      stream += socketcand::format_frame(f, stamp);
      stream += ' ';  // as rig-sim's server writes them
    }
  }

  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  ::setsockopt(listener, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(std::uint16_t(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  if (::bind(listener, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(listener, 1) != 0 ||
      ::getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    std::fprintf(stderr, "rig-bench-blaster: cannot listen on port %d: %s\n", port,
                 std::strerror(errno));
    return 1;
  }
  std::printf("listening port=%d\n", ntohs(addr.sin_port));
  std::fflush(stdout);
  const int fd = ::accept(listener, nullptr, nullptr);
  ::close(listener);
  if (fd < 0) return 1;
  auto answer = [&](const char* want) {
    const std::string got = read_element(fd);
    if (got.find(want) != std::string::npos) return write_all(fd, socketcand::format_ok());
    std::fprintf(stderr, "rig-bench-blaster: handshake: expected '%s', got '%s'\n", want,
                 got.c_str());
    return false;
  };
  if (!write_all(fd, socketcand::format_hi()) || !answer("open") || !answer("rawmode")) return 1;
  // python-can 4.1 reads the last "< ok >" with one recv() and wants nothing after it: the first
  // frames leave after the same grace as rig-sim's server (rawmode_grace_ms).
  std::this_thread::sleep_for(std::chrono::milliseconds(150));

  const auto t0 = Clock::now();
  const bool ok = write_all(fd, stream);
  const auto t1 = Clock::now();
  // Until the client has read everything and closes (at most 60 s).
  timeval tv{60, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  std::vector<char> sink(1 << 16);
  while (::recv(fd, sink.data(), sink.size(), 0) > 0) {
  }
  ::close(fd);
  std::printf(
      "{\"ok\":%s,\"samples\":%llu,\"frames\":%llu,\"bytes\":%zu,\"t_first_ns\":%lld,"
      "\"t_last_ns\":%lld,\"write_s\":%.6f}\n",
      ok ? "true" : "false", static_cast<unsigned long long>(samples),
      static_cast<unsigned long long>(samples * 4), stream.size(), static_cast<long long>(ns(t0)),
      static_cast<long long>(ns(t1)), std::chrono::duration<double>(t1 - t0).count());
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"rig-bench-blaster: send INS attitude samples to a socketcand server at a rate"};
  std::string host = "127.0.0.1", bus = "vcan0", times_path;
  int port = 29536;
  double rate_fps = 400, duration_s = 1;
  int node = 0x10;
  cli.add_option("--host", host);
  cli.add_option("--port", port)->required();
  cli.add_option("--bus", bus);
  cli.add_option("--rate", rate_fps, "frames per second (4 per sample)")
      ->check(CLI::Range(4.0, 1e7));
  cli.add_option("--duration", duration_s, "seconds of sending")->check(CLI::Range(0.01, 120.0));
  cli.add_option("--node", node, "CANopen node id")->check(CLI::Range(1, 127));
  cli.add_option("--times", times_path, "write 'index t_ns' per sample to this file");
  std::uint64_t first_index = 0;
  cli.add_option("--first-index", first_index,
                 "index (and counter) of the first sample, to continue an earlier run's stream");
  bool serve = false;
  std::uint64_t feed_frames = 2'000'000;
  cli.add_flag("--serve", serve,
               "be a socketcand server feeding one receiver as fast as it reads (--port 0: any)");
  cli.add_option("--frames", feed_frames, "with --serve: attitude frames to feed (4 per sample)")
      ->check(CLI::Range(std::uint64_t(4), std::uint64_t(100'000'000)));
  CLI11_PARSE(cli, argc, argv);
  if (serve) return serve_feed(port, feed_frames, std::uint8_t(node), first_index);

  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(std::uint16_t(port));
  if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1 ||
      ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    std::fprintf(stderr, "rig-bench-blaster: cannot connect to %s:%d: %s\n", host.c_str(), port,
                 std::strerror(errno));
    return 1;
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  auto expect = [&](const std::string& sent_before, const char* want) {
    if (!sent_before.empty() && !write_all(fd, sent_before)) return false;
    const std::string got = read_element(fd);
    if (got.find(want) == std::string::npos) {
      std::fprintf(stderr, "rig-bench-blaster: handshake: expected '%s', got '%s'\n", want,
                   got.c_str());
      return false;
    }
    return true;
  };
  if (!expect("", "hi") || !expect(socketcand::format_open(bus), "ok") ||
      !expect(socketcand::format_rawmode(), "ok"))
    return 1;
  timeval no_timeout{0, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &no_timeout, sizeof no_timeout);

  // Whatever the bus sends us (other clients' frames, echo replies) is read and discarded so the
  // server never queues for this client.
  std::atomic<bool> done{false};
  std::thread drain([&] {
    std::vector<char> sink(1 << 16);
    while (!done.load()) {
      const ssize_t n = ::recv(fd, sink.data(), sink.size(), 0);
      if (n <= 0) break;
    }
  });
  // The server forwards nothing for rawmode_grace after its "< ok >"; sending starts after it.
  std::this_thread::sleep_for(std::chrono::milliseconds(150));

  const std::uint8_t node_id = std::uint8_t(node);
  const double sample_rate = rate_fps / 4.0;
  const auto total = std::uint64_t(std::llround(sample_rate * duration_s));
  const std::string heartbeat =
      socketcand::format_send(canopen::encode_heartbeat(node_id, canopen::NmtState::operational));
  std::vector<std::int64_t> sent_at;
  if (!times_path.empty()) sent_at.reserve(total);

  const std::uint64_t max_batch = 256;
  std::string batch;
  std::uint64_t sent = 0;
  const auto t0 = Clock::now();
  auto next_heartbeat = t0;
  std::int64_t t_first = 0, t_last = 0;
  bool ok = true;
  while (sent < total && ok) {
    const auto now = Clock::now();
    const double elapsed = std::chrono::duration<double>(now - t0).count();
    auto due = std::uint64_t(elapsed * sample_rate) + 1;
    if (due > total) due = total;
    if (due <= sent) {
      const auto next_due = t0 + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(double(sent) / sample_rate));
      // Until the next sample is due, like an INS (at 100 Hz the sender wakes 100 times a
      // second, not 1000: its wake-ups share the two cores with the receivers measured).
      std::this_thread::sleep_until(next_due);
      continue;
    }
    batch.clear();
    if (now >= next_heartbeat) {
      batch += heartbeat;
      next_heartbeat += std::chrono::milliseconds(100);
    }
    const std::uint64_t first = sent;
    const std::uint64_t last = std::min(due, sent + max_batch);
    for (std::uint64_t i = first; i < last; ++i)
      batch += sample_text(node_id, first_index + i);
    ok = write_all(fd, batch);
    const std::int64_t t = ns(Clock::now());
    if (first == 0) t_first = t;
    t_last = t;
    if (!times_path.empty())
      for (std::uint64_t i = first; i < last; ++i)
        sent_at.push_back(t);
    sent = last;
  }
  const double span = double(t_last - t_first) * 1e-9;
  done = true;
  ::shutdown(fd, SHUT_RDWR);
  drain.join();
  ::close(fd);

  if (!times_path.empty()) {
    std::FILE* out = std::fopen(times_path.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "rig-bench-blaster: cannot write %s\n", times_path.c_str());
      return 1;
    }
    for (std::size_t i = 0; i < sent_at.size(); ++i)  // the index the sample's roll carries
      std::fprintf(out, "%llu %lld\n", static_cast<unsigned long long>(first_index + i),
                   static_cast<long long>(sent_at[i]));
    std::fclose(out);
  }
  std::printf(
      "{\"ok\":%s,\"samples\":%llu,\"frames\":%llu,\"t_first_ns\":%lld,\"t_last_ns\":%lld,"
      "\"achieved_fps\":%.1f}\n",
      ok ? "true" : "false", static_cast<unsigned long long>(sent),
      static_cast<unsigned long long>(sent * 4), static_cast<long long>(t_first),
      static_cast<long long>(t_last), span > 0 ? double(sent * 4) / span : 0.0);
  return ok ? 0 : 1;
}
