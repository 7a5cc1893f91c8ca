# The results database: one suite, run on SQLite (fast) and on a real PostgreSQL server the test
# starts itself (label slow).
foreach(backend IN ITEMS sqlite postgresql)
  add_executable(test_records_${backend} test_records.cpp)
  target_link_libraries(test_records_${backend} PRIVATE rig::records rig::daemon GTest::gtest_main)
  target_compile_definitions(test_records_${backend} PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
target_compile_definitions(test_records_postgresql PRIVATE RIG_RECORDS_POSTGRESQL=1)
gtest_discover_tests(test_records_sqlite DISCOVERY_TIMEOUT 30 TEST_PREFIX "sqlite.")
gtest_discover_tests(test_records_postgresql DISCOVERY_TIMEOUT 30 TEST_PREFIX "postgresql."
                     PROPERTIES LABELS slow TIMEOUT 300)
