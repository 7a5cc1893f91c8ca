#pragma once
// A thread for one blocking Modbus device. libmodbus blocks and a `modbus_t` is not
// thread-safe, so each device (the table, the relay) lives on its own worker: the daemon's loop
// hands it a job, the job runs on the worker's thread, and its result comes back on the loop.
// Jobs run one at a time, in the order they were queued.
//
// Worked example (on the loop thread):
//
//   rig::daemon::ModbusWorker worker(io.get_executor(), "table");
//   worker.run([&table] { return table.read_status(); },          // on the worker thread
//              [](rig::Result<rig::table::TableStatus> s) { ... });  // back on the loop
//
// The destructor finishes the job in progress, drops the queued ones and joins the thread.
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>

namespace rig::daemon {

class ModbusWorker {
 public:
  ModbusWorker(boost::asio::any_io_executor loop, std::string name)
      : loop_(std::move(loop)),
        name_(std::move(name)),
        guard_(boost::asio::make_work_guard(io_)),
        thread_([this] { io_.run(); }) {}

  ~ModbusWorker() { shutdown(); }
  ModbusWorker(const ModbusWorker&) = delete;
  ModbusWorker& operator=(const ModbusWorker&) = delete;

  const std::string& name() const { return name_; }

  /// Runs `job()` on the worker thread, then `done(result)` on the loop. A job returning void
  /// calls `done()` without arguments.
  template <class Job, class Done>
  void run(Job job, Done done) {
    boost::asio::post(io_, [this, job = std::move(job), done = std::move(done)]() mutable {
      if constexpr (std::is_void_v<std::invoke_result_t<Job&>>) {
        job();
        boost::asio::post(loop_, std::move(done));
      } else {
        auto result = job();
        boost::asio::post(loop_, [done = std::move(done), result = std::move(result)]() mutable {
          done(std::move(result));
        });
      }
    });
  }

  /// Runs `job()` on the worker thread and nothing on the loop (fire and forget).
  template <class Job>
  void post(Job job) {
    boost::asio::post(io_, std::move(job));
  }

  /// Finishes the job in progress, drops the queued ones, joins. Idempotent.
  void shutdown() {
    if (!thread_.joinable()) return;
    guard_.reset();
    io_.stop();
    thread_.join();
  }

  /// Waits until every job queued so far has run, then stops (used at teardown so the final
  /// stop command is sent before the link closes).
  void drain_and_shutdown() {
    if (!thread_.joinable()) return;
    guard_.reset();
    thread_.join();
  }

 private:
  boost::asio::any_io_executor loop_;
  std::string name_;
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_;
  std::thread thread_;
};

}  // namespace rig::daemon
