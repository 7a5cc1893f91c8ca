# The Debian package, built from this tree and run from its unpacked layout (label slow: it runs
# cpack, lintian and a full calibration; the sanitizer stages skip it).
find_program(RIG_LINTIAN lintian)
find_program(RIG_SYSTEMD_ANALYZE systemd-analyze)
if(RIG_LINTIAN AND RIG_SYSTEMD_ANALYZE AND TARGET rigd AND TARGET rigctl AND TARGET rig-sim
   AND NOT RIG_SANITIZE)
  add_test(NAME package.deb
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_package.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR} ${PROJECT_VERSION})
  set_tests_properties(package.deb PROPERTIES LABELS slow TIMEOUT 600 COST 90)
endif()
