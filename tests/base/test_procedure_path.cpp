// The one procedure-path resolver: a path an API client names never reaches a file outside the
// procedure directories, nor one that is not a procedure file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "rig/base/procedure_path.hpp"
#include "tests/base/temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

class ProcedurePath : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(first);
    fs::create_directories(second / "sub");
    fs::create_directories(root / "elsewhere");
    std::ofstream(first / "good.yaml") << "name: good\n";
    std::ofstream(second / "sub" / "other.yml") << "name: other\n";
    std::ofstream(root / "elsewhere" / "secret.yaml") << "SECRET\n";
    fs::create_symlink(root / "elsewhere" / "secret.yaml", first / "linked.yaml");
    fs::create_directory_symlink(root / "elsewhere", first / "linked-dir");
    fs::create_symlink(second / "sub" / "other.yml", first / "alias.yaml");
    fs::create_directory(first / "dir.yaml");
    std::ofstream(first / "notes.txt") << "x\n";
    std::ofstream(first / "big.yaml") << std::string(rig::kMaxProcedureFileBytes + 1, '#');
  }
  rig::Result<fs::path> resolve(const std::string& path) {
    return rig::resolve_procedure_path(dirs, path);
  }
  static std::string message(const rig::Result<fs::path>& r) {
    return r ? std::string("accepted ") + r->string() : r.error().message();
  }
  rig::test::TempDir root{"rig_procedure_path"};
  fs::path first = root / "procedures";
  fs::path second = root / "more";
  std::vector<fs::path> dirs{first, second, root / "missing"};
};

TEST_F(ProcedurePath, FilesInsideTheDirectoriesResolveToTheirCanonicalPath) {
  EXPECT_EQ(message(resolve((first / "good.yaml").string())),
            "accepted " + fs::canonical(first / "good.yaml").string());
  EXPECT_EQ(message(resolve("good.yaml")),
            "accepted " + fs::canonical(first / "good.yaml").string())
      << "a relative name is taken in the first directory";
  EXPECT_EQ(message(resolve((second / "sub" / "other.yml").string())),
            "accepted " + fs::canonical(second / "sub" / "other.yml").string());
  EXPECT_EQ(message(resolve("../more/sub/other.yml")),
            "accepted " + fs::canonical(second / "sub" / "other.yml").string())
      << "climbing from one procedure directory into another stays inside";
  EXPECT_EQ(message(resolve("alias.yaml")),
            "accepted " + fs::canonical(second / "sub" / "other.yml").string())
      << "a symlink to a file in another procedure directory";
}

TEST_F(ProcedurePath, PathsOutsideAreRefusedAlikeWhetherOrNotTheyExist) {
  for (const std::string& path :
       {std::string("/etc/passwd"), std::string("../elsewhere/secret.yaml"),
        (root / "elsewhere" / "secret.yaml").string(), std::string("linked.yaml"),
        std::string("linked-dir/secret.yaml"), std::string("../../../../../../etc/passwd"),
        std::string("/etc/no-such-file.yaml"), (first / ".." / "elsewhere" / "x.yaml").string(),
        std::string("a\0b", 3), std::string(5000, 'a')}) {
    auto r = resolve(path);
    ASSERT_FALSE(r) << path << " -> " << message(r);
    EXPECT_EQ(r.error().code(), rig::Errc::invalid_argument);
    EXPECT_NE(r.error().message().find("is outside the procedure directories (" +
                                       fs::canonical(first).string() + ", " +
                                       fs::canonical(second).string() +
                                       "): copy it into one of "
                                       "them or add its directory to `procedure_dirs` in the rig "
                                       "configuration"),
              std::string::npos)
        << r.error().message();
    EXPECT_EQ(r.error().message().find("SECRET"), std::string::npos);
  }
}

TEST_F(ProcedurePath, WhatIsNotAProcedureFileIsRefusedWithWhy) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"dir.yaml", "not a regular file"},
      {"notes.txt", "must end in .yaml or .yml"},
      {"big.yaml", "more than the 1048576 a procedure may have"},
      {"nothing.yaml", "does not exist in"},
      {"", "is empty"},
  };
  for (const auto& [path, why] : cases) {
    auto r = resolve(path);
    ASSERT_FALSE(r) << path;
    EXPECT_EQ(r.error().code(), rig::Errc::invalid_argument);
    EXPECT_NE(r.error().message().find(why), std::string::npos) << r.error().message();
  }
}

TEST_F(ProcedurePath, NoDirectoriesMeansNothingResolves) {
  auto r = rig::resolve_procedure_path({}, (first / "good.yaml").string());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message().find("(none configured)"), std::string::npos)
      << r.error().message();
}

}  // namespace
