// The guarded YAML entry: parse errors and deep nesting are error values with file:line:column.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "rig/base/yaml_input.hpp"

namespace {

TEST(YamlInput, ParsesAndReportsSyntaxErrorsWithLineAndColumn) {
  auto ok = rig::yamlcfg::parse("a: 1\nb: [1, 2]\n", "x.yaml");
  ASSERT_TRUE(ok) << ok.error().message();
  EXPECT_EQ((*ok)["b"][1].as<int>(), 2);
  auto bad = rig::yamlcfg::parse("a: 1\nb: [1, 2\n", "x.yaml");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error(), rig::Errc::invalid_argument);
  EXPECT_EQ(bad.error().message().rfind("x.yaml:", 0), 0u) << bad.error().message();
  EXPECT_NE(bad.error().message().find("not valid YAML"), std::string::npos);
}

TEST(YamlInput, DeepNestingIsAnErrorNotACrash) {
  auto deep = rig::yamlcfg::parse(std::string(100000, '['), "deep.yaml");
  ASSERT_FALSE(deep);
  EXPECT_NE(deep.error().message().find("deep.yaml"), std::string::npos);
}

TEST(YamlInput, LoadFileKeepsTheTextAndSaysWhatIsMissing) {
  const auto dir = std::filesystem::temp_directory_path() / "rig_yaml_input_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "a.yaml") << "name: x\n";
  std::string text;
  auto a = rig::yamlcfg::load_file(dir / "a.yaml", &text);
  ASSERT_TRUE(a);
  EXPECT_EQ(text, "name: x\n");
  auto missing = rig::yamlcfg::load_file(dir / "none.yaml");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error(), rig::Errc::not_found);
  auto directory = rig::yamlcfg::load_file(dir);
  ASSERT_FALSE(directory);
  EXPECT_EQ(directory.error(), rig::Errc::io);
  auto big = rig::yamlcfg::load_file(dir / "a.yaml", nullptr, 3);
  ASSERT_FALSE(big);
  std::filesystem::remove_all(dir);
}

}  // namespace
