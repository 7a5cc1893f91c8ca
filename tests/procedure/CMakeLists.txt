add_executable(test_procedure
  validate_test.cpp
  scale_test.cpp
  engine_test.cpp
  shipped_test.cpp
  plan_test.cpp
  hostile_test.cpp
  prompt_test.cpp
  fixture_test.cpp
  imu_estimate_test.cpp
  rate_transfer_test.cpp
)
target_link_libraries(test_procedure PRIVATE rig::procedure GTest::gtest_main)
target_compile_definitions(test_procedure PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_procedure DISCOVERY_TIMEOUT 60)
