// The pool of heavy requests: jobs run off the loop and come back on it, a full pool and a
// client at its most are refused at once (1008) and say why, a client that leaves has its jobs
// cancelled (waiting ones never run, running ones see it), the daemon's own work always runs.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "rig/api/job_pool.hpp"
#include "rig/api/rpc.hpp"

namespace {

using namespace std::chrono_literals;
using rig::api::JobPool;

/// A gate the test opens: jobs wait on it, so that the pool's occupation is the test's to set.
struct Gate {
  std::mutex mutex;
  std::condition_variable changed;
  bool open = false;
  int waiting = 0;
  void wait() {
    std::unique_lock lock(mutex);
    ++waiting;
    changed.notify_all();
    changed.wait(lock, [this] { return open; });
  }
  void release() {
    std::lock_guard lock(mutex);
    open = true;
    changed.notify_all();
  }
  bool until_waiting(int n) {
    std::unique_lock lock(mutex);
    return changed.wait_for(lock, 10s, [&] { return waiting >= n; });
  }
};

class JobPoolTest : public ::testing::Test {
 protected:
  // Runs the loop until `cond()` or 10 s.
  template <class C>
  bool until(C cond) {
    auto deadline = std::chrono::steady_clock::now() + 10s;
    while (!cond() && std::chrono::steady_clock::now() < deadline)
      io_.run_for(10ms);
    return cond();
  }
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_ =
      boost::asio::make_work_guard(io_);
  Gate gate_;
};

TEST_F(JobPoolTest, ItsThreadsYieldTheCpu) {
  JobPool pool(io_.get_executor(), {.threads = 1, .max_jobs = 4, .per_client = 2, .nice = 10});
  int nice = 0;
  bool done = false;
  ASSERT_TRUE(pool.submit(
                      1, "nice",
                      [&](const JobPool::Cancel&) {
                        nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
                      },
                      [&] { done = true; })
                  .ok());
  ASSERT_TRUE(until([&] { return done; }));
  EXPECT_GE(nice, 10);
}

TEST_F(JobPoolTest, AJobRunsOffTheLoopAndItsDoneOnIt) {
  JobPool pool(io_.get_executor(), {.threads = 2, .max_jobs = 4, .per_client = 2});
  const auto loop = std::this_thread::get_id();
  std::thread::id ran_on;
  std::thread::id done_on;
  int answer = 0;
  ASSERT_TRUE(pool.submit(
                      7, "sum",
                      [&](const JobPool::Cancel&) {
                        ran_on = std::this_thread::get_id();
                        answer = 6 * 7;
                      },
                      [&] { done_on = std::this_thread::get_id(); })
                  .ok());
  EXPECT_EQ(pool.jobs(), 1u);
  EXPECT_EQ(pool.jobs_of(7), 1u);
  ASSERT_TRUE(until([&] { return done_on != std::thread::id(); }));
  EXPECT_NE(ran_on, loop);
  EXPECT_EQ(done_on, loop);
  EXPECT_EQ(answer, 42);
  EXPECT_EQ(pool.jobs(), 0u);
}

TEST_F(JobPoolTest, AFullPoolAnswersBusyAtOnce) {
  JobPool pool(io_.get_executor(), {.threads = 2, .max_jobs = 3, .per_client = 3});
  for (std::uint64_t client = 1; client <= 3; ++client)
    ASSERT_TRUE(pool.submit(client, "plan", [&](const JobPool::Cancel&) { gate_.wait(); }).ok());
  ASSERT_TRUE(gate_.until_waiting(2));  // two run, one waits for a thread
  const auto t0 = std::chrono::steady_clock::now();
  auto refused = pool.submit(4, "sessions.list", [](const JobPool::Cancel&) {});
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 100ms);  // no stall: refused at once
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(rig::api::rpc_code(refused.error()), 1008);
  EXPECT_EQ(refused.error().message(), "rigd is busy with 3 heavy requests: try again in a moment");
  // A page of the dashboard (no client) is refused the same way.
  EXPECT_FALSE(pool.submit(std::nullopt, "report", [](const JobPool::Cancel&) {}).ok());
  gate_.release();
  ASSERT_TRUE(until([&] { return pool.jobs() == 0; }));
  EXPECT_TRUE(pool.submit(4, "sessions.list", [](const JobPool::Cancel&) {}).ok());
}

TEST_F(JobPoolTest, OneClientHasAtMostItsShareAndIsToldWhatItHasRunning) {
  JobPool pool(io_.get_executor(), {.threads = 3, .max_jobs = 8, .per_client = 2});
  ASSERT_TRUE(pool.submit(5, "procedure.plan", [&](const JobPool::Cancel&) { gate_.wait(); }).ok());
  ASSERT_TRUE(pool.submit(5, "sessions.list", [&](const JobPool::Cancel&) { gate_.wait(); }).ok());
  auto third = pool.submit(5, "procedure.validate", [](const JobPool::Cancel&) {});
  ASSERT_FALSE(third.ok());
  EXPECT_EQ(rig::api::rpc_code(third.error()), 1008);
  EXPECT_EQ(third.error().message(),
            "this client has 2 heavy requests running already (procedure.plan, sessions.list), "
            "the most one client may have: wait for an answer before asking for "
            "procedure.validate");
  // Another client is not held back by it.
  bool other = false;
  ASSERT_TRUE(pool.submit(
                      6, "sessions.show", [](const JobPool::Cancel&) {}, [&] { other = true; })
                  .ok());
  gate_.release();
  EXPECT_TRUE(until([&] { return other; }));
  ASSERT_TRUE(until([&] { return pool.jobs() == 0; }));
}

TEST_F(JobPoolTest, AClientThatLeavesHasItsJobsCancelled) {
  JobPool pool(io_.get_executor(), {.threads = 1, .max_jobs = 8, .per_client = 2});
  // The running job checks its flag between parts of its work, as a long loop does.
  std::atomic<bool> saw_cancel{false}, second_ran{false};
  bool first_done = false, second_done = false;
  ASSERT_TRUE(pool.submit(
                      3, "procedure.plan",
                      [&](const JobPool::Cancel& cancel) {
                        gate_.wait();
                        for (int k = 0; k < 1000 && !cancel.requested(); ++k)
                          std::this_thread::sleep_for(10ms);
                        saw_cancel = cancel.requested();
                        EXPECT_FALSE(cancel.check().ok());
                      },
                      [&] { first_done = true; })
                  .ok());
  // Waiting behind it on the one thread: must never run.
  ASSERT_TRUE(pool.submit(
                      3, "sessions.list", [&](const JobPool::Cancel&) { second_ran = true; },
                      [&] { second_done = true; })
                  .ok());
  ASSERT_TRUE(gate_.until_waiting(1));
  pool.cancel(3);
  gate_.release();
  ASSERT_TRUE(until([&] { return pool.jobs() == 0; }));
  EXPECT_TRUE(saw_cancel);
  EXPECT_FALSE(second_ran);
  EXPECT_FALSE(first_done);  // their results are dropped
  EXPECT_FALSE(second_done);
}

// One job by its id (a dashboard page whose browser left): it never runs, its done never
// runs, the jobs beside it do; an id that has ended is ignored; the pool counts the cancels.
TEST_F(JobPoolTest, OneJobIsCancelledByItsId) {
  JobPool pool(io_.get_executor(), {.threads = 1, .max_jobs = 8, .per_client = 2});
  ASSERT_TRUE(pool.submit(1, "procedure.plan", [&](const JobPool::Cancel&) { gate_.wait(); }).ok());
  bool page_ran = false, page_done = false, other_done = false;
  auto page = pool.submit(
      std::nullopt, "the report page of session a",
      [&](const JobPool::Cancel&) { page_ran = true; }, [&] { page_done = true; });
  auto other = pool.submit(
      std::nullopt, "the report page of session b", [](const JobPool::Cancel&) {},
      [&] { other_done = true; });
  ASSERT_TRUE(page.ok() && other.ok());
  EXPECT_NE(*page, *other);
  ASSERT_TRUE(gate_.until_waiting(1));
  pool.cancel_job(*page);
  pool.cancel_job(*page);  // once is counted
  EXPECT_EQ(pool.cancelled(), 1u);
  gate_.release();
  ASSERT_TRUE(until([&] { return pool.jobs() == 0; }));
  EXPECT_FALSE(page_ran);
  EXPECT_FALSE(page_done);
  EXPECT_TRUE(other_done);
  pool.cancel_job(*other);  // ended: nothing to cancel
  EXPECT_EQ(pool.cancelled(), 1u);
}

TEST_F(JobPoolTest, TheDaemonsOwnWorkIsNeverRefusedAndGoesFirst) {
  JobPool pool(io_.get_executor(), {.threads = 1, .max_jobs = 2, .per_client = 2});
  std::vector<std::string> order;
  std::mutex order_mutex;
  auto note = [&](const std::string& what) {
    std::lock_guard lock(order_mutex);
    order.push_back(what);
  };
  ASSERT_TRUE(pool.submit(1, "a",
                          [&](const JobPool::Cancel&) {
                            gate_.wait();
                            note("a");
                          })
                  .ok());
  ASSERT_TRUE(pool.submit(1, "b", [&](const JobPool::Cancel&) { note("b"); }).ok());
  ASSERT_TRUE(gate_.until_waiting(1));
  EXPECT_FALSE(pool.submit(2, "c", [](const JobPool::Cancel&) {}).ok());  // full
  bool written = false;
  pool.run([&] { note("session end"); }, [&] { written = true; });
  gate_.release();
  ASSERT_TRUE(until([&] { return written && pool.jobs() == 0; }));
  EXPECT_EQ(order, (std::vector<std::string>{"a", "session end", "b"}));
}

TEST_F(JobPoolTest, DestroyedWithJobsWaitingRunsNoDone) {
  bool done = false;
  {
    JobPool pool(io_.get_executor(), {.threads = 1, .max_jobs = 4, .per_client = 4});
    ASSERT_TRUE(pool.submit(1, "a", [&](const JobPool::Cancel&) { gate_.wait(); }).ok());
    ASSERT_TRUE(pool.submit(
                        1, "b", [](const JobPool::Cancel&) {}, [&] { done = true; })
                    .ok());
    ASSERT_TRUE(gate_.until_waiting(1));
    gate_.release();
  }
  io_.run_for(100ms);
  EXPECT_FALSE(done);
}

}  // namespace
