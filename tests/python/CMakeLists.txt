# The Python client (python/rigclient) under Debian's Python with pytest, against a real rigd and
# rig-sim started by rig_under_test.py; and its types under mypy --strict. Both are `slow`; the
# methods by hand (e2e_by_hand.py) and the full calibration by hand (e2e_full_by_hand.py) are
# `e2e` and `slow`: scripts/test runs them once, and under the sanitizers their C++ path runs in
# tests/procedure/test_fixture.cpp and test_shipped.cpp; the bench without a table
# (e2e_bench.py) likewise, its supervisor's part in tests/daemon/test_supervisor.cpp.
set(RIG_SYSTEM_PYTHON /usr/bin/python3 CACHE FILEPATH "Debian's Python, for the Python client's tests")
if(TARGET rig-sim AND TARGET rigd AND TARGET rigctl)
  set(python_env
      "PYTHONPATH=${PROJECT_SOURCE_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}"
      "PYTHONDONTWRITEBYTECODE=1"
      "RIG_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "RIG_BUILD_DIR=${PROJECT_BINARY_DIR}"
      "RIG_CMAKE=${CMAKE_COMMAND}"
      "RIG_SIM_BIN=$<TARGET_FILE:rig-sim>"
      "RIGD_BIN=$<TARGET_FILE:rigd>"
      "RIGCTL_BIN=$<TARGET_FILE:rigctl>")
  add_test(NAME python.rigclient
           COMMAND ${RIG_SYSTEM_PYTHON} -m pytest -p rig_under_test -p no:cacheprovider -q
                   ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/python/examples
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python.rigclient PROPERTIES LABELS slow TIMEOUT 300 COST 50
                                                   ENVIRONMENT "${python_env}")
  # Methods 2-4 by hand (by_hand), and the full calibration by hand (full_by_hand: method 1 on
  # the table, 2 and 4 on their fixtures, the best uploaded and verified back on the table): the
  # scripted operator on rig-sim's hands, short captures, under a minute each.
  foreach(name by_hand full_by_hand)
    add_test(NAME e2e.${name}
             COMMAND ${RIG_SYSTEM_PYTHON} -m pytest -p rig_under_test -p no:cacheprovider -q
                     ${CMAKE_CURRENT_SOURCE_DIR}/e2e_${name}.py
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(e2e.${name} PROPERTIES LABELS "e2e;slow" TIMEOUT 400 COST 50
                                                ENVIRONMENT "${python_env}")
  endforeach()
  # A bench without a table (table: none): status, the table's refusals, method 2 by hand.
  add_test(NAME e2e.bench
           COMMAND ${RIG_SYSTEM_PYTHON} -m pytest -p no:cacheprovider -q
                   ${CMAKE_CURRENT_SOURCE_DIR}/e2e_bench.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.bench PROPERTIES LABELS "e2e;slow" TIMEOUT 300 COST 30
                                            ENVIRONMENT "${python_env}")
endif()
add_test(NAME python.mypy
         COMMAND ${RIG_SYSTEM_PYTHON} -m mypy --strict --cache-dir ${CMAKE_CURRENT_BINARY_DIR}/mypy-cache
                 ${PROJECT_SOURCE_DIR}/python/rigclient ${PROJECT_SOURCE_DIR}/python/examples
                 ${CMAKE_CURRENT_SOURCE_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(python.mypy PROPERTIES LABELS slow TIMEOUT 120
                                 ENVIRONMENT "MYPYPATH=${PROJECT_SOURCE_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}")
