// RunControl: a run's session, thread, abort and finish, with the engine on a fake rig.
#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <filesystem>
#include <thread>

#include "../procedure/fake_rig.hpp"
#include "rig/base/json_input.hpp"
#include "rig/daemon/run_control.hpp"
#include "rig/procedure/procedure.hpp"
#include "tests/base/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace rig;
using namespace rig::daemon;
using nlohmann::json;

namespace {

constexpr const char* kProcedure = R"(name: lifecycle
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: booted, timeout_s: 30}
main:
  - move: {pose: {roll: 0, pitch: 0, heading: 90}}
  - capture: {name: level, duration_s: 1}
teardown:
  - power: {on: false}
)";

/// The fake rig, whose wait for the INS blocks until RunControl is asked to abort when `hold`;
/// its progress goes to RunControl on the loop, as DaemonRigOps's does.
class HeldRig : public procedure::testing::FakeRig {
 public:
  HeldRig(boost::asio::io_context& io, RunControl& runs, bool hold)
      : io_(io), runs_(runs), hold_(hold) {}
  void report_progress(const procedure::Progress& p) override {
    boost::asio::post(io_, [this, p] { runs_.progress(p); });
  }
  Result<void> wait_ins(procedure::InsCondition c, procedure::Seconds t) override {
    while (hold_ && !runs_.abort_requested())
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (hold_) return Error(Errc::aborted, runs_.abort_reason());
    return FakeRig::wait_ins(c, t);
  }
  bool abort_requested() const override { return runs_.abort_requested(); }

 private:
  boost::asio::io_context& io_;
  RunControl& runs_;
  bool hold_;
};

class RunControlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.sessions_dir = dir_;
    config_.text = "# the rig's configuration\n";
  }
  std::unique_ptr<RunControl> make(bool hold) {
    RunControl::Rig rig;
    rig.make_ops = [this, hold]() -> std::unique_ptr<procedure::RigOps> {
      return std::make_unique<HeldRig>(io_, *runs_, hold);
    };
    rig.ins_identity = [] { return std::optional<ins::Identity>(ins::Identity{.serial = 987654}); };
    rig.stop_count = [] { return std::uint64_t{3}; };
    rig.record_into = [this](std::shared_ptr<Session> s) { recording_ = s != nullptr; };
    rig.event = [this](const std::string& kind, const std::string&) { events_.push_back(kind); };
    rig.publish_progress = [this](const json&) { ++progress_; };
    rig.record_session = [this](const fs::path& p) -> Result<void> {
      recorded_ = p;
      return ok();
    };
    return std::make_unique<RunControl>(io_, config_, std::move(rig));
  }

  procedure::Procedure procedure() {
    auto v = procedure::validate_text(kProcedure, "lifecycle.yaml", {}, config_.rig_limits());
    EXPECT_TRUE(v.ok()) << procedure::to_string(v.diagnostics);
    return std::move(*v.procedure);
  }

  /// Runs the loop until the run has finished; returns its result.json.
  json run_to_end() {
    json result;
    auto guard = boost::asio::make_work_guard(io_);
    runs_->when_finished([&](const json& r) {
      result = r;
      guard.reset();
    });
    io_.run_for(std::chrono::seconds(30));
    return result;
  }

  rig::test::TempDir dir_{"rig-run-control-test"};
  config::RigConfig config_;
  boost::asio::io_context io_;
  std::unique_ptr<RunControl> runs_;
  std::vector<std::string> events_;
  bool recording_ = false;
  int progress_ = 0;
  fs::path recorded_;
};

TEST_F(RunControlTest, RunsToTheEndAndRecordsTheSession) {
  runs_ = make(false);
  auto started = runs_->start(procedure(), {{"x", "1"}});
  ASSERT_TRUE(started.ok()) << started.error().message();
  const std::string id = (*started)["session"];
  EXPECT_NE(id.find("lifecycle-987654"), std::string::npos) << id;
  EXPECT_TRUE(runs_->running());
  EXPECT_TRUE(recording_);
  EXPECT_EQ(runs_->stops_at_start(), std::uint64_t{3});
  // One run at a time.
  auto second = runs_->start(procedure(), {});
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.error(), Errc::busy);

  json result = run_to_end();
  EXPECT_EQ(result["outcome"], "pass") << result.dump(2);
  EXPECT_EQ(result["session"], id);
  EXPECT_FALSE(runs_->running());
  EXPECT_FALSE(recording_);
  EXPECT_GT(progress_, 0);
  const fs::path session = (*started)["path"].get<std::string>();
  EXPECT_EQ(recorded_, session);
  for (const char* file : {"procedure.yaml", "config.yaml", "parameters.json", "result.json",
                           "report.md", "report.html", "MANIFEST.sha256"})
    EXPECT_TRUE(fs::exists(session / file)) << file;
  EXPECT_TRUE(verify_manifest(session).ok());
  auto status = runs_->status_json();
  EXPECT_EQ(status["running"], false);
  EXPECT_EQ(status["outcome"], "pass");
  EXPECT_EQ(status["session"], id);
  EXPECT_TRUE(runs_->status_summary().is_null());
  EXPECT_EQ(events_.front(), "procedure_started");
  EXPECT_EQ(events_.back(), "procedure_finished");
}

// The time left follows the plan: the plan's time of the steps not done, the current one less
// the time it has run; never more than the plan, never below 0.
TEST_F(RunControlTest, TheTimeLeftFollowsThePlan) {
  for (const bool planned : {true, false}) {
    runs_ = make(true);
    auto proc = procedure();
    std::optional<procedure::Plan> timeline;
    if (planned) {
      procedure::PlanOptions options;
      options.sigmas = false;
      auto plan = procedure::plan_procedure(proc, options);
      ASSERT_TRUE(plan.ok()) << plan.error().message();
      timeline = std::move(*plan);
    }
    ASSERT_TRUE(runs_->start(std::move(proc), {}, json::object(), std::move(timeline)).ok());
    io_.restart();
    {
      auto busy = boost::asio::make_work_guard(io_);
      io_.run_for(std::chrono::milliseconds(300));  // the setup's first steps end; the wait holds
    }
    io_.restart();
    const json t = runs_->timing();
    if (planned) {
      EXPECT_EQ(t["time_left_from"], "plan") << t.dump();
      // Booting 1 s, the move and the 1 s capture are left of the default plan.
      ASSERT_TRUE(t["planned_s"].is_number()) << t.dump();
      ASSERT_TRUE(t["time_left_s"].is_number()) << t.dump();
      EXPECT_GT(t["time_left_s"].get<double>(), 1.0) << t.dump();
      EXPECT_LT(t["time_left_s"].get<double>(), t["planned_s"].get<double>()) << t.dump();
    } else {
      EXPECT_EQ(t["time_left_from"], "pace") << t.dump();
      EXPECT_FALSE(t.contains("planned_s")) << t.dump();
    }
    runs_->abort("test");
    EXPECT_EQ(run_to_end()["outcome"], "aborted");
  }
}

TEST_F(RunControlTest, AnAbortEndsTheRunWithItsReason) {
  runs_ = make(true);
  ASSERT_TRUE(runs_->start(procedure(), {}).ok());
  EXPECT_TRUE(runs_->status_summary()["running"] == true);
  boost::asio::post(io_, [this] {
    EXPECT_TRUE(runs_->abort("procedure.abort by the test"));
    EXPECT_TRUE(runs_->abort("a second reason"));  // the first reason stays
  });
  json result = run_to_end();
  EXPECT_EQ(result["outcome"], "aborted") << result.dump(2);
  EXPECT_EQ(result["reason"], "procedure.abort by the test");
  EXPECT_FALSE(runs_->abort("nothing runs"));
  EXPECT_EQ(std::count(events_.begin(), events_.end(), "abort"), 2);
}

TEST_F(RunControlTest, ASafetyStopIsNewsOncePerRun) {
  runs_ = make(true);
  EXPECT_FALSE(runs_->safety_stop("interlock open"));  // no run: nothing to stop
  ASSERT_TRUE(runs_->start(procedure(), {}).ok());
  EXPECT_FALSE(runs_->safety_stopped());
  boost::asio::post(io_, [this] {
    EXPECT_TRUE(runs_->safety_stop("interlock open: close the enclosure door"));
    EXPECT_FALSE(runs_->safety_stop("e-stop pressed"));
    EXPECT_TRUE(runs_->safety_stopped());
    EXPECT_EQ(runs_->safety_stop_reason(), "interlock open: close the enclosure door");
    runs_->abort("end of the test");
  });
  run_to_end();
}

TEST_F(RunControlTest, RefusesRunsWhenTold) {
  runs_ = make(false);
  runs_->refuse_runs("the daemon is shutting down");
  auto refused = runs_->start(procedure(), {});
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message(), "the daemon is shutting down");
  EXPECT_TRUE(fs::is_empty(dir_));
}

}  // namespace
