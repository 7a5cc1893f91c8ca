# End-to-end tests: rig-sim and rigd as child processes on ephemeral ports.
if(TARGET rig-sim AND TARGET rigd AND TARGET rigctl)
  add_executable(test_e2e test_e2e.cpp rig_harness.cpp)
  target_link_libraries(test_e2e PRIVATE rig::daemon rig::api GTest::gtest_main)
  target_compile_definitions(test_e2e PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              RIG_SIM_BIN="$<TARGET_FILE:rig-sim>"
                                              RIGD_BIN="$<TARGET_FILE:rigd>"
                                              RIGCTL_BIN="$<TARGET_FILE:rigctl>")
  add_dependencies(test_e2e rig-sim rigd rigctl)
  gtest_discover_tests(test_e2e DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 400 RUN_SERIAL TRUE)
endif()
