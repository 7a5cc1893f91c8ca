// The attitude publisher (rig/daemon/attitude_publisher.hpp) on a real API server with a real
// client: the attitude text (the values iso_time and fmt give, non-finite angles as null, the
// second's text reused across samples and changed at the next), nothing built for nobody, and
// the table and captures streams.
#include <gtest/gtest.h>

#include <cmath>

#include "api_test_support.hpp"
#include "rig/daemon/attitude_publisher.hpp"
#include "rig/session/session.hpp"

namespace {

using namespace std::chrono_literals;
using json = nlohmann::json;
using rig::daemon::AttitudePublisher;

rig::ins::AttitudeSample sample_at(std::chrono::system_clock::time_point t, double roll) {
  rig::ins::AttitudeSample s;
  s.time = t;
  s.roll_deg = roll;
  s.pitch_deg = -0.25;
  s.heading_deg = 359.5;
  s.status = rig::ins::status_bit::aligned;
  s.counter = 7;
  return s;
}

TEST(AttitudePublisher, TextIsTheSampleAsJson) {
  rig::api::test::TestServer ts;
  AttitudePublisher publisher(ts.server());
  const auto t = std::chrono::system_clock::time_point(std::chrono::milliseconds(1766620841250));
  auto a = json::parse(publisher.attitude_text(sample_at(t, 1.5)));
  EXPECT_EQ(a["time"], rig::daemon::iso_time(t));
  EXPECT_EQ(a["time"], "2025-12-25T00:00:41.250Z");
  EXPECT_EQ(a["roll"], 1.5);
  EXPECT_EQ(a["pitch"], -0.25);
  EXPECT_EQ(a["heading"], 359.5);
  EXPECT_EQ(a["status"], rig::ins::status_bit::aligned);
  EXPECT_EQ(a["counter"], 7);
  EXPECT_EQ(a["aligned"], true);
  EXPECT_EQ(a["compensated"], false);
  // Within the same second, then the next: the second's text follows the sample.
  auto b = json::parse(publisher.attitude_text(sample_at(t + 700ms, NAN)));
  EXPECT_EQ(b["time"], "2025-12-25T00:00:41.950Z");
  EXPECT_TRUE(b["roll"].is_null());
  auto c = json::parse(publisher.attitude_text(sample_at(t + 800ms, 2)));
  EXPECT_EQ(c["time"], rig::daemon::iso_time(t + 800ms));
  // Before the epoch the second rounds down (a clock set wrong must not print nonsense).
  const auto before = std::chrono::system_clock::time_point(std::chrono::milliseconds(-1));
  EXPECT_EQ(json::parse(publisher.attitude_text(sample_at(before, 0)))["time"],
            "1969-12-31T23:59:59.999Z");
}

TEST(AttitudePublisher, PublishesToSubscribersOnly) {
  rig::api::test::TestServer ts({}, [](rig::api::Server& s) {
    for (const char* stream : {"attitude", "table", "captures"})
      s.add_stream(stream);
  });
  ASSERT_TRUE(ts.started());
  AttitudePublisher publisher(ts.server());
  int status_reads = 0;
  auto status = [&]() -> std::optional<rig::table::TableStatus> {
    ++status_reads;
    rig::table::TableStatus s;
    s.axes.push_back({});
    s.drives_enabled = true;
    return s;
  };
  ts.loop().on_loop([&] {
    publisher.table(status);  // nobody listens: the status is not even read
    return 0;
  });
  EXPECT_EQ(status_reads, 0);

  auto c = ts.connect();
  ASSERT_TRUE(c.call("subscribe", {{"streams", {"attitude", "table", "captures"}}}));
  ts.loop().on_loop([&] {
    publisher.sample(sample_at(std::chrono::system_clock::now(), 3));
    publisher.table(status);
    publisher.capture({{"name", "c1"}});
    return 0;
  });
  std::map<std::string, json> got;
  for (int i = 0; i < 3; ++i) {
    auto n = c.next_notification(5s);
    ASSERT_TRUE(n && *n);
    got[(*n)->method] = (*n)->params;
  }
  EXPECT_EQ(got["attitude"]["roll"], 3);
  EXPECT_EQ(got["table"]["drives_enabled"], true);
  EXPECT_EQ(got["table"]["axes"].size(), 1u);
  EXPECT_EQ(got["captures"]["name"], "c1");
  EXPECT_EQ(status_reads, 1);
}

}  // namespace
