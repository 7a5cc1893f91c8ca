# The dashboard in a real browser: headless Chromium via Selenium (Debian's chromium,
# chromium-driver and python3-selenium under /usr/bin/python3), against rigd and rig-sim.
# Labelled slow (a browser and a procedure run). Its screenshot goes to the build directory
# (docs/dashboard.md says how to refresh the README's copy by hand).
if(TARGET rigd AND TARGET rig-sim)
  add_test(NAME web.dashboard_browser
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_dashboard.py
                   --bin ${PROJECT_BINARY_DIR}
                   --screenshot ${PROJECT_BINARY_DIR}/dashboard.png)
  set_tests_properties(web.dashboard_browser PROPERTIES LABELS "slow;web" TIMEOUT 300)
endif()
