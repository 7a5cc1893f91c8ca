cmake_minimum_required(VERSION 3.25)
project(rig VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

# ccache, when installed, makes rebuilds and parallel worktrees cheap; nothing depends on it.
find_program(RIG_CCACHE ccache)
if(RIG_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${RIG_CCACHE})
endif()

option(RIG_WERROR "Treat warnings as errors (CI turns this on)" OFF)
set(RIG_SANITIZE "" CACHE STRING "Sanitizers to build with: address,undefined or thread (empty: none)")
option(RIG_BUILD_BENCHMARKS "Build the Google Benchmark microbenchmarks" ON)
option(RIG_BUILD_TESTS "Build the tests (scripts/package turns them off)" ON)

# Debug information: "lines" (the default) keeps file:line for backtraces, gdb and the
# sanitizers' reports at a quarter of the disk; every test binary links the whole daemon,
# and with full DWARF one build tree took 6 GB (CI's disk ran out). "full" is for stepping
# through locals in gdb: cmake -DRIG_DEBUG_INFO=full.
set(RIG_DEBUG_INFO lines CACHE STRING "Debug information in RelWithDebInfo/Debug builds: lines or full")
set_property(CACHE RIG_DEBUG_INFO PROPERTY STRINGS lines full)
if(NOT RIG_DEBUG_INFO MATCHES "^(lines|full)$")
  message(FATAL_ERROR "RIG_DEBUG_INFO is '${RIG_DEBUG_INFO}': give lines or full")
endif()
if(RIG_DEBUG_INFO STREQUAL "lines")
  add_compile_options($<$<CONFIG:RelWithDebInfo,Debug>:-g1>)
endif()
# The linker compresses what is left (gdb, addr2line and the sanitizers' symbolizer read it):
# rigd is 17 MB instead of 53 MB, for about a second of the link.
add_link_options(-Wl,--compress-debug-sections=zlib)

add_compile_options(-Wall -Wextra -Wpedantic)
if(RIG_WERROR)
  add_compile_options(-Werror)
endif()
if(RIG_SANITIZE)
  add_compile_options(-fsanitize=${RIG_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${RIG_SANITIZE})
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED)
# kainjow Mustache (header-only): the session documents' templates (rig/session/page_template.hpp).
find_path(KAINJOW_MUSTACHE_INCLUDE_DIR kainjow/mustache.hpp)
if(NOT KAINJOW_MUSTACHE_INCLUDE_DIR)
  message(FATAL_ERROR "kainjow/mustache.hpp not found: install libkainjow-mustache-dev "
                      "(scripts/deps does), or set KAINJOW_MUSTACHE_INCLUDE_DIR")
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# The version the binaries report and the sessions record.
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE RIG_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT RIG_GIT_DESCRIBE)
  set(RIG_GIT_DESCRIBE "unknown")
endif()
set(RIG_VERSION_STRING "${PROJECT_VERSION}+${RIG_GIT_DESCRIBE}")

enable_testing()
include(GoogleTest)

# Each component owns its CMakeLists.txt; the order is the dependency order.
set(RIG_COMPONENTS
    rig/base
    rig/math
    drivers/modbus
    drivers/can
    drivers/ins
    drivers/table
    drivers/power
    sim
    rig
    python
    tests
    bench)
if(NOT RIG_BUILD_TESTS)
  list(REMOVE_ITEM RIG_COMPONENTS tests bench)
endif()
# The one embedder of files compiled in (rig/session, rig/web): rig_embed_files().
include(${CMAKE_SOURCE_DIR}/cmake/embed_files.cmake)
foreach(component IN LISTS RIG_COMPONENTS)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()

# Install rules and the Debian package (scripts/package).
include(${CMAKE_SOURCE_DIR}/cmake/packaging.cmake)
