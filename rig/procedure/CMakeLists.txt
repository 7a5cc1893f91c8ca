# rig::procedure: the procedure language (loader, validator), the engine and the run record.
add_library(rig_procedure STATIC
  loader.cpp
  loader_station.cpp
  loader_steps.cpp
  loader_steps_results.cpp
  validator.cpp
  engine.cpp
  calculator.cpp
  calculator_multi.cpp
  calculator_imu.cpp
  record.cpp
  upload.cpp
  budget.cpp
  plan.cpp
  plan_timeline.cpp
  plan_sigma.cpp
  plan_order.cpp
)
add_library(rig::procedure ALIAS rig_procedure)
target_include_directories(rig_procedure PUBLIC ${PROJECT_SOURCE_DIR})
# Of the drivers only their plain types: the INS's (ins_types) and the table's axes, not the CAN,
# INS or Modbus stacks.
target_link_libraries(rig_procedure PUBLIC rig::base rig::math rig::ins_types rig::table_axes
                                           Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json)
