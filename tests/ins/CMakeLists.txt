add_executable(ins_codec_test codec_test.cpp assembler_test.cpp)
target_link_libraries(ins_codec_test PRIVATE rig::ins ZLIB::ZLIB GTest::gtest_main)
gtest_discover_tests(ins_codec_test DISCOVERY_TIMEOUT 60)
