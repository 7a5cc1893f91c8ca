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
  imu_model.cpp
  imu_fit.cpp
  imu_calibration.cpp
  imu_design.cpp
  imu_window.cpp
)
add_library(rig::math ALIAS rig_math)
# Pure: plain structs in, results out, no files and no parsers (rig/config reads the inputs).
target_link_libraries(rig_math PUBLIC Eigen3::Eigen rig::base PRIVATE fmt::fmt)
