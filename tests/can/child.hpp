#pragma once
// Test helper: a child process with its stdout (and stderr) on a non-blocking pipe, read line by
// line while the test runs its own io_context; killed and reaped on destruction.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace rig::test {

class Child {
 public:
  /// Starts `argv[0]` (an absolute path) with `argv`. `ok()` is false if it could not start.
  explicit Child(std::vector<std::string> argv) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], 1);
      dup2(fds[1], 2);
      std::vector<char*> args;
      for (auto& a : argv)
        args.push_back(a.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    close(fds[1]);
    fd_ = fds[0];
    fcntl(fd_, F_SETFL, O_NONBLOCK);
  }
  ~Child() {
    if (pid_ > 0 && !status_) {
      kill(pid_, SIGKILL);
      int st = 0;
      waitpid(pid_, &st, 0);
    }
    if (fd_ >= 0) close(fd_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool ok() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }

  /// Reads what is available; returns the complete lines received so far.
  const std::vector<std::string>& lines() {
    char buf[4096];
    for (;;) {
      const auto n = read(fd_, buf, sizeof buf);
      if (n <= 0) break;
      partial_.append(buf, static_cast<std::size_t>(n));
    }
    for (auto nl = partial_.find('\n'); nl != std::string::npos; nl = partial_.find('\n')) {
      lines_.push_back(partial_.substr(0, nl));
      partial_.erase(0, nl + 1);
    }
    return lines_;
  }
  /// The first line starting with `prefix`, if any arrived.
  std::optional<std::string> line_starting(const std::string& prefix) {
    for (const auto& l : lines())
      if (l.rfind(prefix, 0) == 0) return l;
    return std::nullopt;
  }
  std::string output() {
    std::string all;
    for (const auto& l : lines())
      all += l + "\n";
    return all + partial_;
  }

  /// Non-blocking: the exit status once the child has exited (WEXITSTATUS, or 128+signal).
  std::optional<int> exited() {
    if (status_ || pid_ <= 0) return status_;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_)
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return status_;
  }
  /// Waits up to `timeout` for the exit; nullopt if it is still running.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!exited() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));  // polling interval, not a wait
    return exited();
  }
  void signal(int sig) {
    if (pid_ > 0 && !status_) kill(pid_, sig);
  }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string partial_;
  std::vector<std::string> lines_;
  std::optional<int> status_;
};

}  // namespace rig::test
