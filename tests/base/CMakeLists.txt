add_executable(test_base test_json_input.cpp test_yaml_input.cpp test_session_id.cpp test_result.cpp
                         test_number_text.cpp test_crc_text.cpp test_procedure_path.cpp
                         test_shown_text.cpp test_text_file.cpp test_name_list.cpp test_time_text.cpp)
target_link_libraries(test_base PRIVATE rig::base GTest::gtest_main)
gtest_discover_tests(test_base DISCOVERY_TIMEOUT 30)
