add_executable(test_config test_config.cpp test_sensor_spec.cpp test_multipose_input.cpp
                           test_hostile_files.cpp)
target_link_libraries(test_config PRIVATE rig::config GTest::gtest_main)
target_compile_definitions(test_config PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_config DISCOVERY_TIMEOUT 30)
