# rig/web without a browser: HTTP, token, WebSocket API, origin and the bounded queue through
# Beast's client side (fast: runs in the sanitizer stages).
if(TARGET rig::web)
  add_executable(test_web_server test_web_server.cpp)
  target_include_directories(test_web_server PRIVATE ${PROJECT_SOURCE_DIR}/tests/api)
  target_link_libraries(test_web_server PRIVATE rig::web rig::api fmt::fmt GTest::gtest_main)
  gtest_discover_tests(test_web_server DISCOVERY_TIMEOUT 30 PROPERTIES LABELS web TIMEOUT 120)
endif()

# The dashboard in a real browser: headless Chromium via Selenium (Debian's chromium,
# chromium-driver and python3-selenium under /usr/bin/python3), against rigd and rig-sim.
# Labelled slow (a browser and a procedure run). Its screenshot goes to the build directory
# (docs/dashboard.md says how to refresh the README's copy by hand).
if(TARGET rigd AND TARGET rig-sim)
  add_test(NAME web.dashboard_browser
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_dashboard.py
                   --bin ${PROJECT_BINARY_DIR}
                   --screenshot ${PROJECT_BINARY_DIR}/dashboard.png)
  set_tests_properties(web.dashboard_browser PROPERTIES LABELS "slow;web" TIMEOUT 300 COST 25)
endif()
