add_executable(table_tests sim_table_test.cpp rate_table_test.cpp)
target_link_libraries(table_tests PRIVATE rig::table rig::power rig::sim_table rig::math
                                          GTest::gtest_main)
target_compile_definitions(table_tests PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(table_tests DISCOVERY_TIMEOUT 30)
