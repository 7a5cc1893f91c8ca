#pragma once
// A test's own temporary directory: `<temp>/<name>-<pid>` (one per test process: ctest runs
// every test in a process of its own), emptied when made, removed with the object. It is the
// directory's path, so `dir_ / "x"` names a file in it.
//
//   class SessionTest : public ::testing::Test {
//    protected:
//     rig::test::TempDir dir_{"rig-session-test"};   // /tmp/rig-session-test-4242, empty
//   };
//   TEST_F(SessionTest, Writes) { std::ofstream(dir_ / "a.txt") << "x"; }  // gone afterwards
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace rig::test {

class TempDir : public std::filesystem::path {
 public:
  explicit TempDir(const std::string& name)
      : std::filesystem::path(std::filesystem::temp_directory_path() /
                              (name + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(*this);
    std::filesystem::create_directories(*this);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(*this, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace rig::test
