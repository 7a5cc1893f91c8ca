#include <fcntl.h>
#include <fmt/format.h>
#include <grp.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <boost/asio/write.hpp>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "rig/api/server_internal.hpp"
#include "rig/base/text_file.hpp"

namespace rig::api {

namespace asio = boost::asio;
using stream = asio::local::stream_protocol;

namespace {

std::string errno_text(int e) {
  return std::strerror(e);
}

std::vector<gid_t> supplementary_groups(pid_t pid) {
  std::vector<gid_t> groups;
  auto status = read_text_file("/proc/" + std::to_string(pid) + "/status", file_kind::small_file);
  std::istringstream in(status ? *status : std::string());
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("Groups:", 0) != 0) continue;
    std::istringstream fields(line.substr(7));
    long g = 0;
    while (fields >> g)
      groups.push_back(static_cast<gid_t>(g));
  }
  return groups;
}

// What a connect() to an existing socket file says about who holds it.
enum class Probe { live, dead, not_socket, absent };

Probe probe_socket(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return Probe::absent;
  if (!S_ISSOCK(st.st_mode)) return Probe::not_socket;
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return Probe::live;  // cannot tell: be safe, do not remove it
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  int r = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  int e = errno;
  ::close(fd);
  if (r == 0 || e == EAGAIN || e == EINPROGRESS) return Probe::live;
  if (e == ECONNREFUSED || e == ENOENT) return Probe::dead;
  return Probe::live;
}

}  // namespace

/// The Unix-socket carrier: a byte stream of lines.
class SocketTransport final : public Transport {
 public:
  explicit SocketTransport(stream::socket socket) : socket_(std::move(socket)) {}
  bool framed() const override { return false; }
  void async_read(ReadHandler done) override {
    socket_.async_read_some(
        asio::buffer(buffer_),
        [this, done = std::move(done)](boost::system::error_code ec, std::size_t n) {
          done(ec, std::string_view(buffer_.data(), ec ? 0 : n));
        });
  }
  std::size_t write_now(const std::vector<asio::const_buffer>& chunks) override {
    boost::system::error_code ec;
    if (!socket_.non_blocking()) socket_.non_blocking(true, ec);
    const std::size_t n = ec ? 0 : socket_.write_some(chunks, ec);
    return ec ? 0 : n;  // an error shows in the asynchronous write that follows
  }
  void async_write(const std::vector<asio::const_buffer>& chunks, WriteHandler done) override {
    asio::async_write(
        socket_, chunks,
        [done = std::move(done)](boost::system::error_code ec, std::size_t) { done(ec); });
  }
  void close() override {
    boost::system::error_code ignored;
    socket_.shutdown(stream::socket::shutdown_both, ignored);
    socket_.close(ignored);
  }

 private:
  stream::socket socket_;
  std::array<char, 64 * 1024> buffer_{};
};

void Server::Impl::accept() {
  acceptor.async_accept(
      [self = shared_from_this()](boost::system::error_code ec, stream::socket socket) {
        if (!self->running) return;
        if (ec) {
          if (ec == asio::error::operation_aborted) return;
          spdlog::warn("api: accept on {}: {}", self->server->options_.socket_path, ec.message());
        } else {
          self->admit_socket(std::move(socket));
        }
        self->accept();
      });
}

void Server::Impl::admit_socket(stream::socket socket) {
  const auto& opt = server->options_;
  ClientInfo info;
  info.id = next_id++;
  info.connected = std::chrono::system_clock::now();
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(socket.native_handle(), SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0) {
    info.pid = cred.pid;
    info.uid = cred.uid;
    info.gid = cred.gid;
  }

  std::string refusal;
  if (opt.allowed_uids.empty() && opt.allowed_gids.empty()) {
    if (info.uid != 0 && info.uid != ::geteuid())
      refusal = fmt::format(
          "uid {} may not use rigd on {}: only uid {} and root are allowed; "
          "list your uid or group in the daemon's api.allowed_uids/gids",
          info.uid, opt.socket_path, ::geteuid());
  } else {
    bool allowed = std::find(opt.allowed_uids.begin(), opt.allowed_uids.end(), info.uid) !=
                   opt.allowed_uids.end();
    if (!allowed && !opt.allowed_gids.empty()) {
      auto groups = supplementary_groups(info.pid);
      groups.push_back(info.gid);
      for (gid_t g : groups)
        allowed = allowed || std::find(opt.allowed_gids.begin(), opt.allowed_gids.end(), g) !=
                                 opt.allowed_gids.end();
    }
    if (!allowed)
      refusal = fmt::format(
          "uid {} (gid {}) may not use rigd on {}: allowed uids [{}], gids [{}]; "
          "ask the rig's administrator to add you",
          info.uid, info.gid, opt.socket_path, fmt::join(opt.allowed_uids, ", "),
          fmt::join(opt.allowed_gids, ", "));
  }
  admit(std::make_unique<SocketTransport>(std::move(socket)), std::move(info), {},
        std::move(refusal));
}

Result<void> Server::start() {
  namespace fs = std::filesystem;
  const std::string& path = options_.socket_path;
  if (!options_.tcp_listen.empty())
    return Error(Errc::invalid_argument,
                 "api.tcp_listen '" + options_.tcp_listen +
                     "': a TCP listener is not yet supported; use the Unix socket (forward it "
                     "with `ssh -L /tmp/rigd.sock:" +
                     path + "` for remote access)");
  if (impl_->running) return ok();
  if (path.empty()) return Error(Errc::invalid_argument, "the control socket path is empty");
  if (path.size() >= sizeof(sockaddr_un::sun_path))
    return Error(Errc::invalid_argument,
                 fmt::format("socket path '{}' is {} bytes long; Unix sockets allow {}: choose a "
                             "shorter path",
                             path, path.size(), sizeof(sockaddr_un::sun_path) - 1));

  fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec)
      return Error(Errc::io, fmt::format("cannot create the socket directory {}: {}; create it "
                                         "(systemd: RuntimeDirectory=rig) or pass --socket",
                                         parent.string(), ec.message()));
  }

  switch (probe_socket(path)) {
    case Probe::live:
      return Error(Errc::busy, "another rigd is already listening on " + path +
                                   "; stop it first or pass --socket");
    case Probe::not_socket:
      return Error(Errc::invalid_argument,
                   path + " exists and is not a socket; remove it or choose another --socket");
    case Probe::dead:
      if (::unlink(path.c_str()) != 0)
        return Error(Errc::io,
                     fmt::format("cannot remove the stale socket {}: {}", path, errno_text(errno)));
      spdlog::info("api: removed the stale socket {} (no daemon answered on it)", path);
      break;
    case Probe::absent:
      break;
  }

  gid_t group = static_cast<gid_t>(-1);
  if (!options_.socket_group.empty()) {
    std::vector<char> buf(16384);
    struct group gr {
    }, *found = nullptr;
    while (::getgrnam_r(options_.socket_group.c_str(), &gr, buf.data(), buf.size(), &found) ==
               ERANGE &&
           buf.size() < (1u << 20))
      buf.resize(buf.size() * 2);
    if (!found)
      return Error(
          Errc::invalid_argument,
          fmt::format("socket group '{}' does not exist; create it (groupadd {}) or "
                      "change api.group in the configuration (docs/daemon.md, Lab bring-up)",
                      options_.socket_group, options_.socket_group));
    group = gr.gr_gid;
  }

  boost::system::error_code ec;
  auto& acceptor = impl_->acceptor;
  acceptor.open(stream(), ec);
  if (!ec) acceptor.bind(stream::endpoint(path), ec);
  if (ec) {
    boost::system::error_code ignored;
    acceptor.close(ignored);
    return Error(Errc::io,
                 fmt::format("cannot create the control socket {}: {}", path, ec.message()));
  }
  auto fail = [&](std::string message) -> Result<void> {
    boost::system::error_code ignored;
    acceptor.close(ignored);
    ::unlink(path.c_str());
    return Error(Errc::io, std::move(message));
  };
  if (::chmod(path.c_str(), options_.socket_mode) != 0)
    return fail(fmt::format("cannot set mode {:o} on {}: {}", options_.socket_mode, path,
                            errno_text(errno)));
  if (group != static_cast<gid_t>(-1) && ::chown(path.c_str(), static_cast<uid_t>(-1), group) != 0)
    return fail(
        fmt::format("cannot give {} to group '{}': {}; run rigd as root or as a member "
                    "of that group",
                    path, options_.socket_group, errno_text(errno)));
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    impl_->socket_inode = st.st_ino;
    impl_->socket_dev = st.st_dev;
  }
  acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return fail(fmt::format("cannot listen on {}: {}", path, ec.message()));
  impl_->running = true;
  spdlog::info("api: listening on {} (mode {:o})", path, options_.socket_mode);
  impl_->accept();
  return ok();
}

void Server::stop() {
  if (!impl_->running) return;
  impl_->running = false;
  boost::system::error_code ignored;
  impl_->acceptor.close(ignored);
  auto connections = impl_->connections;
  for (auto& [id, c] : connections)
    c->shutdown();
  impl_->connections.clear();
  struct stat st {};
  if (::stat(options_.socket_path.c_str(), &st) == 0 && st.st_ino == impl_->socket_inode &&
      st.st_dev == impl_->socket_dev)
    ::unlink(options_.socket_path.c_str());
}

}  // namespace rig::api
