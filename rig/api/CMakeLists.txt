add_library(rig_api STATIC rpc.cpp params.cpp method_spec.cpp ownership.cpp server.cpp connection.cpp server_listener.cpp client.cpp
                    job_pool.cpp)
add_library(rig::api ALIAS rig_api)
target_link_libraries(rig_api PUBLIC rig::base nlohmann_json::nlohmann_json Boost::boost Threads::Threads
                      PRIVATE spdlog::spdlog fmt::fmt)
