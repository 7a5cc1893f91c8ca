# One folder per area; each adds its own GoogleTest executables with gtest_discover_tests.

# rig_test_labels(TARGET LABEL...): gives every test discovered from TARGET these ctest labels,
# several at once (gtest_discover_tests' PROPERTIES LABELS keeps one: it splits "a;b" into a
# label and a property name). Call it after gtest_discover_tests(TARGET); the labels are set
# when ctest reads the tests, from the names the discovery left in TARGET_TESTS.
#   rig_test_labels(test_heavy e2e threaded)
function(rig_test_labels target)
  set(file ${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake)
  file(WRITE ${file} "if(DEFINED ${target}_TESTS)
"
                     "  set_tests_properties(\${${target}_TESTS} PROPERTIES LABELS \"${ARGN}\")
"
                     "endif()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${file})
endfunction()
# rig_add_gtest(TARGET SOURCE... LINK LIB... [PROPERTIES PROP VALUE...]): a GoogleTest
# executable of SOURCEs linked with LIBs and gtest_main, its tests discovered for ctest (with
# those test PROPERTIES).
#   rig_add_gtest(test_bus_core test_bus_core.cpp LINK rig::can)
#   rig_add_gtest(test_heavy test_heavy.cpp LINK rig_e2e_harness PROPERTIES TIMEOUT 300 LABELS slow)
function(rig_add_gtest target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "LINK;PROPERTIES")
  add_executable(${target} ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${target} PRIVATE ${arg_LINK} GTest::gtest_main)
  if(arg_PROPERTIES)
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 30 PROPERTIES ${arg_PROPERTIES})
  else()
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 30)
  endif()
endfunction()
file(GLOB test_areas LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT test_areas)
foreach(area IN LISTS test_areas)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${area} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
