rig_add_gtest(test_config test_config.cpp test_sensor_spec.cpp test_multipose_input.cpp
              test_hostile_files.cpp LINK rig::config)
target_compile_definitions(test_config PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
