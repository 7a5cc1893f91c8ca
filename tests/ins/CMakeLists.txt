add_executable(ins_codec_test codec_test.cpp assembler_test.cpp)
target_link_libraries(ins_codec_test PRIVATE rig::ins ZLIB::ZLIB GTest::gtest_main)
gtest_discover_tests(ins_codec_test DISCOVERY_TIMEOUT 60)

# The driver against the simulated INS over the in-process virtual bus.
if(TARGET rig::sim_ins AND TARGET rig::sim_can)
  add_executable(ins_sim_test ins_sim_test.cpp)
  target_link_libraries(ins_sim_test PRIVATE rig::ins rig::sim_ins rig::sim_can GTest::gtest_main)
  gtest_discover_tests(ins_sim_test DISCOVERY_TIMEOUT 60)
endif()
