# rig::math: attitude math, table kinematics, the misalignment methods (docs/methods.md).
add_library(rig_math STATIC
  attitude.cpp
  table_kinematics.cpp
  capture_stats.cpp
  batch_means.cpp
  methods.cpp
  compensation.cpp
  multipose.cpp
  comparison.cpp
)
add_library(rig::math ALIAS rig_math)
target_link_libraries(rig_math PUBLIC Eigen3::Eigen rig::base yaml-cpp)
target_link_libraries(rig_math PRIVATE nlohmann_json::nlohmann_json)
