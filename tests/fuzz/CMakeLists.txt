# Fuzz targets (one per parser/decoder that sees bad input) and their regression runners.
#
# Always: fuzz_replay_<target>, the same fuzz source with a main() that replays every file of
# corpus/<target>/ and regressions/<target>/, registered with ctest (label `fuzz`).
# With clang and -DRIG_FUZZ=ON: fuzz_<target>, a libFuzzer binary (ASan + UBSan). For coverage
# in the code under test (not only the harness), the libraries must be built with
# -fsanitize=fuzzer-no-link too: scripts/fuzz configures -DRIG_SANITIZE=address,undefined,fuzzer-no-link.
option(RIG_FUZZ "Build the libFuzzer fuzz targets (clang only)" OFF)

set(RIG_FUZZ_TARGETS socketcand candump canopen procedure api table web records)
set(rig_fuzz_libs_socketcand rig::can)
set(rig_fuzz_libs_candump rig::can)
set(rig_fuzz_libs_canopen rig::ins ZLIB::ZLIB)
set(rig_fuzz_libs_procedure rig::procedure)
set(rig_fuzz_libs_api rig::api rig::daemon spdlog::spdlog Boost::headers fmt::fmt)
set(rig_fuzz_libs_table rig::table rig::modbus PkgConfig::MODBUS)
set(rig_fuzz_libs_web rig::web)
set(rig_fuzz_libs_records rig::records rig::session)

set(rig_fuzz_build OFF)
if(RIG_FUZZ)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    set(rig_fuzz_build ON)
    if(NOT RIG_SANITIZE MATCHES "fuzzer-no-link")
      message(WARNING "RIG_FUZZ: only the harnesses get coverage instrumentation; configure with "
                      "-DRIG_SANITIZE=address,undefined,fuzzer-no-link (scripts/fuzz does)")
    endif()
  else()
    message(WARNING "RIG_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++); building only the "
                    "regression runners")
  endif()
endif()

foreach(target IN LISTS RIG_FUZZ_TARGETS)
  set(libs ${rig_fuzz_libs_${target}})
  # Only targets whose code under test exists in this tree (components land independently).
  set(missing OFF)
  foreach(lib IN LISTS libs)
    if(NOT TARGET ${lib})
      set(missing ON)
    endif()
  endforeach()
  if(missing)
    message(STATUS "fuzz: skipping ${target} (needs ${libs})")
    continue()
  endif()

  add_executable(fuzz_replay_${target} ${target}_fuzz.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_${target} PRIVATE ${libs})
  target_include_directories(fuzz_replay_${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(fuzz_replay_${target} PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME fuzz_regressions.${target}
           COMMAND fuzz_replay_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target}
                   ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
  set_tests_properties(fuzz_regressions.${target} PROPERTIES LABELS fuzz TIMEOUT 300)

  if(rig_fuzz_build)
    add_executable(fuzz_${target} ${target}_fuzz.cpp)
    target_link_libraries(fuzz_${target} PRIVATE ${libs})
    target_include_directories(fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_definitions(fuzz_${target} PRIVATE RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined
                                                  -fno-sanitize-recover=undefined
                                                  -fno-omit-frame-pointer)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endforeach()
