# rigctl: the client of rigd's control API (daemon_commands) and the offline calculator
# (rig_cli_offline: compute, compensate), with replay, report and history on sessions and records.
add_library(rig_cli_offline STATIC offline_commands.cpp)
target_link_libraries(rig_cli_offline PUBLIC rig::math rig::config CLI11::CLI11
                                             nlohmann_json::nlohmann_json)

add_executable(rigctl rigctl_main.cpp)
target_link_libraries(rigctl PRIVATE rig_cli_offline rig::version CLI11::CLI11
                                     nlohmann_json::nlohmann_json yaml-cpp)
# The daemon commands: one file per noun (daemon_client.hpp), ordered and registered by
# daemon_commands.cpp.
target_sources(rigctl PRIVATE daemon_commands.cpp daemon_client.cpp status_commands.cpp
                              table_commands.cpp ins_commands.cpp prompt_commands.cpp
                              procedure_commands.cpp session_commands.cpp replay_command.cpp
                              report_command.cpp history_command.cpp)
target_link_libraries(rigctl PRIVATE rig::api rig::procedure rig::records rig::config
                                     rig::session rig::ins fmt::fmt)
