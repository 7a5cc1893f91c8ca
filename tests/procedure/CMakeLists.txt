add_executable(test_procedure
  test_validate.cpp
  test_scale.cpp
  test_engine.cpp
  test_shipped.cpp
  test_plan.cpp
  test_hostile.cpp
  test_prompt.cpp
  test_fixture.cpp
  test_imu_estimate.cpp
  test_rate_transfer.cpp
  test_upload.cpp
)
target_link_libraries(test_procedure PRIVATE rig::procedure GTest::gtest_main)
target_compile_definitions(test_procedure PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_procedure DISCOVERY_TIMEOUT 60)
