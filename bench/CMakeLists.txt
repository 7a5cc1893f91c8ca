# Performance benchmarks (docs/performance.md; scripts/bench runs them all). Built only with
# RIG_BUILD_BENCHMARKS=ON; the microbenchmarks also need Google Benchmark (libbenchmark-dev).
if(NOT RIG_BUILD_BENCHMARKS)
  return()
endif()
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "bench: Google Benchmark not found (apt-get install libbenchmark-dev); "
                 "the benchmarks are not built")
  return()
endif()

# The harness programs: a socketcand INS blaster, the rig's receive/decode/record path, the
# Modbus table path, the wake-up floor (a receiver that only recv()s) and a subscriber of rigd's
# attitude stream.
add_executable(rig-bench-blaster can_blaster.cpp)
target_link_libraries(rig-bench-blaster PRIVATE rig::can rig::ins CLI11::CLI11 Threads::Threads)

add_executable(rig-bench-receiver ingest_receiver.cpp)
target_link_libraries(rig-bench-receiver PRIVATE rig::can rig::ins rig::math CLI11::CLI11)

add_executable(rig-bench-floor wakeup_floor.cpp)
target_link_libraries(rig-bench-floor PRIVATE rig::can CLI11::CLI11)

add_executable(rig-bench-subscriber api_subscriber.cpp)
target_link_libraries(rig-bench-subscriber PRIVATE rig::api CLI11::CLI11 Boost::boost Threads::Threads)

add_executable(rig-bench-table table_bench.cpp)
target_link_libraries(rig-bench-table PRIVATE rig::table CLI11::CLI11)

add_executable(rig-micro-bench micro_bench.cpp)
target_link_libraries(rig-micro-bench PRIVATE rig::can rig::ins rig::math benchmark::benchmark)
