// The one session-id resolver: hostile ids never reach outside the sessions directory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "rig/base/session_id.hpp"
#include "tests/base/temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

class SessionId : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(root / "sessions" / good);
    fs::create_directories(root / "elsewhere");
    std::ofstream(root / "elsewhere" / "result.json") << "{}";
    fs::create_directory_symlink(root / "elsewhere", root / "sessions" / linked);
    std::ofstream(root / "sessions" / file_id) << "x";
  }
  rig::test::TempDir root{"rig_session_id"};
  const std::string good = "20261213T004725Z-full-calibration-12345678";
  const std::string linked = "20261213T004726Z-full-calibration-12345678";
  const std::string file_id = "20261213T004727Z-full-calibration-12345678";
};

TEST_F(SessionId, ResolvesAWellFormedId) {
  auto dir = rig::resolve_session_dir(root / "sessions", good);
  ASSERT_TRUE(dir) << dir.error().message();
  EXPECT_EQ(*dir, fs::canonical(root / "sessions" / good));
}

TEST_F(SessionId, RefusesHostileIds) {
  for (std::string id :
       {std::string(), std::string(".."), std::string("../elsewhere"), std::string("/etc"),
        std::string("20261213T004725Z-a/../../elsewhere"), std::string("a\0b", 3),
        std::string(300, 'a'), std::string("20261213T004725Z-x y"), std::string("full-calibration"),
        std::string("20261213T004725Z-\xff")}) {
    auto dir = rig::resolve_session_dir(root / "sessions", id);
    ASSERT_FALSE(dir) << id;
    EXPECT_EQ(dir.error(), rig::Errc::invalid_argument) << id;
    EXPECT_NE(dir.error().message().find("a session id looks like"), std::string::npos)
        << dir.error().message();
  }
}

TEST_F(SessionId, RefusesASymlinkLeadingOutside) {
  auto dir = rig::resolve_session_dir(root / "sessions", linked);
  ASSERT_FALSE(dir);
  EXPECT_EQ(dir.error(), rig::Errc::invalid_argument);
  EXPECT_NE(dir.error().message().find("outside the sessions directory"), std::string::npos)
      << dir.error().message();
}

TEST_F(SessionId, AbsentAndNonDirectory) {
  auto absent = rig::resolve_session_dir(root / "sessions", "20261213T004799Z-x-y");
  ASSERT_FALSE(absent);
  EXPECT_EQ(absent.error(), rig::Errc::not_found);
  auto file = rig::resolve_session_dir(root / "sessions", file_id);
  ASSERT_FALSE(file);
  EXPECT_EQ(file.error(), rig::Errc::invalid_argument);
}

}  // namespace
