#pragma once
// A real PostgreSQL server for tests, started by the test itself from Debian's postgresql-15
// binaries (initdb, pg_ctl) in a temporary directory on a free port, stopped and removed at the
// end. Postgres refuses to run as root: as root the server runs as the unprivileged user
// `nobody` (runuser). `available()` is false (with `why()`) when the binaries are missing.
//
//   PgServer pg;
//   if (!pg.available()) GTEST_SKIP() << pg.why();
//   auto store = rig::records::Store::open({rig::records::Target::Kind::postgresql,
//   pg.conninfo()}); pg.stop();    // the database goes away (immediate shutdown, like a crash)
//   pg.start();   // and comes back with its data
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace rig::test {

class PgServer {
 public:
  PgServer() {
    const std::filesystem::path bin = "/usr/lib/postgresql/15/bin";
    if (!std::filesystem::exists(bin / "initdb") || !std::filesystem::exists(bin / "pg_ctl")) {
      why_ = "PostgreSQL 15 is not installed (scripts/deps installs postgresql-15)";
      return;
    }
    char tmpl[] = "/tmp/rig-pg.XXXXXX";
    if (!::mkdtemp(tmpl)) {
      why_ = "mkdtemp failed";
      return;
    }
    dir_ = tmpl;
    port_ = free_port();
    prefix_ = ::geteuid() == 0 ? "runuser -u nobody -- " : "";
    if (::geteuid() == 0) sh("chown nobody " + dir_.string());
    if (sh(prefix_ + (bin / "initdb").string() + " -D " + (dir_ / "data").string() +
           " -A trust -U rig --no-sync -E UTF8 >" + (dir_ / "initdb.log").string() + " 2>&1") !=
        0) {
      why_ = "initdb failed: see " + (dir_ / "initdb.log").string();
      return;
    }
    if (!start()) why_ = "pg_ctl start failed: see " + (dir_ / "server.log").string();
  }
  ~PgServer() {
    stop();
    if (!dir_.empty() && !std::getenv("RIG_PG_KEEP")) std::filesystem::remove_all(dir_);
  }
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  bool available() const { return why_.empty(); }
  const std::string& why() const { return why_; }
  std::string conninfo() const {
    return "host=127.0.0.1 port=" + std::to_string(port_) + " user=rig dbname=postgres";
  }
  bool start() {
    running_ = sh(prefix_ + "/usr/lib/postgresql/15/bin/pg_ctl -D " + (dir_ / "data").string() +
                  " -w -t 60 -l " + (dir_ / "server.log").string() + " -o \"-p " +
                  std::to_string(port_) + " -k " + dir_.string() +
                  " -c listen_addresses=127.0.0.1 -c fsync=off\" start >/dev/null 2>&1") == 0;
    return running_;
  }
  /// Immediate shutdown: open connections break, as when the server dies.
  void stop() {
    if (!running_) return;
    sh(prefix_ + "/usr/lib/postgresql/15/bin/pg_ctl -D " + (dir_ / "data").string() +
       " -m immediate -w stop >/dev/null 2>&1");
    running_ = false;
  }

 private:
  static int sh(const std::string& command) { return std::system(command.c_str()); }
  static int free_port() {
    int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    return ntohs(a.sin_port);
  }
  std::filesystem::path dir_;
  std::string prefix_, why_;
  int port_ = 0;
  bool running_ = false;
};

}  // namespace rig::test
