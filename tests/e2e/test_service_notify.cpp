// rigd's systemd notify protocol (rig/daemon/service_notify.hpp) against a NOTIFY_SOCKET of the
// test's own: READY=1 only once the control socket accepts connections, STATUS= following a
// procedure run step by step, WATCHDOG=1 at half of WATCHDOG_USEC, STOPPING=1 at SIGTERM. And
// the pure parts: the STATUS= text and the journal priorities.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "rig/daemon/journal_log.hpp"
#include "rig/daemon/service_notify.hpp"
#include "rig_harness.hpp"

namespace rig::e2e {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

int unix_socket(int type, const fs::path& path, bool bind_it) {
  int fd = ::socket(AF_UNIX, type | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
  int rc = bind_it ? ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr)
                   : ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  if (rc != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// The service manager's side: every datagram with its arrival time; at READY=1 it checks at once
// that rigd's control socket accepts a connection.
struct NotifyListener {
  struct Message {
    Clock::time_point at;
    std::string text;
  };
  fs::path path, api_socket;
  int fd = -1;
  std::thread thread;
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::vector<Message> messages;
  std::atomic<int> ready_connect{-1};  ///< -1 no READY yet, 1 the socket accepted, 0 it did not

  NotifyListener(fs::path p, fs::path api) : path(std::move(p)), api_socket(std::move(api)) {
    fd = unix_socket(SOCK_DGRAM, path, true);
    timeval tv{0, 100000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    thread = std::thread([this] {
      char buf[4096];
      while (!stop) {
        ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n <= 0) continue;
        std::string text(buf, static_cast<std::size_t>(n));
        if (text.find("READY=1") != std::string::npos && ready_connect < 0) {
          int c = unix_socket(SOCK_STREAM, api_socket, false);
          ready_connect = c >= 0 ? 1 : 0;
          if (c >= 0) ::close(c);
        }
        std::lock_guard lock(mutex);
        messages.push_back({Clock::now(), text});
      }
    });
  }
  ~NotifyListener() {
    stop = true;
    thread.join();
    ::close(fd);
    fs::remove(path);
  }
  std::vector<Message> snapshot() {
    std::lock_guard lock(mutex);
    return messages;
  }
  bool wait_for(const std::string& needle, std::chrono::seconds timeout) {
    auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      for (const auto& m : snapshot())
        if (m.text.find(needle) != std::string::npos) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }
  std::vector<std::string> statuses() {
    std::vector<std::string> out;
    for (const auto& m : snapshot()) {
      auto at = m.text.find("STATUS=");
      if (at == std::string::npos) continue;
      auto end = m.text.find('\n', at);
      out.push_back(m.text.substr(at + 7, end == std::string::npos ? end : end - at - 7));
    }
    return out;
  }
};

TEST(ServiceNotify, ReadyStatusWatchdogAndStoppingFromARealRigd) {
  RigHarness rig;
  ASSERT_TRUE(rig.ok()) << rig.failure();
  ASSERT_EQ(rig.stop_rigd(SIGTERM), 0);

  fs::path notify = fs::temp_directory_path() / ("rig-notify-" + std::to_string(::getpid()));
  NotifyListener listener(notify, rig.dir() / "rigd.sock");
  ASSERT_GE(listener.fd, 0) << "cannot bind " << notify;
  constexpr auto watchdog = 1000ms;
  ::setenv("NOTIFY_SOCKET", notify.c_str(), 1);
  ::setenv("WATCHDOG_USEC", std::to_string(watchdog.count() * 1000).c_str(), 1);
  bool started = rig.start_rigd();
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ASSERT_TRUE(started) << rig.failure();

  ASSERT_TRUE(listener.wait_for("READY=1", 20s));
  EXPECT_EQ(listener.ready_connect.load(), 1) << "READY=1 came before the socket listened";
  ASSERT_FALSE(listener.statuses().empty());

  auto run = rig.api().call("procedure.run",
                            {{"path", rig.write_procedure("notify.yaml", R"(name: notify-steps
setup:
  - drives: {on: true}
main:
  - move: {pose: {roll: 0, pitch: 0, heading: 30}, speed_dps: 30, accel_dps2: 30}
  - move: {pose: {roll: 0, pitch: 0, heading: 0}, speed_dps: 30, accel_dps2: 30}
teardown:
  - drives: {on: false}
)")}});
  ASSERT_TRUE(run.ok()) << run.error().message();
  auto end = rig.wait_procedure_end(120s);
  ASSERT_TRUE(end.has_value());
  // The idle after the run: the one sent before it is there from the start.
  auto idle_after_run = [&] {
    const auto s = listener.statuses();
    auto running =
        std::find_if(s.begin(), s.end(), [](const auto& x) { return x.rfind("running ", 0) == 0; });
    return running != s.end() && std::find(running, s.end(), "idle") != s.end();
  };
  for (auto deadline = Clock::now() + 10s; !idle_after_run() && Clock::now() < deadline;)
    std::this_thread::sleep_for(20ms);

  auto statuses = listener.statuses();
  auto has = [&](const std::string& prefix) {
    return std::any_of(statuses.begin(), statuses.end(),
                       [&](const auto& s) { return s.rfind(prefix, 0) == 0; });
  };
  std::string all;
  for (const auto& s : statuses)
    all += s + " | ";
  EXPECT_TRUE(has("running notify-steps step 2/4 (main/1 move pose roll 0 pitch 0 heading 30)"))
      << all;
  EXPECT_TRUE(has("running notify-steps step 3/4 (main/2 move ")) << all;
  auto running = std::find_if(statuses.begin(), statuses.end(),
                              [](const auto& s) { return s.rfind("running ", 0) == 0; });
  ASSERT_NE(running, statuses.end()) << all;
  EXPECT_NE(std::find(running, statuses.end(), "idle"), statuses.end()) << all;

  // WATCHDOG=1 at about half the interval, never a gap systemd would take for a hung loop.
  std::vector<Clock::time_point> pings;
  for (const auto& m : listener.snapshot())
    if (m.text.find("WATCHDOG=1") != std::string::npos) pings.push_back(m.at);
  ASSERT_GE(pings.size(), 4u);
  std::vector<double> gaps;
  for (std::size_t i = 1; i < pings.size(); ++i)
    gaps.push_back(std::chrono::duration<double>(pings[i] - pings[i - 1]).count());
  std::sort(gaps.begin(), gaps.end());
  EXPECT_GT(gaps[gaps.size() / 2], 0.3);
  EXPECT_LT(gaps[gaps.size() / 2], 0.8);
  EXPECT_LT(gaps.back(), 1.0) << "a watchdog gap longer than WATCHDOG_USEC";

  EXPECT_EQ(rig.stop_rigd(SIGTERM), 0);
  EXPECT_TRUE(listener.wait_for("STOPPING=1", 5s));
}

TEST(ServiceNotify, StatusTextNamesTheRigState) {
  using nlohmann::json;
  json ok = {{"table", {{"connected", true}, {"fault", false}, {"estop_ok", true}}}};
  EXPECT_EQ(daemon::service_status(ok, {{"running", false}}, 0), "idle");
  EXPECT_EQ(daemon::service_status(ok,
                                   {{"running", true},
                                    {"name", "full-calibration"},
                                    {"step", "main/3 capture roll180"},
                                    {"index", 5}},
                                   23),
            "running full-calibration step 5/23 (main/3 capture roll180)");
  json estop = {{"table", {{"connected", true}, {"estop_ok", false}}},
                {"supervisor", {{"last_stop_reason", "e-stop pressed"}}}};
  EXPECT_EQ(daemon::service_status(estop, {{"running", false}}, 0), "stopped: e-stop pressed");
  json lost = {{"table", {{"connected", false}}},
               {"supervisor", {{"last_stop_reason", "Modbus link lost"}}}};
  EXPECT_EQ(daemon::service_status(lost, {{"running", false}}, 0),
            "stopped: the table is not connected (Modbus link lost)");
  // A bench without a table (table: none) is idle, not stopped for want of one.
  json bench = {{"table", {{"present", false}, {"connected", false}}}};
  EXPECT_EQ(daemon::service_status(bench, {{"running", false}}, 0), "idle (no table)");
}

TEST(ServiceNotify, JournalPrioritiesFollowTheLevels) {
  EXPECT_EQ(daemon::syslog_priority(spdlog::level::critical), 2);
  EXPECT_EQ(daemon::syslog_priority(spdlog::level::err), 3);
  EXPECT_EQ(daemon::syslog_priority(spdlog::level::warn), 4);
  EXPECT_EQ(daemon::syslog_priority(spdlog::level::info), 6);
  EXPECT_EQ(daemon::syslog_priority(spdlog::level::debug), 7);
  ::setenv("JOURNAL_STREAM", "1:2", 1);  // not our stdout or stderr
  EXPECT_FALSE(daemon::logging_to_journal());
  ::unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(daemon::logging_to_journal());
}

// stdout on a file that JOURNAL_STREAM names, as systemd sets it up: "<N>message" lines, no
// timestamp of rigd's own.
TEST(ServiceNotify, JournalLinesCarryThePriorityAndNoTimestamp) {
  fs::path file = fs::temp_directory_path() / ("rig-journal-" + std::to_string(::getpid()));
  std::fflush(stdout);
  int saved = ::dup(1);
  int fd = ::open(file.c_str(), O_CREAT | O_TRUNC | O_WRONLY | O_CLOEXEC, 0600);
  ASSERT_GE(fd, 0);
  ::dup2(fd, 1);
  struct stat st {};
  ::fstat(fd, &st);
  ::setenv("JOURNAL_STREAM", (std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino)).c_str(),
           1);
  bool journal = daemon::logging_to_journal();
  daemon::setup_logging(spdlog::level::info);
  spdlog::warn("table link lost");
  spdlog::info("rigd listening");
  spdlog::debug("not shown");
  spdlog::default_logger()->flush();
  std::fflush(stdout);
  ::dup2(saved, 1);
  ::close(saved);
  ::close(fd);
  ::unsetenv("JOURNAL_STREAM");
  spdlog::set_pattern("%+");
  EXPECT_TRUE(journal);
  std::ifstream in(file);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  fs::remove(file);
  EXPECT_EQ(text, "<4>table link lost\n<6>rigd listening\n");
}

}  // namespace
}  // namespace rig::e2e
