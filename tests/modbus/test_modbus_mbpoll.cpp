// Interop with a stock Modbus master: mbpoll reads the simulated table's input registers.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <regex>

#include "tests/modbus/sim_fixture.hpp"

namespace {

std::string run(const std::string& command) {
  std::string out;
  if (FILE* p = popen(command.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p))
      out += buf;
    pclose(p);
  }
  return out;
}

// mbpoll prints one "[N]: value" line per register, N 1-based.
std::map<int, std::string> values(const std::string& out) {
  std::map<int, std::string> v;
  const std::regex line(R"(\[(\d+)\]:\s+(\S+))");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), line); it != std::sregex_iterator();
       ++it)
    v[std::stoi((*it)[1])] = (*it)[2];
  return v;
}

}  // namespace

TEST(Mbpoll, ReadsTheTableInputRegisters) {
  if (std::system("command -v mbpoll >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "mbpoll is not installed (apt-get install mbpoll)";
  auto config = rig::test::SimRig::fast_table();
  config.initial_position_deg = {12.5, -30.25, 0};
  rig::test::SimRig rig(config);
  ASSERT_TRUE(rig.start());
  rig.table.write_drives_enable(true);
  ASSERT_EQ(rig.table.write_command(0, {.mode = 0}, 4242), rig::table::RejectCode::accepted);

  const std::string port = std::to_string(rig.server.port());
  const auto ints = values(run("mbpoll -m tcp -p " + port + " -a 1 -t 3 -r 1 -c 8 -1 127.0.0.1"));
  ASSERT_EQ(ints.size(), 8u) << "mbpoll printed no registers";
  EXPECT_EQ(ints.at(5), "1");     // state holding
  EXPECT_EQ(ints.at(6), "0");     // no fault
  EXPECT_EQ(ints.at(7), "4242");  // ack_seq
  EXPECT_EQ(ints.at(8), "0");     // accepted

  const auto version =
      values(run("mbpoll -m tcp -p " + port + " -a 1 -t 3 -r 50 -c 1 -1 127.0.0.1"));
  ASSERT_EQ(version.count(50), 1u);
  EXPECT_EQ(version.at(50), "256");

  // Floats, big-endian word order (-B) = abcd: positions of the inner and middle axes.
  const auto floats =
      values(run("mbpoll -m tcp -p " + port + " -a 1 -t 3:float -B -r 1 -c 1 -1 127.0.0.1") +
             run("mbpoll -m tcp -p " + port + " -a 1 -t 3:float -B -r 17 -c 1 -1 127.0.0.1"));
  ASSERT_EQ(floats.size(), 2u);
  EXPECT_DOUBLE_EQ(std::stod(floats.at(1)), 12.5);
  EXPECT_DOUBLE_EQ(std::stod(floats.at(17)), -30.25);
}
