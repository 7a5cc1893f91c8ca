add_executable(test_rigctl test_rigctl.cpp)
target_link_libraries(test_rigctl PRIVATE rig::math nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(test_rigctl PRIVATE RIGCTL_PATH="$<TARGET_FILE:rigctl>"
                                               RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_rigctl rigctl)
gtest_discover_tests(test_rigctl DISCOVERY_TIMEOUT 60)
