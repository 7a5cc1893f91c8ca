# rigd: the daemon that runs the rig (config, devices, safety supervisor, captures, sessions,
# procedure runs, the control API). rig_daemon is the library the tests link; rigd the binary.
add_library(rig_daemon STATIC
  supervisor.cpp
  capture.cpp
  devices.cpp
  daemon.cpp
  daemon_api.cpp
  daemon_api_capture.cpp
  daemon_api_procedure.cpp
  daemon_api_sessions.cpp
  daemon_api_table.cpp
  daemon_capture.cpp
  daemon_rig_ops.cpp
  prompt_desk.cpp
  reachability.cpp
  ins_machine.cpp
  session_taps.cpp
  attitude_publisher.cpp
  run_control.cpp
  service_notify.cpp
  journal_log.cpp
)
add_library(rig::daemon ALIAS rig_daemon)
target_include_directories(rig_daemon PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rig_daemon PUBLIC
  rig::base rig::version rig::math rig::modbus rig::table rig::power rig::can rig::ins
  rig::procedure rig::records rig::config rig::session rig::api rig::web
  fmt::fmt spdlog::spdlog Boost::headers nlohmann_json::nlohmann_json yaml-cpp OpenSSL::Crypto
  Threads::Threads PkgConfig::SYSTEMD)

add_executable(rigd main.cpp)
target_link_libraries(rigd PRIVATE rig::daemon CLI11::CLI11)
