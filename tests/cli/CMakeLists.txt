# rigctl's tests, one naming scheme (test_*.cpp): the offline calculator (test_rigctl.cpp) and
# the daemon commands run as a child against a server in the test process
# (test_rigctl_daemon.cpp, with tests/api's server harness).
add_executable(test_rigctl test_rigctl.cpp)
target_link_libraries(test_rigctl PRIVATE rig::math rig::records rig::session nlohmann_json::nlohmann_json
                                          GTest::gtest_main)
target_compile_definitions(test_rigctl PRIVATE RIGCTL_PATH="$<TARGET_FILE:rigctl>"
                                              RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_rigctl rigctl)
gtest_discover_tests(test_rigctl DISCOVERY_TIMEOUT 60)

add_executable(test_rigctl_daemon test_rigctl_daemon.cpp)
target_include_directories(test_rigctl_daemon PRIVATE ${PROJECT_SOURCE_DIR}/tests/api)
target_link_libraries(test_rigctl_daemon PRIVATE rig::api rig::daemon GTest::gtest_main)
target_compile_definitions(test_rigctl_daemon PRIVATE RIGCTL_PATH="$<TARGET_FILE:rigctl>")
add_dependencies(test_rigctl_daemon rigctl)
gtest_discover_tests(test_rigctl_daemon DISCOVERY_TIMEOUT 30)
