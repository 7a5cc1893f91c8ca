// The one reader of files named from outside: only regular files within their kind's cap, never
// blocking on a FIFO, never reading /dev/zero, every refusal naming the file.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>

#include "rig/base/text_file.hpp"
#include "tests/base/special_files.hpp"
#include "tests/base/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using rig::FileKind;
using rig::InputFile;
using rig::read_text_file;

constexpr FileKind kSmall{"test file", 100, "name a test file"};

class TextFile : public ::testing::Test {
 protected:
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return dir_ / name;
  }
  rig::test::TempDir dir_{"rig_text_file"};
};

TEST_F(TextFile, ReadsARegularFile) {
  auto text = read_text_file(write("a.txt", "one\ntwo\n"), kSmall);
  ASSERT_TRUE(text) << text.error().message();
  EXPECT_EQ(*text, "one\ntwo\n");
  auto empty = read_text_file(write("e.txt", ""), kSmall);
  ASSERT_TRUE(empty);
  EXPECT_EQ(*empty, "");
}

TEST_F(TextFile, RefusesEverySpecialFileNamingItAndTheKind) {
  rig::test::SpecialFiles special(dir_, kSmall.max_bytes + 1);
  for (const auto& c : special.cases()) {
    // A FIFO must not block: the read runs on another thread with a deadline.
    auto done = std::async(std::launch::async, [&] { return read_text_file(c.path, kSmall); });
    ASSERT_EQ(done.wait_for(std::chrono::seconds(5)), std::future_status::ready) << c.name;
    auto r = done.get();
    ASSERT_FALSE(r) << c.name;
    EXPECT_EQ(r.error(), rig::Errc::invalid_argument) << c.name;
    const std::string m = r.error().message();
    EXPECT_EQ(m.rfind("test file '" + c.path.string() + "'", 0), 0u) << m;
    EXPECT_NE(m.find(c.says), std::string::npos) << c.name << ": " << m;
    if (c.name != "too big") {
      EXPECT_NE(m.find("not a regular file: name a test file"), std::string::npos) << m;
    }
  }
}

TEST_F(TextFile, SaysWhenAFileIsMissingOrUnreadable) {
  auto missing = read_text_file(dir_ / "none.txt", kSmall);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error(), rig::Errc::not_found);
  EXPECT_EQ(missing.error().message(),
            "test file '" + (dir_ / "none.txt").string() + "': no such file");
  auto below_a_file = read_text_file(write("f.txt", "x") / "below", kSmall);
  EXPECT_EQ(below_a_file.error(), rig::Errc::not_found);
  if (::geteuid() != 0) {  // root reads everything
    const auto locked = write("locked.txt", "x");
    fs::permissions(locked, fs::perms::none);
    auto r = read_text_file(locked, kSmall);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error(), rig::Errc::io);
    EXPECT_NE(r.error().message().find("cannot open it: Permission denied"), std::string::npos);
  }
}

TEST_F(TextFile, AFileThatSaysItIsSmallButGoesOnIsCutAtTheCap) {
  // /proc's files report a size of 0 and hold more.
  const FileKind tiny{"tiny file", 16, "name a tiny file"};
  auto proc = read_text_file("/proc/self/status", tiny);
  ASSERT_FALSE(proc);
  EXPECT_NE(proc.error().message().find("holds more than the 16 bytes a tiny file may have"),
            std::string::npos)
      << proc.error().message();
  // At the cap exactly is fine.
  auto exact = read_text_file(write("sixteen.txt", std::string(16, 'x')), tiny);
  ASSERT_TRUE(exact);
  EXPECT_EQ(exact->size(), 16u);
}

TEST_F(TextFile, AMessageShowsAHostileNameHarmlessly) {
  const std::string name = "a\x1b[2Jb\n.txt";
  auto r = read_text_file(dir_ / name, kSmall);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message().find('\x1b'), std::string::npos);
  EXPECT_EQ(r.error().message().find('\n'), std::string::npos);
}

TEST_F(TextFile, ReadsLinesOfAnyLengthInBoundedMemory) {
  const std::string long_line(200000, 'y');
  auto file = InputFile::open(write("lines.txt", "one\n\n" + long_line + "\nlast"),
                              rig::file_kind::can_log);
  ASSERT_TRUE(file) << file.error().message();
  std::string line;
  std::vector<std::string> lines;
  for (;;) {
    auto more = file->next_line(line, 4096);
    ASSERT_TRUE(more) << more.error().message();
    if (!*more) break;
    lines.push_back(line);
  }
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], "one");
  EXPECT_EQ(lines[1], "");
  EXPECT_EQ(lines[2], std::string(4096, 'y'));  // the rest of the long line is skipped
  EXPECT_EQ(lines[3], "last");
}

// SQLite opens the results database itself: only its path can be checked, and it has no cap.
TEST_F(TextFile, AFileAnotherLibraryOpensIsCheckedByItsPath) {
  const auto db = write("results.sqlite", "SQLite format 3");
  EXPECT_TRUE(rig::check_openable(db, rig::file_kind::results_database));
  EXPECT_TRUE(rig::check_openable(dir_ / "absent.sqlite", rig::file_kind::results_database));
  auto text = read_text_file(db, rig::file_kind::results_database);
  ASSERT_TRUE(text) << text.error().message();
  EXPECT_EQ(*text, "SQLite format 3");
  rig::test::SpecialFiles special(dir_, 1);
  for (const auto& c : special.cases()) {
    if (c.name == "too big") continue;
    auto r = rig::check_openable(c.path, rig::file_kind::results_database);
    ASSERT_FALSE(r) << c.name;
    EXPECT_NE(r.error().message().find("results database '" + c.path.string() + "' " + c.says),
              std::string::npos)
        << r.error().message();
  }
}

TEST_F(TextFile, AFileGrownPastItsCapWhileOpenIsAnError) {
  const auto path = write("grows.txt", std::string(50, 'x') + "\n");
  auto file = InputFile::open(path, kSmall);
  ASSERT_TRUE(file) << file.error().message();
  std::ofstream(path, std::ios::app) << std::string(80, 'z');
  auto all = file->read_all();
  ASSERT_FALSE(all);
  EXPECT_NE(all.error().message().find("holds more than the 100 bytes a test file may have"),
            std::string::npos)
      << all.error().message();
}

}  // namespace
