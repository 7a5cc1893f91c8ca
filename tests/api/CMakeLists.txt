add_executable(test_api_server test_server.cpp)
target_link_libraries(test_api_server PRIVATE rig::api GTest::gtest_main)
gtest_discover_tests(test_api_server DISCOVERY_TIMEOUT 30)

add_executable(test_api_job_pool test_job_pool.cpp)
target_link_libraries(test_api_job_pool PRIVATE rig::api GTest::gtest_main)
gtest_discover_tests(test_api_job_pool DISCOVERY_TIMEOUT 30 PROPERTIES LABELS threaded)
