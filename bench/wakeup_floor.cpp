// rig-bench-floor: the least any receiver of the attitude stream can do. It joins the virtual bus
// (docs/icd.md §C handshake, with the rig's socketcand formatters) and then only blocks in recv(),
// throwing the bytes away: no framing, no decoding, no log, no event loop. Whatever CPU it uses
// while the stream runs at 100 Hz is the cost of being woken once per sample on this machine (the
// kernel's and, on a virtual machine, the hypervisor's), which every receiver pays, the rig and the
// Python baseline alike. The benchmark prints it as the floor of the idle-streaming figure and the
// ratio Python / floor as the most that any receiver could reach against Python here.
//
// It prints "ready" once the bus is open, and on SIGTERM/SIGINT or end of stream one JSON line:
//
//   rig-bench-floor --port 40322
//   ready
//   {"bytes":196800,"reads":1100}
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <string>
#include <string_view>

#include "drivers/can/socketcand_codec.hpp"

namespace {

volatile std::sig_atomic_t stop_requested = 0;

void on_signal(int) {
  stop_requested = 1;
}

// Reads until `reply` has arrived (the handshake's replies are short and come one at a time).
bool await(int fd, std::string_view reply) {
  std::string got;
  char buf[256];
  while (got.find(reply) == std::string::npos) {
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) return false;
    got.append(buf, std::size_t(n));
  }
  return true;
}

bool say(int fd, const std::string& text) {
  return send(fd, text.data(), text.size(), MSG_NOSIGNAL) == ssize_t(text.size());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"rig-bench-floor: join the bus and only recv(): the wake-up cost of a receiver"};
  std::string host = "127.0.0.1", bus = "vcan0";
  int port = 29536;
  cli.add_option("--host", host);
  cli.add_option("--port", port)->required();
  cli.add_option("--bus", bus);
  CLI11_PARSE(cli, argc, argv);

  struct sigaction sa {};
  sa.sa_handler = on_signal;  // no SA_RESTART: the signal ends the blocking recv()
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);

  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(std::uint16_t(port));
  if (fd < 0 || inet_pton(AF_INET, host.c_str(), &to.sin_addr) != 1 ||
      connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof to) != 0) {
    std::fprintf(stderr, "rig-bench-floor: cannot connect to %s:%d\n", host.c_str(), port);
    return 1;
  }
  namespace sc = rig::can::socketcand;
  if (!await(fd, "< hi >") || !say(fd, sc::format_open(bus)) || !await(fd, "< ok >") ||
      !say(fd, sc::format_rawmode()) || !await(fd, "< ok >")) {
    std::fprintf(stderr, "rig-bench-floor: socketcand handshake with %s:%d failed\n", host.c_str(),
                 port);
    return 1;
  }
  std::printf("ready\n");
  std::fflush(stdout);

  static char buffer[65536];
  unsigned long long bytes = 0, reads = 0;
  while (!stop_requested) {
    const ssize_t n = recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    bytes += std::size_t(n);
    ++reads;
  }
  std::printf("{\"bytes\":%llu,\"reads\":%llu}\n", bytes, reads);
  close(fd);
  return 0;
}
