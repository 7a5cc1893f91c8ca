// The one writer of the INS's parameters, upload_parameter_set, step by step on the fake rig:
// what it calls in which order, the measurements it records, and where each failed read of
// the INS ends the sequence (what it says, what was written and stored by then).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fake_rig.hpp"
#include "rig/procedure/upload.hpp"

namespace rp = rig::procedure;

namespace {

// The misalignment set and the gyro block in one upload: every step of the sequence.
rp::UploadPlan both_plan() {
  rp::UploadPlan plan;
  plan.set = {0.12, -0.05, 0.2, true};
  plan.from = "m1";
  auto gyro = rig::ins::default_values(*rig::ins::parameter_block("gyro"));
  gyro.enabled = true;
  plan.blocks = {{"gyro", gyro}};
  return plan;
}

std::vector<std::string> names_of(const std::vector<rp::Measurement>& measurements) {
  std::vector<std::string> names;
  for (const auto& m : measurements)
    names.push_back(m.name);
  return names;
}

const std::string kGyro = rig::ins::parameter_block("gyro")->name;

}  // namespace

TEST(Upload, WritesReadsBackStoresRepowersAndChecksTheActiveSetsInThatOrder) {
  rp::testing::FakeRig rig;
  std::vector<rp::Measurement> measurements;
  const auto up = rp::upload_parameter_set(rig, both_plan(), measurements);
  EXPECT_EQ(up.outcome, rp::StepOutcome::pass) << up.message;
  EXPECT_EQ(up.message, "");
  EXPECT_TRUE(up.record.pass);
  EXPECT_TRUE(up.record.stored);
  EXPECT_EQ(rig.calls, (std::vector<std::string>{"write", "write gyro", "store", "power_cycle"}));
  EXPECT_EQ(rig.reads, 10);  // as-found 4, read back 2, as-left 4
  EXPECT_EQ(names_of(measurements),
            (std::vector<std::string>{"roll_deg", "pitch_deg", "yaw_deg", "gyro_in_range",
                                      "read_back_equal", "gyro_read_back_equal", "active_equal",
                                      "stored_crc", "gyro_active_equal", "gyro_stored_crc"}));
  ASSERT_TRUE(up.record.active);
  EXPECT_EQ(*up.record.active, up.record.written);
  ASSERT_EQ(up.record.blocks.size(), 1u);
  EXPECT_EQ(up.record.blocks[0].stored_crc, up.record.blocks[0].expected_crc);
}

struct FailedRead {
  int read;             ///< which read fails (1, 2, ...)
  std::string message;  ///< the whole message of the upload
  int writes, stores;   ///< done by then
};

class UploadRead : public ::testing::TestWithParam<FailedRead> {};

TEST_P(UploadRead, EndsTheSequenceWithWhatItWasDoing) {
  const auto& c = GetParam();
  rp::testing::FakeRig rig;
  rig.fail_read = c.read;
  std::vector<rp::Measurement> measurements;
  const auto up = rp::upload_parameter_set(rig, both_plan(), measurements);
  EXPECT_EQ(up.outcome, rp::StepOutcome::fail);
  EXPECT_EQ(up.message, c.message);
  EXPECT_EQ(up.record.message, c.message);
  EXPECT_FALSE(up.record.pass);
  EXPECT_EQ(rig.reads, c.read);  // nothing is read after the failure
  EXPECT_EQ(rig.writes, c.writes);
  EXPECT_EQ(rig.stores, c.stores);
  EXPECT_EQ(up.record.stored, c.stores > 0);
}

INSTANTIATE_TEST_SUITE_P(
    EachRead, UploadRead,
    ::testing::Values(
        FailedRead{1, "reading the previous pending set: SDO timeout after 500 ms", 0, 0},
        FailedRead{2, "reading the previous active set: SDO timeout after 500 ms", 0, 0},
        FailedRead{3, "reading the previous pending " + kGyro + ": SDO timeout after 500 ms", 0, 0},
        FailedRead{4, "reading the previous active " + kGyro + ": SDO timeout after 500 ms", 0, 0},
        FailedRead{5, "reading the written set back: SDO timeout after 500 ms", 1, 0},
        FailedRead{6, "reading the written " + kGyro + " back: SDO timeout after 500 ms", 2, 0},
        FailedRead{7, "reading the active set after the re-power: SDO timeout after 500 ms", 2, 1},
        FailedRead{8, "reading the stored CRC after the re-power: SDO timeout after 500 ms", 2, 1},
        FailedRead{9,
                   "reading the active " + kGyro + " after the re-power: SDO timeout after 500 ms",
                   2, 1},
        FailedRead{
            10, "reading the stored " + kGyro + " CRC after the re-power: SDO timeout after 500 ms",
            2, 1}),
    [](const ::testing::TestParamInfo<FailedRead>& info) {
      return "Read" + std::to_string(info.param.read);
    });

TEST(Upload, AnAbortedReadBeforeTheFirstWriteIsAnAbortAndWritesNothing) {
  rp::testing::FakeRig rig;
  rig.fail_read = 2;
  rig.fail_read_as = rig::Errc::aborted;
  std::vector<rp::Measurement> measurements;
  const auto up = rp::upload_parameter_set(rig, both_plan(), measurements);
  EXPECT_EQ(up.outcome, rp::StepOutcome::aborted);
  EXPECT_EQ(rig.writes, 0);
}
