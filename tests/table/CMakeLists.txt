add_executable(test_table test_sim_table.cpp test_rate_table.cpp)
target_link_libraries(test_table PRIVATE rig::table rig::power rig::sim_table rig::math
                                          GTest::gtest_main)
target_compile_definitions(test_table PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_table DISCOVERY_TIMEOUT 30)
