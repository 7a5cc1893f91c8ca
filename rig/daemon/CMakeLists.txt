# rigd: the daemon that runs the rig (config, devices, safety supervisor, captures, sessions,
# procedure runs, the control API). rig_daemon is the library the tests link; rigd the binary.
add_library(rig_daemon STATIC
  config.cpp
  session.cpp
  supervisor.cpp
  capture.cpp
)
add_library(rig::daemon ALIAS rig_daemon)
target_include_directories(rig_daemon PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_daemon PUBLIC
  rig::base rig::version rig::math rig::modbus rig::ins rig::can
  fmt::fmt spdlog::spdlog Boost::headers nlohmann_json::nlohmann_json yaml-cpp OpenSSL::Crypto Threads::Threads)
