// The prompt desk (rig/daemon/prompt_desk.hpp) on its own loop: one open prompt at a time, its
// answer (confirm, abort, a wrong id), its timeout, its close, and the events of each.
#include <gtest/gtest.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>

#include "rig/daemon/prompt_desk.hpp"

namespace {

using namespace std::chrono_literals;
using json = nlohmann::json;
using rig::Errc;
using rig::daemon::PromptDesk;
using rig::daemon::Severity;
using rig::procedure::PromptAnswer;
using rig::procedure::PromptRequest;

class PromptDeskTest : public ::testing::Test {
 protected:
  PromptRequest request(double timeout_s = 600) {
    PromptRequest r;
    r.step = "main/3";
    r.name = "turn-180";
    r.text = "turn the fixture to 180";
    r.timeout = rig::procedure::Seconds(timeout_s);
    return r;
  }
  void open(const std::string& id, double timeout_s = 600) {
    desk_.open(request(timeout_s), id, [this](rig::Result<PromptAnswer> a) { got_ = a; });
  }
  PromptAnswer answer(const std::string& id, bool confirmed) {
    PromptAnswer a;
    a.prompt_id = id;
    a.confirmed = confirmed;
    a.by = "uid 1000";
    a.via = "unix";
    return a;
  }

  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> guard_ =
      boost::asio::make_work_guard(io_);
  std::vector<std::pair<json, Severity>> events_;
  PromptDesk desk_{io_, [this](json e, Severity s) { events_.emplace_back(std::move(e), s); }};
  std::optional<rig::Result<PromptAnswer>> got_;
};

TEST_F(PromptDeskTest, OpenAnswerConfirm) {
  EXPECT_TRUE(desk_.to_json().is_null());
  open("p1");
  const auto shown = desk_.to_json();
  EXPECT_EQ(shown["prompt_id"], "p1");
  EXPECT_EQ(shown["step"], "main/3");
  EXPECT_TRUE(shown["pose"].is_null());
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].first["kind"], "prompt");
  EXPECT_EQ(events_[0].second, Severity::warn);

  auto a = answer("p1", true);
  a.note = "done by hand";
  auto out = desk_.answer(a);
  ASSERT_TRUE(out) << out.error().message();
  EXPECT_EQ(*out, json({{"prompt_id", "p1"}, {"step", "main/3"}, {"answer", "confirm"}}));
  ASSERT_TRUE(got_ && *got_);
  EXPECT_TRUE((*got_)->confirmed);
  EXPECT_GE((*got_)->answered, (*got_)->opened);
  EXPECT_EQ(events_.back().first["kind"], "prompt_answered");
  EXPECT_EQ(events_.back().first["message"],
            "main/3 turn-180: confirmed by uid 1000: done by hand");
  EXPECT_TRUE(desk_.to_json().is_null());
}

TEST_F(PromptDeskTest, OneAtATimeAndOnlyTheOpenOneIsAnswered) {
  open("p1");
  std::optional<rig::Result<PromptAnswer>> second;
  desk_.open(request(), "p2", [&](rig::Result<PromptAnswer> a) { second = a; });
  ASSERT_TRUE(second && !*second);
  EXPECT_EQ(second->error().code(), Errc::busy);
  auto wrong = desk_.answer(answer("p2", true));
  ASSERT_FALSE(wrong);
  EXPECT_EQ(wrong.error().code(), Errc::not_found);
  EXPECT_NE(wrong.error().message().find("the open prompt is 'p1' at main/3"), std::string::npos);
  EXPECT_FALSE(got_);
  auto aborted = desk_.answer(answer("p1", false));
  ASSERT_TRUE(aborted);
  EXPECT_EQ((*aborted)["answer"], "abort");
  ASSERT_TRUE(got_ && *got_);
  EXPECT_FALSE((*got_)->confirmed);
  auto none = desk_.answer(answer("p1", true));
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message().find("no prompt is open"), std::string::npos);
}

TEST_F(PromptDeskTest, TimesOutNamingTheStep) {
  open("p1", 0.05);
  for (int i = 0; i < 50 && !got_; ++i)
    io_.run_for(10ms);
  ASSERT_TRUE(got_ && !*got_);
  EXPECT_EQ(got_->error().code(), Errc::timeout);
  EXPECT_EQ(got_->error().message(), "prompt 'turn-180' at main/3 was not answered within 0.05 s");
  EXPECT_EQ(events_.back().first["kind"], "prompt_timeout");
  EXPECT_EQ(events_.back().second, Severity::error);
  EXPECT_TRUE(desk_.to_json().is_null());
}

TEST_F(PromptDeskTest, CloseAnswersAbortedOnlyForTheOpenId) {
  open("p1");
  desk_.close("p0", "an older prompt");  // not the open one: nothing
  EXPECT_FALSE(got_);
  desk_.close("", "run aborted");
  ASSERT_TRUE(got_ && !*got_);
  EXPECT_EQ(got_->error().code(), Errc::aborted);
  EXPECT_EQ(got_->error().message(), "run aborted");
  EXPECT_EQ(events_.back().first["kind"], "prompt_closed");
  io_.run_for(20ms);  // the cancelled timer answers nothing more
  desk_.close("", "again");
  EXPECT_EQ(events_.back().first["message"], "run aborted");
}

}  // namespace
