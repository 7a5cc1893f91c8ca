#pragma once
// A control-API server on a temporary socket with its event loop on a background thread, for
// the server tests and the rigctl tests.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <chrono>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <thread>

#include "rig/api/client.hpp"
#include "rig/api/server.hpp"

namespace rig::api::test {

using namespace std::chrono_literals;

inline std::string make_temp_dir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "rig-api-XXXXXX").string();
  char* made = ::mkdtemp(tmpl.data());
  EXPECT_NE(made, nullptr);
  return tmpl;
}

/// Waits for `condition` up to `deadline`, polling; returns whether it became true.
inline bool eventually(const std::function<bool()>& condition,
                       std::chrono::milliseconds deadline = 5s) {
  auto end = std::chrono::steady_clock::now() + deadline;
  while (std::chrono::steady_clock::now() < end) {
    if (condition()) return true;
    std::this_thread::yield();
  }
  return condition();
}

class Loop {
 public:
  Loop() : guard_(io_.get_executor()) {}
  ~Loop() { join(); }

  boost::asio::io_context& io() { return io_; }
  void run() {
    thread_ = std::thread([this] { io_.run(); });
  }
  /// Runs `fn` on the loop thread and waits for it.
  template <class F>
  auto on_loop(F fn) -> decltype(fn()) {
    std::packaged_task<decltype(fn())()> task(std::move(fn));
    auto done = task.get_future();
    boost::asio::post(io_, [&task] { task(); });
    return done.get();
  }
  void join() {
    if (!thread_.joinable()) return;
    guard_.reset();
    thread_.join();
  }

 private:
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_;
  std::thread thread_;
};

/// A Server on a temp socket; configure with `setup` before the loop runs.
class TestServer {
 public:
  explicit TestServer(ServerOptions options = {}, const std::function<void(Server&)>& setup = {}) {
    dir_ = make_temp_dir();
    if (options.socket_path.empty() || options.socket_path == ServerOptions{}.socket_path)
      options.socket_path = dir_ + "/rigd.sock";
    server_ = std::make_unique<Server>(loop_.io().get_executor(), options);
    if (setup) setup(*server_);
    started_ = server_->start();
    loop_.run();
  }
  ~TestServer() {
    loop_.on_loop([this] {
      server_->stop();
      server_.reset();
    });
    loop_.join();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  const Result<void>& started() const { return started_; }
  Server& server() { return *server_; }
  Loop& loop() { return loop_; }
  const std::string& path() const { return server_->options().socket_path; }
  const std::string& dir() const { return dir_; }

  Client connect() {
    auto c = Client::connect(path(), 2s);
    EXPECT_TRUE(c.ok()) << (c ? "" : c.error().message());
    return c ? std::move(*c) : Client();
  }

 private:
  std::string dir_;
  Loop loop_;
  std::unique_ptr<Server> server_;
  Result<void> started_;
};

}  // namespace rig::api::test
