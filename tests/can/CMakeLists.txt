add_executable(test_virtual_bus test_virtual_bus.cpp)
target_link_libraries(test_virtual_bus PRIVATE rig::sim_can GTest::gtest_main)
gtest_discover_tests(test_virtual_bus DISCOVERY_TIMEOUT 30)

add_executable(test_socketcand_codec test_socketcand_codec.cpp)
target_link_libraries(test_socketcand_codec PRIVATE rig::can GTest::gtest_main)
gtest_discover_tests(test_socketcand_codec DISCOVERY_TIMEOUT 30)

add_executable(test_socketcand_bus test_socketcand_bus.cpp)
target_link_libraries(test_socketcand_bus PRIVATE rig::can rig::sim_can GTest::gtest_main)
gtest_discover_tests(test_socketcand_bus DISCOVERY_TIMEOUT 30)
